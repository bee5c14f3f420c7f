"""Recognition panels: per person, the announced pose and a live bar for every pose."""

from __future__ import annotations

from dataclasses import dataclass

from rich.cells import cell_len, set_cell_size
from rich.text import Text
from textual.widgets import Static

from poseapp.events import UNKNOWN
from poseapp.tui.phrases import NONE_OF_THEM, label_phrase
from poseapp.tui.widgets.body import user_style

BAR_CELLS = 12
#: The shortest bar beside its phrase; a narrower panel puts the bar under it.
MIN_CELLS = 8
_EIGHTHS = " ▏▎▍▌▋▊▉"


def bar(value: float, cells: int = BAR_CELLS) -> str:
    """A horizontal bar of ``cells`` cells filled to ``value`` in [0, 1] (eighth steps)."""
    value = min(max(float(value), 0.0), 1.0)
    eighths = round(value * cells * 8)
    full, part = divmod(eighths, 8)
    return ("█" * full + (_EIGHTHS[part] if part else "")).ljust(cells)


def person_name(user: int) -> str:
    return f"person {user}"


class PersonPanel(Static):
    """One tracked person: name in their colour, the announced pose, the last sentence and
    a confidence bar per taught pose (plus "none of the taught poses")."""

    def __init__(self, user: int, classes: list[str], language: str) -> None:
        super().__init__(id=f"user-{user}", classes="user-panel", markup=False)
        self.user = user
        self.pose_classes = list(classes)
        self.language = language
        self.label: str | None = None
        self.confidence = 0.0
        self.sentence = ""
        self.lost = False
        self.scores: dict[str, float] = {}
        self._shown: str | None = None
        #: The width the bars were last laid out for.
        self.drawn_width = 0

    def update_from(self, *, label: str | None = None, confidence: float | None = None,
                    sentence: str | None = None, lost: bool | None = None,
                    scores: dict[str, float] | None = None) -> None:
        if label is not None:
            self.label = label
        if confidence is not None:
            self.confidence = confidence
        if sentence is not None:
            self.sentence = sentence
        if lost is not None:
            self.lost = lost
        if scores is not None:
            self.scores = scores
        self._show()

    def on_resize(self) -> None:
        self._shown = None
        self._show()

    def _show(self) -> None:
        text = self.describe()
        if text.markup != self._shown:
            self._shown = text.markup
            self.update(text)

    def describe(self) -> Text:
        style = user_style(self.user)
        # one line each (a panel keeps its height while it is laid out: no layout passes
        # that move the people below it); the bar rows show every phrase whole
        text = Text(no_wrap=True, overflow="ellipsis", end="")
        text.append(f"{person_name(self.user)}  ", style)
        if self.lost:
            text.append("tracking lost", "italic")
            return text
        if self.label is None:
            text.append("watching…", "italic")
        else:
            text.append(label_phrase(self.label, self.language), style)
            text.append(f"  {self.confidence:.0%}")
        if self.sentence:
            text.append(f"\n“{self.sentence}”", "italic")
        rows = [(name, NONE_OF_THEM if name == UNKNOWN else label_phrase(name, self.language))
                for name in [*self.pose_classes, UNKNOWN]]
        self.drawn_width = self.content_size.width  # (0: before its first layout)
        layout = bar_layout(self.drawn_width or 40, [phrase for _n, phrase in rows])
        top = max(self.scores, key=self.scores.get) if self.scores else None
        for name, phrase in rows:
            if name == UNKNOWN:
                value = 1.0 - max(self.scores.values()) if self.scores else 0.0
            else:
                value = self.scores.get(name, 0.0)
            chosen = name == self.label or (name == UNKNOWN and self.label == UNKNOWN)
            lead = style if name == top or chosen else "grey50"
            text.append("\n")
            text.append_text(bar_row(phrase, value, layout, lead, chosen))
        return text


@dataclass(frozen=True)
class BarLayout:
    """How a panel lays out a pose's bar (cells of the phrase and of the bar):

    - ``beside``: the phrase, then the bar, then the percentage (a wide panel);
    - ``behind``: the bar drawn as the background of the whole phrase (a narrow panel: the
      phrase keeps its room and the row its one line);
    - ``under``: the phrase whole on its line, the bar under it (phrases too long for
      either)."""

    kind: str
    name: int
    cells: int


def bar_layout(room: int, phrases: list[str]) -> BarLayout:
    """The layout that shows every phrase whole in ``room`` cells (see :class:`BarLayout`)."""
    longest = max((cell_len(p) for p in phrases), default=10)
    room = max(room, 12)
    if longest + 1 + MIN_CELLS + 5 <= room:
        return BarLayout("beside", longest, min(BAR_CELLS, room - longest - 1 - 5))
    if longest <= room - 5:
        return BarLayout("behind", room - 5, room - 5)
    return BarLayout("under", min(longest, room), max(min(2 * BAR_CELLS, room - 5), 3))


def bar_row(phrase: str, value: float, layout: BarLayout, style: str, chosen: bool) -> Text:
    """One pose's row: its phrase, its bar in ``style`` and its percentage."""
    percent = Text(f" {value:4.0%}", "bold" if chosen else "dim")
    weight = "bold" if chosen else ""
    row = Text(no_wrap=True, end="")
    if layout.kind == "behind":
        name = set_cell_size(phrase, layout.name)
        filled = round(min(max(float(value), 0.0), 1.0) * layout.cells)
        colour = style.split()[-1]
        cut = _cells_prefix(name, filled)
        row.append(cut, f"{weight} black on {colour}".strip())
        row.append(name[len(cut):], weight)
    else:
        row.append(set_cell_size(phrase, layout.name), weight)
        row.append("\n" if layout.kind == "under" else " ")
        row.append(bar(value, layout.cells), style)
    row.append_text(percent)
    return row


def _cells_prefix(text: str, cells: int) -> str:
    """The longest start of ``text`` that takes at most ``cells`` cells."""
    out, used = [], 0
    for ch in text:
        used += cell_len(ch)
        if used > cells:
            break
        out.append(ch)
    return "".join(out)


UserPanel = PersonPanel
