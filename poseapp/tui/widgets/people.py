"""Recognition panels: per person, the announced pose and a live bar for every pose."""

from __future__ import annotations

from dataclasses import dataclass

from rich.cells import cell_len, set_cell_size
from rich.text import Text
from textual.geometry import Size
from textual.widgets import Static

from poseapp.events import UNKNOWN
from poseapp.tui.phrases import NONE_OF_THEM, label_phrase
from poseapp.tui.widgets.body import user_style
from poseapp.tui.widgets.fitted import wrap_lines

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
        self._reserved_width = -1
        self._reserved = [1, 0]  # lines kept for the headline and for the sentence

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
            lines = text.plain.count("\n")
            layout = self._shown is None or lines != self._shown.count("\n")
            self._shown = text.markup
            self.update(text, layout=layout)  # (a layout pass only when the height changes)

    def _headline(self, label: str | None, confidence: float) -> Text:
        style = user_style(self.user)
        text = Text(end="")
        text.append(f"{person_name(self.user)}  ", style)
        if self.lost:
            text.append("tracking lost", "italic")
        elif label is None:
            text.append("watching…", "italic")
        else:
            text.append(label_phrase(label, self.language), style)
            if label != UNKNOWN:  # (an untaught pose has no confidence: its bar says how sure)
                text.append(f"  {confidence:.0%}")
        return text

    def get_content_height(self, container: Size, viewport: Size, width: int) -> int:
        """The lines :meth:`describe` takes at ``width`` (known to the layout before the
        panel is drawn at that width: its height changes with the width)."""
        return self.describe(width).plain.count("\n") + 1 if width else 0

    def describe(self, width: int | None = None) -> Text:
        """The panel's lines, each whole at its width: the headline (name, announced pose,
        confidence) and the last sentence wrapped, every bar row on one line. The headline
        and the sentence keep the room the longest of theirs took (a panel's height changes
        only when a longer one comes: the people below it do not jump at every pose)."""
        if width is None:
            self.drawn_width = width = self.content_size.width  # (0: before its layout)
        width = width or 40
        if width != self._reserved_width:  # the room each part keeps, at this width
            self._reserved_width = width
            longest = max((len(wrap_lines(self._headline(label, 1.0), width))
                           for label in [None, *self.pose_classes, UNKNOWN]), default=1)
            self._reserved = [longest, 0]
        lines = wrap_lines(self._headline(self.label, self.confidence), width)
        if self.lost:
            return Text("\n", no_wrap=True, end="").join(lines)
        if self.sentence:
            said = wrap_lines(Text(f"“{self.sentence}”", "italic"), width)
            self._reserved[1] = max(self._reserved[1], len(said))
        else:
            said = []
        room = sum(self._reserved)
        lines += said
        lines += [Text("")] * (room - len(lines))  # (blank lines under the sentence)
        text = Text("\n", no_wrap=True, end="").join(lines)
        style = user_style(self.user)
        rows = [(name, NONE_OF_THEM if name == UNKNOWN else label_phrase(name, self.language))
                for name in [*self.pose_classes, UNKNOWN]]
        layout = bar_layout(width, [phrase for _n, phrase in rows])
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
