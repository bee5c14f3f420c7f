"""The phrase box: where a typed phrase goes, open only while typing.

Keys reach widgets through message queues, so a fast typist's keys can be queued for the
box before it closes (or for the screen before it opens). The box therefore does its
work in its own queue: Enter sends and closes it at once, Escape cancels, and a key that
arrives after it closed is handed back to the screen's bindings (the body's keys). The
screen opens it with a priority binding, which runs before the next key is routed. Its
editing keys (Backspace...) run here too: as bindings they would run in the app's queue,
after characters typed later (at machine speed "cambio" + Backspace came out "cambi").
"""

from __future__ import annotations

from dataclasses import dataclass

from textual import events
from textual.message import Message
from textual.widgets import Input


class PhraseBox(Input):
    """An Input that is open (shown, focused) only between Enter and Enter or Escape."""

    @dataclass
    class Sent(Message):
        """A phrase was sent (the box has already closed)."""

        box: PhraseBox
        text: str

    def __init__(self, placeholder: str = "", *, id: str | None = "say") -> None:
        super().__init__(placeholder=placeholder, id=id)
        self.is_open = False
        self.display = False

    def open(self) -> None:
        self.is_open = True
        self.display = True
        self.screen.set_focus(self)

    def close(self) -> None:
        self.is_open = False
        self.clear()
        self.display = False
        self.screen.set_focus(None)

    async def _on_key(self, event: events.Key) -> None:
        if not self.is_open:  # typed after Enter closed the box: these are the body's keys
            event.stop()
            event.prevent_default()
            await self._replay(event.key)
            return
        if event.key == "enter":
            event.stop()
            event.prevent_default()
            text = self.value.strip()
            self.close()
            if text:
                self.post_message(self.Sent(self, text))
            return
        if event.key == "escape":
            event.stop()
            event.prevent_default()
            self.close()
            return
        own = self._bindings.key_to_bindings.get(event.key)
        if own:  # editing keys (Backspace, arrows...): here, in order with the characters
            event.stop()
            event.prevent_default()
            await self.run_action(own[0].action)
            return
        await super()._on_key(event)

    async def _replay(self, key: str) -> None:
        active = self.screen.active_bindings.get(key)
        if active is not None and active.enabled:
            await self.app.run_action(active.binding.action, active.node)
