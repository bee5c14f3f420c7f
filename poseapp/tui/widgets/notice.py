"""The notice bar: missing microphone or model, voice fallback... (hidden when empty)."""

from __future__ import annotations

from textual.widgets import Static


class NoticeBar(Static):
    """One line of notices, newest first, each shown once."""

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
        self.update(" · ".join(self.notices))
        self.display = bool(self.notices)
