"""Small dialogs: a path prompt (save the model as, open a model, continue a session) and
the demo's last page."""

from __future__ import annotations

from rich.table import Table
from rich.text import Text
from textual import on
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical, VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Footer, Input, Static

from poseapp.tui.screens.common import PoseScreen
from poseapp.tui.widgets.header import ScreenHeader


class PathPrompt(ModalScreen[str | None]):
    """Ask for a path; dismissed with the text (Enter) or None (Escape)."""

    BINDINGS = [Binding("ctrl+q", "app.quit", "quit", priority=True),
                Binding("f1", "app.help", "help", priority=True),
                Binding("escape", "dismiss(None)", "cancel")]
    HELP = "Type a path (a folder or a file), then Enter; Esc goes back without one."

    def __init__(self, title: str, value: str = "", placeholder: str = "") -> None:
        super().__init__()
        self.title_text = title
        self.value = value
        self.placeholder = placeholder

    def compose(self) -> ComposeResult:
        with Vertical(id="prompt-box"):
            yield Static(Text(self.title_text, "bold"))
            yield Input(self.value, placeholder=self.placeholder, id="prompt-input")
            yield Static(Text("Enter accepts, Esc cancels", "dim"))
        yield Footer(compact=True)

    @on(Input.Submitted)
    def _submitted(self, event: Input.Submitted) -> None:
        self.dismiss(event.value.strip() or None)


class DemoEndScreen(PoseScreen):
    """The demo's last page: how well the people never seen in training were recognized."""

    TITLE = "poseapp demo: results"
    HELP = "The demo is over: these are the scores on people the tree never saw."
    BINDINGS = [Binding("q", "app.quit", "quit", show=False),
                Binding("escape", "app.quit", "quit", show=False)]

    def __init__(self, lines: list[str]) -> None:
        super().__init__()
        self.lines = lines

    #: What a user can do after the demo.
    NEXT = [("poseapp teach -o SESSION_DIR", "teach your own poses, by voice or typed"),
            ("poseapp recognize --model SESSION_DIR/model.json", "recognize them live"),
            ("poseapp demo -o DIR", "run the demo again and keep its folder"),
            ("q, esc or ctrl+q", "leave")]

    def compose(self) -> ComposeResult:
        yield ScreenHeader()
        with VerticalScroll(id="demo-end"):
            yield Static("\n".join(self.lines), id="demo-lines", markup=False)
        next_steps = Table(box=None, pad_edge=False, show_header=False, title="next",
                           title_justify="left", title_style="bold")
        next_steps.add_column(style="bold", no_wrap=True)
        next_steps.add_column()
        for command, what in self.NEXT:
            next_steps.add_row(command, what)
        yield Static(next_steps, id="demo-next")
        yield Footer(compact=True)

    def on_mount(self) -> None:
        self.query_one("#demo-end").border_title = "what the demo measured"
