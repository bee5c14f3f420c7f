"""Screens of the poseapp TUI: teaching, the training result, recognition, the demo's end.

Screens only show things and turn keys into calls: the drivers (:mod:`poseapp.tui.drivers`)
feed the session objects, which do the work.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

from rich.text import Text
from textual import on
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.screen import Screen
from textual.widget import Widget
from textual.widgets import DataTable, Footer, Header, Input, RichLog, Static

from poseapp import records
from poseapp.tui.drivers import RecognizeDriver, SimulatorControl, TeachDriver
from poseapp.tui.widgets import NoticeBar, SkeletonView, TopView, UserPanel, user_style

W = TypeVar("W", bound=Widget)

LOADING_SPEECH = "loading speech recognition…"
#: Phrases shown in the typing box, per grammar language.
TYPING_EXAMPLES = {
    "es": "de pie girado a la izquierda / cambio / para",
    "en": "standing turned left / change / stop",
    "ko": "일어서 돌아서 왼쪽 / 변경 / 정지",
}

#: Screen refresh: frames are pulled and the views redrawn this often (Hz).
REFRESH_HZ = 24

SIMULATOR_BINDINGS = [
    Binding("s", "position('SIT')", "sit"),
    Binding("t", "position('STAND')", "stand"),
    Binding("1", "action('TURNED')", "turned"),
    Binding("2", "action('LOOKING')", "looking"),
    Binding("3", "action('POINTING')", "pointing"),
    Binding("j", "direction('LEFT')", "left"),
    Binding("k", "direction('FORWARD')", "forward"),
    Binding("l", "direction('RIGHT')", "right"),
    Binding("left", "walk(-1, 0)", "walk", key_display="←↑↓→"),
    Binding("right", "walk(1, 0)", "walk", show=False),
    Binding("up", "walk(0, 1)", "walk", show=False),
    Binding("down", "walk(0, -1)", "walk", show=False),
]
_SIMULATOR_ACTIONS = {"position", "action", "direction", "walk"}


class SimulatorKeysMixin:
    """Steering keys for a simulated body (hidden when the frames come from elsewhere)."""

    control: SimulatorControl | None

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action in _SIMULATOR_ACTIONS:
            return self.control is not None
        return True

    def _steered(self, label: str) -> None:
        self.query_one("#body-pose", Static).update(Text.assemble(("simulated body: ", "dim"),
                                                                  label))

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


class _LiveSessionMixin:
    """What the teach and recognize screens share: the notice bar, the session driver's
    timer, and drawing the latest bodies."""

    @property
    def notice_bar(self) -> NoticeBar:
        return self.query_one(NoticeBar)  # type: ignore[attr-defined]

    def _start_driver(self) -> None:
        self.driver.start()  # type: ignore[attr-defined]
        self._timer = self.set_interval(1 / REFRESH_HZ, self.refresh_frame)  # type: ignore[attr-defined]

    def _draw_bodies(self) -> dict:
        """Pull the frames that are due and redraw both body views; returns the latest."""
        self.driver.pump()  # type: ignore[attr-defined]
        latest = self.driver.latest  # type: ignore[attr-defined]
        self.query_one("#front", SkeletonView).show(latest)  # type: ignore[attr-defined]
        self.query_one("#top", TopView).show(latest)  # type: ignore[attr-defined]
        source = self.driver.frames  # type: ignore[attr-defined]
        if getattr(source, "notice", None):  # a camera: who it tracks, pictures dropped
            _update(self.query_one("#body-pose", Static),  # type: ignore[attr-defined]
                    Text(f"{source.description}: {source.stats.line()}", style="dim"))
        return latest


def _update(static: Static, content: Text) -> None:
    """Update a Static only when its text changes (no repaint for nothing)."""
    if getattr(static, "_shown", None) != content.markup:
        static._shown = content.markup  # type: ignore[attr-defined]
        static.update(content)


def _unfocusable(widget: W) -> W:
    """Logs and tables only show things: keys stay with the screen (the body's keys)."""
    widget.can_focus = False
    return widget


def _body_views(control: SimulatorControl | None) -> ComposeResult:
    with Vertical(id="body"):
        yield SkeletonView(id="front")
        yield TopView(id="top")
        yield Static(
            Text.assemble(("simulated body: ", "dim"), control.label) if control else "",
            id="body-pose",
        )


class TeachScreen(SimulatorKeysMixin, _LiveSessionMixin, Screen):
    """Teaching: the body, the current label segment, frames per label, what was heard."""

    TITLE = "poseapp teach"
    AUTO_FOCUS = ""  # keys steer the body until Enter focuses the phrase input
    BINDINGS = [
        Binding("enter", "focus_say", "type a phrase"),
        Binding("escape", "blur_say", "keys to the body", show=False),
        *SIMULATOR_BINDINGS,
    ]

    def __init__(self, driver: TeachDriver, control: SimulatorControl | None = None,
                 notices: list[str] | None = None,
                 on_result: Callable[[dict[str, Any], list[str]], None] | None = None) -> None:
        super().__init__()
        self.driver = driver
        self.control = control
        self.notices = list(notices or [])
        self.on_result = on_result
        self._segment = "waiting for a label"
        self.warnings: list[str] = []

    def compose(self) -> ComposeResult:
        yield Header()
        yield NoticeBar(self.notices)
        with Horizontal(id="main"):
            yield from _body_views(self.control)
            with Vertical(id="side"):
                yield Static(id="segment")
                yield _unfocusable(DataTable(id="counts", cursor_type="none", zebra_stripes=True))
                yield _unfocusable(RichLog(id="heard", markup=False, wrap=True, min_width=20,
                                          max_lines=500))
        language = getattr(getattr(self.driver.session, "grammar", None), "language", "")
        example = TYPING_EXAMPLES.get(language)
        yield Input(id="say", placeholder="type what you would say, Enter to send"
                    + (f" (e.g. {example})" if example else ""))
        yield Footer()

    def on_mount(self) -> None:
        table = self.query_one("#counts", DataTable)
        table.add_column("label", key="label")
        table.add_column("frames", key="frames")
        self.query_one("#heard", RichLog).border_title = "heard"
        table.border_title = "frames per label"
        self._show_segment()
        if self.control is None:
            self.query_one("#say", Input).focus()
        self._start_driver()

    # -- the frame path ----------------------------------------------------------------

    def refresh_frame(self) -> None:
        """Pull frames, redraw the body, apply the session's records (never blocks)."""
        self._draw_bodies()
        for record in self.driver.drain():
            self.apply(record)
        self._show_counts()
        self._show_segment()

    def apply(self, data: dict[str, Any]) -> None:
        """Show one record of the session (a :mod:`poseapp.records` JSON object), or the
        driver's ``result`` message."""
        if data.get("event") == "result":
            self._timer.stop()  # the session is over: stop pulling frames
            self._segment = "trained" if data["result"].model_path else "finished (no model)"
            if self.on_result is not None:
                self.on_result(data, self.warnings)
            else:
                self.app.push_screen(ResultScreen(data, self.warnings))
            return
        record = records.from_json(data)
        log = self.query_one("#heard", RichLog)
        t = record.t if record is not None else 0.0
        if isinstance(record, records.Utterance):
            log.write(Text.assemble((f"{t:7.2f} ", "dim"), ("heard ", "dim"),
                                    (f"“{record.text}”", "bold")))
        elif isinstance(record, records.Command):
            self._on_command(record, log, t)
        elif isinstance(record, records.Rejected):
            log.write(Text.assemble((f"{t:7.2f} ", "dim"), ("rejected: ", "bold red"),
                                    record.reason or "not a command"))
        elif isinstance(record, records.SegmentOpen):
            self._segment = record.label
        elif isinstance(record, records.Transition):
            self._segment = "transition"
        elif isinstance(record, records.SegmentDropped):
            log.write(Text.assemble((f"{t:7.2f} ", "dim"), ("dropped ", "bold yellow"),
                                    f"{record.label} ({record.why})"))
        elif isinstance(record, records.Warning):
            self.warnings.append(record.message)
            log.write(Text.assemble((f"{t:7.2f} ", "dim"), ("warning: ", "bold yellow"),
                                    record.message))
        elif isinstance(record, records.Trained):
            log.write(Text.assemble((f"{t:7.2f} ", "dim"), ("trained ", "bold green"),
                                    record.model))
        elif isinstance(record, records.SpeechLoading):
            self.notice_bar.add(LOADING_SPEECH)
        elif isinstance(record, records.SpeechReady):
            self.notice_bar.drop(LOADING_SPEECH)
        elif isinstance(record, records.SpeechUnavailable):
            self.notice_bar.drop(LOADING_SPEECH)
            self.notice_bar.add(f"speech recognition unavailable: {record.message} "
                                "(press Enter and type what you would say)")
        elif isinstance(record, records.Notice):
            self.notice_bar.add(record.message)
        elif isinstance(record, records.Error):
            self.notice_bar.add(f"error: {record.message}")

    def _on_command(self, record: records.Command, log: RichLog, t: float) -> None:
        kind = record.kind
        if kind == "REJECT":
            return  # the "rejected" record says why
        what = {"LABEL": record.label or "", "CHANGE": "change (transition)",
                "STOP": "stop: training…", "UNDO": "undo: last segment dropped"}.get(kind, kind)
        extra = " (position kept from before)" if record.position_inferred else ""
        log.write(Text.assemble((f"{t:7.2f} ", "dim"), ("→ ", "bold"), (what, "bold green"),
                                extra))
        if kind == "STOP":
            self._segment = "training…"

    def _show_counts(self) -> None:
        table = self.query_one("#counts", DataTable)
        counts = self.driver.snapshot.counts
        for label in sorted(counts):
            value = str(counts[label])
            if label in table.rows:
                if table.get_cell(label, "frames") != value:
                    table.update_cell(label, "frames", value)
            else:
                table.add_row(label, value, key=label)

    def _show_segment(self) -> None:
        snap = self.driver.snapshot
        style = "bold green" if self._segment not in ("transition", "waiting for a label") \
            else "bold yellow"
        _update(self.query_one("#segment", Static), Text.assemble(
            ("now: ", "dim"), (self._segment, style),
            (f"\nt={snap.now:6.1f}s  {snap.frames_seen} frames"
             + (f", {snap.waiting} not yet counted" if snap.waiting and not snap.finished else ""),
             "dim"),
        ))

    # -- typing ------------------------------------------------------------------------

    @on(Input.Submitted, "#say")
    def say(self, event: Input.Submitted) -> None:
        if self.driver.say(event.value) is not None:
            event.input.clear()

    def action_focus_say(self) -> None:
        self.query_one("#say", Input).focus()

    def action_blur_say(self) -> None:
        self.set_focus(None)


class ResultScreen(Screen):
    """After STOP: the training summary, its warnings and the tree as J48 prints it."""

    TITLE = "poseapp: what was learnt"
    BINDINGS = [
        Binding("enter", "continue", "continue"),
        Binding("q", "app.quit", "quit", show=False),
        Binding("escape", "app.quit", "quit", show=False),
    ]

    def __init__(self, record: dict[str, Any], warnings: list[str] | None = None,
                 on_continue: Callable[[], None] | None = None) -> None:
        super().__init__()
        self.record = record
        self.warnings = list(warnings or [])
        self.on_continue = on_continue

    def compose(self) -> ComposeResult:
        yield Header()
        yield Static(summary_text(self.record, self.warnings), id="summary")
        with VerticalScroll(id="tree-box"):
            yield Static(Text(self.record.get("tree") or "no model was trained", no_wrap=True),
                         id="tree")
        yield Footer()

    def on_mount(self) -> None:
        box = self.query_one("#tree-box")
        box.border_title = "the decision tree"
        box.focus()

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action == "continue":
            return self.on_continue is not None
        return True

    def action_continue(self) -> None:
        if self.on_continue is not None:
            callback, self.on_continue = self.on_continue, None
            callback()


def summary_text(record: dict[str, Any], warnings: list[str] | None = None) -> Text:
    """The training summary: where things are, frames per label, accuracy, warnings."""
    result, training = record["result"], record.get("training") or {}
    text = Text()
    if result.model_path is not None:
        text.append("model saved: ", "bold green")
        text.append(f"{result.model_path}\n")
    else:
        text.append("no model was trained ", "bold red")
        text.append("(teach at least two poses, each held a few seconds)\n")
    text.append("session folder: ", "dim")
    text.append(f"{result.out_dir}\n")
    counts = dict(training.get("frames_per_label") or result.counts)
    if counts:
        text.append("frames per label: ", "dim")
        text.append(", ".join(f"{label} {n}" for label, n in sorted(counts.items())) + "\n")
    if training.get("feature_set"):
        text.append("feature set: ", "dim")
        text.append(str(training["feature_set"]))
        tree = training.get("tree") or {}
        if tree:
            text.append(f"   tree: {tree.get('leaves')} leaves, depth {tree.get('depth')}")
        cv = (training.get("cross_validation") or {}).get("accuracy")
        if isinstance(cv, (int, float)):
            text.append(f"   cross-validated accuracy: {cv:.1%}")
        text.append("\n")
    for message in dict.fromkeys(warnings or []):
        text.append("warning: ", "bold yellow")
        text.append(f"{message}\n")
    text.rstrip()
    return text


class RecognizeScreen(SimulatorKeysMixin, _LiveSessionMixin, Screen):
    """Recognition: a panel per tracked user, the teller's announcements, the body."""

    TITLE = "poseapp recognize"
    AUTO_FOCUS = ""
    BINDINGS = [*SIMULATOR_BINDINGS]

    def __init__(self, driver: RecognizeDriver, control: SimulatorControl | None = None,
                 notices: list[str] | None = None, teller: Any = None,
                 on_end: Callable[[dict[str, Any]], None] | None = None) -> None:
        super().__init__()
        self.driver = driver
        self.control = control
        self.notices = list(notices or [])
        self.teller = teller
        self.on_end = on_end
        self._teller_notice_shown = False

    def compose(self) -> ComposeResult:
        yield Header()
        yield NoticeBar(self.notices)
        with Horizontal(id="main"):
            yield from _body_views(self.control)
            with Vertical(id="side"):
                yield VerticalScroll(id="users")
                yield _unfocusable(RichLog(id="announcements", markup=False, wrap=True,
                                           min_width=20, max_lines=500))
        yield Footer()

    def on_mount(self) -> None:
        log = self.query_one("#announcements", RichLog)
        log.border_title = "announcements"
        self.query_one("#users").border_title = "people"
        self._start_driver()

    def refresh_frame(self) -> None:
        latest = self._draw_bodies()
        users = self.query_one("#users", VerticalScroll)
        shown = {panel.user: panel for panel in users.query(UserPanel)}
        for user in sorted(set(latest) - set(shown)):
            users.mount(UserPanel(user))
        for user, panel in shown.items():
            if user not in latest:
                panel.remove()
        for record in self.driver.drain():
            self.apply(record)
        self._check_teller()

    def apply(self, data: dict[str, Any]) -> None:
        """Show one record of the session (a :mod:`poseapp.records` JSON object)."""
        record = records.from_json(data)
        if isinstance(record, records.Pose):
            for panel in self.query(f"#user-{record.user}"):
                if isinstance(panel, UserPanel):
                    panel.lost = False
                    panel.label = record.label
                    panel.confidence = record.confidence
                    panel.sentence = record.sentence
            if record.sentence:
                self.query_one("#announcements", RichLog).write(Text.assemble(
                    (f"{record.t:7.2f} ", "dim"),
                    (f"user {record.user}: ", user_style(record.user)),
                    record.sentence,
                ))
        elif isinstance(record, records.Lost):  # the panel goes when the frames stop coming
            for panel in self.query(f"#user-{record.user}"):
                if isinstance(panel, UserPanel):
                    panel.lost = True
        elif isinstance(record, records.Error):
            self.notice_bar.add(f"error: {record.message}")
        elif isinstance(record, records.End):
            accuracy = record.stable_accuracy
            line = "end of the recording"
            if accuracy is not None:
                line += f": announced pose matched the truth on {accuracy:.1%} of the frames"
            self.query_one("#announcements", RichLog).write(Text(line, "bold"))
            self._timer.stop()
            if self.on_end is not None:
                self.on_end(data)

    def _check_teller(self) -> None:
        notice = getattr(self.teller, "notice", None)
        if notice and not self._teller_notice_shown:
            self._teller_notice_shown = True
            self.notice_bar.add(notice)



class DemoEndScreen(Screen):
    """The demo's last page: how well the people never seen in training were recognized."""

    TITLE = "poseapp demo: results"
    BINDINGS = [Binding("q", "app.quit", "quit", show=False),
                Binding("escape", "app.quit", "quit", show=False)]

    def __init__(self, lines: list[str]) -> None:
        super().__init__()
        self.lines = lines

    def compose(self) -> ComposeResult:
        yield Header()
        with VerticalScroll(id="demo-end"):
            yield Static("\n".join(self.lines), id="demo-lines")
        yield Footer()
