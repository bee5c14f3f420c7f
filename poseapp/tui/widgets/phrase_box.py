"""The phrase box: where a typed phrase goes, open only while typing.

Keys reach widgets through message queues, one per widget, and Textual sends a key to the
focused widget's queue. If the box took the focus, the keys typed just before Enter would
wait in the screen's queue while the ones typed after it went to the box's, and the two
queues run in no fixed order: at machine typing speed a body key typed before Enter was
lost (Textual hides a screen's letter keys while an Input has the focus), or ran after a
body key typed later. So the box never takes the focus: every key goes to the screen, in
the order typed, and the screen hands the box the keys typed while it is open
(:meth:`PhraseBox.feed`). The box still looks focused (cursor, colours) while open. Its
editing keys (Backspace...) run in that same order too: as app bindings they would run
after characters typed later (at machine speed "cambio" + Backspace came out "cambi").
"""

from __future__ import annotations

from dataclasses import dataclass

from textual import events
from textual.message import Message
from textual.widgets import Input


class PhraseBox(Input, can_focus=False):
    """An Input that is open (shown, looking focused) only between Enter and Enter or
    Escape; the screen feeds it the keys typed meanwhile."""

    @dataclass
    class Sent(Message):
        """A phrase was sent (the box has already closed)."""

        box: PhraseBox
        text: str

    def __init__(self, placeholder: str = "", *, id: str | None = "say") -> None:
        super().__init__(placeholder=placeholder, id=id)
        self.is_open = False
        self.display = False
        self.cursor_blink = False  # a steady cursor: the box never has the real focus

    def open(self) -> None:
        self.is_open = True
        self.display = True
        self.has_focus = True  # how it looks: the keys come from the screen (see the module doc)
        self.refresh()

    def close(self) -> None:
        self.is_open = False
        self.clear()
        self.display = False
        self.has_focus = False
        self.refresh()

    async def feed(self, event: events.Key) -> bool:
        """Take one key typed while the box is open; True when the box used it (Enter sends
        and closes, Escape cancels, editing keys edit, printable characters are typed)."""
        if not self.is_open:
            return False
        if event.key == "enter":
            text = self.value.strip()
            self.close()
            if text:
                self.post_message(self.Sent(self, text))
            return True
        if event.key == "escape":
            self.close()
            return True
        own = self._bindings.key_to_bindings.get(event.key)
        if own:  # Backspace, arrows, ctrl+w...
            await self.run_action(own[0].action)
            return True
        if event.character is not None and event.character.isprintable():
            self.insert_text_at_cursor(event.character)
            return True
        return False

    def paste(self, text: str) -> None:
        """Pasted text (one line of it) at the cursor."""
        if self.is_open:
            self.insert_text_at_cursor(" ".join(text.splitlines()))
