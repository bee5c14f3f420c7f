"""The notice bar: missing microphone or model, voice fallback... (hidden when empty)."""

from __future__ import annotations

from rich.text import Text
from textual.widgets import Static


class NoticeBar(Static):
    """A line per notice, newest first, each shown once; a line too long for the terminal
    ends in "…" (screens put the action first and the details where there is room)."""

    def __init__(self, notices: list[str] | None = None, *, id: str | None = "notice") -> None:
        super().__init__(id=id, markup=False)
        self.notices: list[str] = list(dict.fromkeys(notices or []))

    def on_mount(self) -> None:
        self._show()

    def add(self, text: str) -> None:
        """Show ``text`` first (once)."""
        self.notices = [text, *(n for n in self.notices if n != text)]
        self._show()

    def drop(self, text: str) -> None:
        self.notices = [n for n in self.notices if n != text]
        self._show()

    def _show(self) -> None:
        self.update(Text("\n".join(self.notices), no_wrap=True, overflow="ellipsis"))
        self.display = bool(self.notices)
