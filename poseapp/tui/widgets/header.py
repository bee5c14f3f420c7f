"""The screens' header: Textual's ``Header``, with a title update that cannot crash the app.

Textual 8's ``Header`` sets its title from a watcher that looks up its ``HeaderTitle`` child
and lets ``NoMatches`` escape when the child is not there: seen under load when a screen is
pushed while the previous screen's header is still being set up, and the app then stopped
with a traceback. Here a missing title widget is tried again after the next refresh, once.
"""

from __future__ import annotations

from textual.css.query import NoMatches
from textual.dom import NoScreen
from textual.events import Mount
from textual.widgets import Header

try:
    from textual.widgets._header import HeaderTitle  # the title widget Header composes
except ImportError:  # a Textual that moved it: its Header as it is
    HeaderTitle = None


class ScreenHeader(Header):
    """``Header`` with a title watcher that tolerates a title widget not (yet) mounted."""

    def _on_mount(self, event: Mount) -> None:
        if HeaderTitle is None:
            return
        # Replaces Header's handler (and Widget's, which only shows scroll bars: a header has
        # none): the same four watches, with the safe update.
        event.prevent_default()

        def update(retry: bool) -> None:
            try:
                self.query_one(HeaderTitle).update(self.format_title())
            except NoScreen:
                pass
            except NoMatches:
                if retry and self.is_attached:
                    self.call_after_refresh(update, False)

        def set_title() -> None:
            update(True)

        for owner in (self.app, self.screen):
            self.watch(owner, "title", set_title)
            self.watch(owner, "sub_title", set_title)


__all__ = ["ScreenHeader"]
