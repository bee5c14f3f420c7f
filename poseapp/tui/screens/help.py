"""The help screen: what the screen underneath is for, its keys, and the spoken words."""

from __future__ import annotations

from rich.table import Table
from rich.text import Text
from textual.actions import parse as parse_action
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.screen import ModalScreen, Screen
from textual.widgets import Footer, Static

#: The grammar's command words, per language (what the labeler understands).
SPOKEN = {
    "es": [("de pie girado a la izquierda", "a pose: position, action, direction"),
           ("girado a la derecha", "keeps the last position"),
           ("cambio", "a transition: the next frames are not used"),
           ("borra eso / deshacer", "drop the last segment"),
           ("para", "end the session and train the tree")],
    "en": [("standing turned left", "a pose: position, action, direction"),
           ("change", "a transition"), ("undo", "drop the last segment"),
           ("stop", "end the session and train the tree")],
    "ko": [("일어서 돌아서 왼쪽", "a pose"), ("변경", "a transition"),
           ("정지", "end the session and train the tree")],
}


#: Textual's own keys, not poseapp's (focus moves, copying).
_TEXTUAL_KEYS = {"tab", "shift+tab", "ctrl+c", "super+c"}


def keys_table(screen: Screen) -> Table:
    """Every binding of ``screen`` and the app, one row per action (no duplicates)."""
    table = Table(box=None, pad_edge=False, show_header=False)
    table.add_column(style="bold")
    table.add_column()
    seen: set[str] = set()
    nodes = [screen, screen.app]
    for node in nodes:
        for binding in node._bindings.key_to_bindings.values():
            for b in binding:
                if not isinstance(b, Binding) or not b.description or b.description in seen \
                        or b.key in _TEXTUAL_KEYS:
                    continue
                if node is screen:
                    namespace, name, params = parse_action(b.action)
                    if not namespace and screen.check_action(name, params) is False:
                        continue  # not available on this screen now
                seen.add(b.description)
                table.add_row(b.key_display or screen.app.get_key_display(b), b.description)
    return table


class HelpScreen(ModalScreen[None]):
    """Shown over any screen (F1 or ?); Escape, F1 or q closes it."""

    BINDINGS = [Binding("ctrl+q", "app.quit", "quit", priority=True),
                Binding("escape,f1,q,question_mark", "dismiss", "close help")]

    def __init__(self, under: Screen, language: str = "es") -> None:
        super().__init__()
        self.under = under
        self.language = language

    def compose(self) -> ComposeResult:
        with VerticalScroll(id="help-box"):
            about = getattr(self.under, "HELP", "")
            if about:
                yield Static(Text(about), id="help-about")
            yield Static(keys_table(self.under), id="help-keys")
            words = SPOKEN.get(self.language)
            if words and type(self.under).__name__ == "TeachScreen":
                table = Table(box=None, pad_edge=False, show_header=False, title="say",
                              title_justify="left")
                table.add_column(style="bold")
                table.add_column()
                for said, meaning in words:
                    table.add_row(f"“{said}”", meaning)
                yield Static(table, id="help-words")
            yield Static(Text("ctrl+p opens the command palette: teach, recognize, open a "
                              "model, continue a session, quit.", "dim"), id="help-palette")
        yield Footer(compact=True)

    def on_mount(self) -> None:
        box = self.query_one("#help-box")
        box.border_title = f"help: {getattr(self.under, 'TITLE', '') or 'poseapp'}"
        box.border_subtitle = "esc closes"
