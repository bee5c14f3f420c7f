"""Pose cards of the teach screen: one per taught pose, the one being recorded highlighted."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from rich.text import Text
from textual.containers import VerticalScroll
from textual.widgets import Static

from poseapp.events import ALL_LABELS
from poseapp.tui.phrases import label_phrase


@dataclass(frozen=True)
class CardInfo:
    """What one card shows."""

    label: str
    frames: int = 0  # committed to the dataset
    said: str = ""  # the words that opened its last segment
    accuracy: float | None = None  # cross-validated, after training
    recording: bool = False
    selected: bool = False
    pending: int = 0  # received, not committed yet (the last seconds of its segment)


#: Cells the frame counts and the accuracy of a card's second line may take ("1234 frames
#: +123 pending", "1234 frames  cv 100%"), and the longest enum name: a panel shows the enum
#: name beside the counts only if both fit, on its own line otherwise. Decided per panel from
#: its width (never from the growing counts): every card of a panel has the same height, and
#: a card changes height only when the panel is resized.
STATS_CELLS = 24
ENUM_CELLS = max(len(label) for label in ALL_LABELS)
#: Cells of a card's width that are not its text: the panel's borders and scroll bar, the
#: selected card's left bar and the card's right padding.
CARD_CHROME = 5


def enum_beside(width: int) -> bool:
    """Whether cards ``width`` cells wide show the enum name beside the counts."""
    return width >= 2 + STATS_CELLS + 2 + ENUM_CELLS


def card_lines(info: CardInfo, phrase: str, width: int) -> list[Text]:
    """A card's lines at ``width`` cells: the phrase (wrapped, never cut), the frames and
    the accuracy, and the enum name beside them (:func:`enum_beside`) or on a line of its
    own. ``width`` 0: not laid out yet (two lines)."""
    words = Text(phrase, "bold", end="")
    parts = list(words.wrap(_console(), max(width - 2, 6), no_wrap=False)) if width > 0 \
        else [words]
    lines = []
    for i, part in enumerate(parts):  # continued phrase lines start under the phrase
        line = Text("● " if info.recording and not i else "  ", "bold red", no_wrap=True,
                    end="")
        part.rstrip()
        line.append_text(part)
        lines.append(line)
    stats = Text("  ", no_wrap=True, end="")
    stats.append(f"{info.frames} frames", "bold" if info.recording else "")
    if info.pending:
        stats.append(f" +{info.pending} pending", "italic yellow")
    if info.accuracy is not None:
        stats.append(f"  cv {info.accuracy:.0%}",
                     "bold green" if info.accuracy >= 0.9 else "bold yellow")
    enum = Text(info.label, "dim", no_wrap=True, overflow="ellipsis", end="")
    if width <= 0 or enum_beside(width):
        stats.append("  ")
        stats.append_text(enum)
        return [*lines, stats]
    enum.pad_left(2)
    enum.truncate(max(width, 4), overflow="ellipsis")
    return [*lines, stats, enum]


def _console() -> Any:
    from rich.console import Console

    global _CONSOLE
    if _CONSOLE is None:
        _CONSOLE = Console(width=200, color_system=None, legacy_windows=False)
    return _CONSOLE


_CONSOLE: Any = None


class PoseCard(Static):
    """A taught pose: its phrase in the session's language, its frames (committed, and
    apart the pending ones of the segment being recorded), its cross-validated accuracy
    once the tree is trained, and the enum name (under the frames when the panel is
    narrow: nothing is cut). Its panel says how wide its text may be."""

    def __init__(self, label: str, language: str) -> None:
        super().__init__(id=f"card-{label}", classes="pose-card", markup=False)
        self.label = label
        self.language = language
        self._info: CardInfo | None = None
        self._width = 0
        self._lines = 2

    def show(self, info: CardInfo, width: int) -> bool:
        """Show ``info`` in ``width`` cells; True when the card's height changed."""
        if info == self._info and width == self._width:
            return False
        self._info, self._width = info, width
        self.set_class(info.recording, "-recording")
        self.set_class(info.selected, "-selected")
        lines = card_lines(info, label_phrase(info.label, self.language), width)
        text = Text("\n", no_wrap=True, end="").join(lines)
        if len(lines) == self._lines:
            self.update(text, layout=False)  # the counts change every frame: no layout
            return False
        self._lines = len(lines)  # a layout pass only when its height changes
        self.styles.height = len(lines)
        self.update(text)
        return True


class PoseCards(VerticalScroll, can_focus=False):
    """The cards, in the order the poses were first taught."""

    #: Shown while no pose is taught.
    EMPTY = "none yet: take a pose and say it"

    def __init__(self, language: str, *, id: str | None = "cards",
                 empty: str | None = None, editable: bool = True) -> None:
        super().__init__(id=id)
        self.language = language
        self.editable = editable  # the keys that choose, delete and re-record work
        self.order: list[str] = []
        self.selected: str | None = None
        self._recording: str | None = None
        self._infos: dict[str, CardInfo] = {}
        self._empty = Static(Text(empty or self.EMPTY, "dim italic"), classes="cards-empty")

    def compose(self) -> Any:
        yield self._empty

    def show(self, infos: dict[str, CardInfo]) -> None:
        """Show these cards (a new one is mounted, a missing one removed); the selection
        follows the pose being recorded when a new recording starts."""
        recording = next((label for label, info in infos.items() if info.recording), None)
        follow = recording is not None and recording != self._recording
        if follow:
            self.selected = recording
        self._recording = recording
        for label in infos:
            if label not in self.order:
                self.order.append(label)
                self.mount(PoseCard(label, self.language))
        for label in [lab for lab in self.order if lab not in infos]:
            self.order.remove(label)
            for card in self.query(f"#card-{label}"):
                card.remove()
        if self.selected not in infos:
            self.selected = self.order[-1] if self.order else None
        self._infos = dict(infos)
        grew = self._show_cards()
        self._empty.display = not self.order
        subtitle = "[ ] choose · x delete · r re-record" if self.order and self.editable else ""
        if getattr(self, "_subtitle", None) != subtitle:  # setting it repaints, always
            self._subtitle = subtitle
            self.border_subtitle = subtitle
        if (follow or grew) and self.selected:  # the card in view once it is laid out
            self.call_after_refresh(self._bring_into_view, self.selected)

    def _show_cards(self) -> bool:
        """Draw every card at the panel's width; True when a card's height changed."""
        width = max(self.outer_size.width - CARD_CHROME, 0) if self.size.width else 0
        grew = False
        for card in self.query(PoseCard):
            info = self._infos.get(card.label)
            if info is None:  # being removed
                continue
            info = dataclasses.replace(info, selected=info.label == self.selected)
            grew = card.show(info, width) or grew
        return grew

    def on_resize(self) -> None:
        if self._show_cards() and self.selected:
            self.call_after_refresh(self._bring_into_view, self.selected)

    def _bring_into_view(self, label: str) -> None:
        # (not "_scroll_to": that name is Textual's own Widget._scroll_to, which scrolling calls)
        for card in self.query(f"#card-{label}"):
            self.scroll_to_widget(card, animate=False)

    def move(self, step: int) -> str | None:
        """Select the previous (-1) or next (+1) card; returns the selected label."""
        if not self.order:
            return None
        i = self.order.index(self.selected) if self.selected in self.order else 0
        self.selected = self.order[(i + step) % len(self.order)]
        for card in self.query(PoseCard):
            card.set_class(card.label == self.selected, "-selected")
            if card.label == self.selected:
                self.scroll_to_widget(card, animate=False)
        return self.selected
