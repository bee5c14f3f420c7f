"""What every screen shares: the quit and help keys (shown first in the footer, so they are
never cut off), the simulator's steering keys, and the live-session timer."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rich.cells import cell_len
from rich.text import Text
from textual.binding import Binding
from textual.screen import Screen
from textual.widgets import Static

from poseapp.tui.drivers import SessionDriver, SimulatorControl
from poseapp.tui.messages import SessionRecord
from poseapp.tui.widgets import NoticeBar, SkeletonView, TopView
from poseapp.tui.widgets.fitted import Fitted, first_fit, pack

#: Screen refresh while frames move: frames are pulled and the views redrawn this often (Hz).
REFRESH_HZ = 24

QUIT_AND_HELP = [
    Binding("ctrl+q", "app.quit", "quit", priority=True),
    Binding("f1", "app.help", "help", priority=True),
    Binding("question_mark", "app.help", "help", show=False),
]

SIMULATOR_BINDINGS = [
    Binding("s", "position('SIT')", "sit", show=False),
    Binding("t", "position('STAND')", "stand", show=False),
    Binding("1", "action('TURNED')", "turned", show=False),
    Binding("2", "action('LOOKING')", "looking", show=False),
    Binding("3", "action('POINTING')", "pointing", show=False),
    Binding("j", "direction('LEFT')", "left", show=False),
    Binding("k", "direction('FORWARD')", "forward", show=False),
    Binding("l", "direction('RIGHT')", "right", show=False),
    Binding("left", "walk(-1, 0)", "walk left", show=False),
    Binding("right", "walk(1, 0)", "walk right", show=False),
    Binding("up", "walk(0, 1)", "walk away", show=False),
    Binding("down", "walk(0, -1)", "walk closer", show=False),
]
_SIMULATOR_ACTIONS = {"position", "action", "direction", "walk"}
#: The steering keys in one line under the body (the footer keeps quit and help).
SIMULATOR_LEGEND = "s/t sit/stand · 1/2/3 turned/looking/pointing · j/k/l left/front/right · ←↑↓→ walk"


class PoseScreen(Screen):
    """Base of every poseapp screen: quit and help in the footer, first."""

    BINDINGS = QUIT_AND_HELP
    #: Lines for the help screen (what this screen is for), besides its keys.
    HELP = ""


class LiveScreen(PoseScreen):
    """Teach and recognize: the driver's timer, the notice bar, the body views and the
    simulator's steering keys (hidden when the frames come from elsewhere)."""

    driver: SessionDriver
    control: SimulatorControl | None

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action in _SIMULATOR_ACTIONS:
            return self.control is not None
        return True

    @property
    def notice_bar(self) -> NoticeBar:
        return self.query_one(NoticeBar)

    def _start_driver(self) -> None:
        self.driver.subscribe(lambda record: self.post_message(SessionRecord(record)))
        self.driver.start()
        self._timer = self.set_interval(1 / REFRESH_HZ, self.refresh_frame)

    def refresh_frame(self) -> None:
        raise NotImplementedError

    def _draw_bodies(self) -> dict:
        """Pull the frames that are due and redraw both body views; returns the latest."""
        self.driver.pump()
        latest = self.driver.latest
        self.query_one("#front", SkeletonView).show(latest)
        self.query_one("#top", TopView).show(latest)
        source = self.driver.frames
        if getattr(source, "notice", None):  # a camera: who it tracks, pictures dropped
            line = Text(f"{source.description}: {source.stats.line()}", style="dim")
            self.query_one("#body-pose", Fitted).set_content(line)  # (drawn if it changed)
        return latest

    def _steered(self, label: str) -> None:
        self.query_one("#body-pose", Fitted).set_content(simulated_body(label))

    def action_position(self, position: str) -> None:
        if self.control is not None:
            self._steered(self.control.set_position(position))

    def action_action(self, action: str) -> None:
        if self.control is not None:
            self._steered(self.control.set_action(action))

    def action_direction(self, direction: str) -> None:
        if self.control is not None:
            self._steered(self.control.set_direction(direction))

    def action_walk(self, dx: int, dz: int) -> None:
        if self.control is not None:
            self.control.walk(dx, dz)


def body_views(control: SimulatorControl | None) -> Any:
    """The front and top views, and under them the simulated body's pose and keys."""
    from textual.containers import Vertical

    with Vertical(id="body"):
        front = SkeletonView(id="front")
        front.border_title = "front view"
        yield front
        top = TopView(id="top")
        top.border_title = "from above"
        yield top
        yield Fitted(simulated_body(control.label) if control else Text(), id="body-pose")
        if control is not None:
            yield Fitted(simulator_legend, id="legend")


def simulated_body(label: str) -> Callable[[int], Text]:
    """The steered body's pose, worded for the room: ``simulated body: STAND_TURNED_LEFT``,
    shorter when narrow, wrapped when even that does not fit."""
    return lambda width: first_fit(width, [
        Text.assemble(("simulated body: ", "dim"), label),
        Text.assemble(("simulated: ", "dim"), label)])


def simulator_legend(width: int) -> Text:
    """The steering keys: one line when there is room, else each key group whole, packed
    into as few lines as fit."""
    if cell_len(SIMULATOR_LEGEND) <= width:
        return Text(SIMULATOR_LEGEND, "dim")
    return Text("\n".join(pack(SIMULATOR_LEGEND.split(" · "), width)), "dim")


def update_static(static: Static, content: Text) -> None:
    """Update a Static only when its text changes (no repaint for nothing), and without a
    layout pass when its size cannot change (a fixed height and a width that does not follow
    the text): a layout pass re-renders every widget of the screen, at 24 Hz the largest
    cost of a screen that shows a clock."""
    if getattr(static, "_shown", None) != content.markup:
        static._shown = content.markup  # type: ignore[attr-defined]
        static.update(content, layout=not fixed_size(static))


def fixed_size(widget: Any) -> bool:
    """True when the widget's size does not depend on its content (its height is a number
    of cells and its width is not ``auto``)."""
    from textual.css.scalar import Unit

    height, width = widget.styles.height, widget.styles.width
    return (height is not None and height.unit == Unit.CELLS
            and (width is None or width.unit != Unit.AUTO))
