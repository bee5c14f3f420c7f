"""Text chosen for the room it has: the first wording that fits, wrapped into lines that
fit, a path elided in the middle; and a Static whose height is the lines its text takes.

Lines are wrapped here (Rich's word wrap, in terminal cells) and shown with explicit line
breaks, so the line count used for the height is the count drawn.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Sequence
from pathlib import PurePath

from rich.cells import cell_len
from rich.console import Console
from rich.text import Text
from textual.geometry import Size
from textual.widgets import Static

#: Rich's wrap takes a console for justification only; one, never printed to, serves all.
_CONSOLE = Console(file=io.StringIO(), width=200, color_system=None)


def wrap_lines(text: Text, width: int) -> list[Text]:
    """``text`` word-wrapped into lines of at most ``width`` cells (a word longer than a
    line is folded; its explicit line breaks kept)."""
    lines = list(text.wrap(_CONSOLE, max(int(width), 1), overflow="fold"))
    for line in lines:
        line.rstrip()
    return lines


def wrapped(text: Text, width: int) -> Text:
    """``text`` with line breaks where :func:`wrap_lines` puts them."""
    return Text("\n", end="").join(wrap_lines(text, width))


def fits(text: Text | str, width: int) -> bool:
    """Every line of ``text`` takes at most ``width`` cells."""
    plain = text.plain if isinstance(text, Text) else text
    return all(cell_len(line) <= width for line in plain.split("\n"))


def first_fit(width: int, choices: Sequence[Text]) -> Text:
    """The first of ``choices`` whose lines fit ``width`` (each choice a wording, longest
    first); the last one, wrapped, when none does."""
    for choice in choices:
        if fits(choice, width):
            return choice
    return wrapped(choices[-1], width)


def pack(items: Sequence[str], width: int, sep: str = " · ") -> list[str]:
    """Items (e.g. key hints) packed into lines of ``width`` cells, each item whole on one
    line (an item longer than a line has its own): in their order, unless putting each
    where it first fits takes fewer lines."""

    def packed(first_fit: bool) -> list[str]:
        lines: list[str] = []
        for item in items:
            for i in range(len(lines)) if first_fit else range(len(lines))[-1:]:
                if cell_len(lines[i]) + cell_len(sep) + cell_len(item) <= width:
                    lines[i] += sep + item
                    break
            else:
                lines.append(item)
        return lines

    in_order, fitted = packed(False), packed(True)
    return in_order if len(in_order) <= len(fitted) else fitted


def elide_path(path: str, width: int) -> str:
    """``path`` whole if it takes at most ``width`` cells, else with folders from its middle
    replaced by "…", keeping as many folders as fit, the last ones first
    (``/tmp/…/teach/model.json``, ``…/teach/model.json``), down to ``…/model.json``: the
    file name is never cut."""
    if cell_len(path) <= width:
        return path
    pure = PurePath(path)
    parts = list(pure.parts)
    root = pure.anchor
    if root:
        parts = parts[1:]
    if len(parts) < 2:
        return path
    folders, name = parts[:-1], parts[-1]
    n = len(folders)
    for kept in range(n - 1, -1, -1):
        for tail in range(kept, -1, -1):
            head = kept - tail
            text = "/".join([*folders[:head], "…", *folders[n - tail:], name])
            if head:
                text = root + text
            if cell_len(text) <= width:
                return text
    return "…/" + name


class Fitted(Static):
    """Shows ``content(width)`` (or a fixed Text), wrapped to its width; its height is the
    number of lines that takes (at most ``max_lines``), known to the layout before it is
    drawn; a new content is laid out again only when that number changes. (A Static for
    the queries that read it; its ``update`` is not used.)"""

    DEFAULT_CSS = "Fitted { height: auto; }"

    def __init__(self, content: Callable[[int], Text] | Text, *, id: str | None = None,
                 max_lines: int | None = None, classes: str | None = None) -> None:
        super().__init__(id=id, classes=classes, markup=False)
        self._content = content
        self.max_lines = max_lines
        self._wraps: dict[int, list[Text]] = {}

    def set_content(self, content: Callable[[int], Text] | Text) -> None:
        if isinstance(content, Text) and isinstance(self._content, Text) \
                and content.markup == self._content.markup:
            return  # (e.g. a camera's counters, set at every frame: drawn when they change)
        width = self.content_size.width
        before = len(self._wrapped(width)) if width else None
        self._content = content
        self._wraps.clear()
        self.refresh(layout=before is None or len(self._wrapped(width)) != before)

    def _wrapped(self, width: int) -> list[Text]:
        lines = self._wraps.get(width)
        if lines is None:
            content = self._content(width) if callable(self._content) else self._content
            lines = wrap_lines(content, width)[:self.max_lines]
            self._wraps = {width: lines}  # (one width at a time)
        return lines

    @property
    def lines(self) -> list[str]:
        """The lines shown now (plain text)."""
        return [line.plain for line in self._wrapped(self.content_size.width or 80)]

    def get_content_height(self, container: Size, viewport: Size, width: int) -> int:
        return max(len(self._wrapped(width)), 1) if width else 1

    def render(self) -> Text:
        return Text("\n", no_wrap=True, end="").join(
            self._wrapped(self.content_size.width or 80))


__all__ = ["Fitted", "elide_path", "first_fit", "fits", "pack", "wrap_lines", "wrapped"]
