"""Recognition panels: per person, the announced pose and a live bar for every pose."""

from __future__ import annotations

from rich.text import Text
from textual.widgets import Static

from poseapp.events import UNKNOWN
from poseapp.tui.phrases import NONE_OF_THEM, label_phrase
from poseapp.tui.widgets.body import user_style

BAR_CELLS = 12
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
        text = Text(no_wrap=True, overflow="ellipsis")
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
        room = self.content_size.width or 40
        width = max((len(label_phrase(c, self.language)) for c in self.pose_classes), default=10)
        width = min(width, 30, max(room - 6 - 6, 8))
        cells = max(min(BAR_CELLS, room - width - 6), 3)
        top = max(self.scores, key=self.scores.get) if self.scores else None
        for name in [*self.pose_classes, UNKNOWN]:
            if name == UNKNOWN:
                value = 1.0 - max(self.scores.values()) if self.scores else 0.0
                phrase = NONE_OF_THEM
            else:
                value = self.scores.get(name, 0.0)
                phrase = label_phrase(name, self.language)
            chosen = name == self.label or (name == UNKNOWN and self.label == UNKNOWN)
            text.append("\n")
            text.append(f"{phrase[:width]:<{width}} ", "bold" if chosen else "")
            text.append(bar(value, cells), style if name == top or chosen else "grey50")
            text.append(f" {value:4.0%}", "bold" if chosen else "dim")
        return text


UserPanel = PersonPanel
