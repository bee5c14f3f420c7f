"""Recognition: which model and poses, a panel per person with a live bar for every pose,
and the announcements, each person in one colour and under one name everywhere."""

from __future__ import annotations

from typing import Any

from rich.cells import cell_len
from rich.text import Text
from textual import on
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.widgets import Footer, RichLog

from poseapp import records
from poseapp.tui.drivers import RecognizeDriver, SimulatorControl
from poseapp.tui.messages import RecognizeEnded, SessionRecord
from poseapp.tui.phrases import label_phrase
from poseapp.tui.screens.common import SIMULATOR_BINDINGS, LiveScreen, body_views
from poseapp.tui.widgets import NoticeBar, PersonPanel, person_name, user_style
from poseapp.tui.widgets.fitted import Fitted, elide_path, first_fit
from poseapp.tui.widgets.header import ScreenHeader


def model_line(path: str, phrases: list[str], width: int) -> Text:
    """``model PATH · N poses: …`` for ``width`` cells: the poses listed when the line holds
    them (each pose also has a bar under "people", and the box lists them while nobody is
    in view), the path whole when it fits, else with folders elided from its middle."""
    count = f" · {len(phrases)} poses"

    def line(shown: str, tail: str) -> Text:
        return Text.assemble(("model ", "dim"), (shown or "?", "bold"), (count, "dim"), tail)

    listed = line(path, ": " + ", ".join(phrases)) if phrases else line(path, "")
    short = line(path, (", listed under people", "dim")) if phrases else listed
    room = width - cell_len(short.plain) + cell_len(path)
    return first_fit(width, [listed, short, line(elide_path(path, room), (
        ", listed under people", "dim") if phrases else "")])


class RecognizeScreen(LiveScreen):
    """Recognition with one model; the bars follow the tracker's smoothed probabilities."""

    TITLE = "poseapp recognize"
    AUTO_FOCUS = ""
    HELP = ("Every frame of every person is classified; a pose is announced when it has "
            "won for a moment. The bars show how sure the model is of each taught pose "
            "right now; 'none of the taught poses' grows when no pose is likely.")
    BINDINGS = [Binding("escape", "back", "back to the results"), *SIMULATOR_BINDINGS]

    def __init__(self, driver: RecognizeDriver, control: SimulatorControl | None = None,
                 notices: list[str] | None = None, teller: Any = None,
                 model_name: str = "", classes: list[str] | None = None,
                 language: str = "es") -> None:
        super().__init__()
        self.driver = driver
        self.control = control
        self.notices = list(notices or [])
        self.teller = teller
        self.model_name = model_name
        self.poses = list(classes or [])
        self.language = language
        self._teller_notice_shown = False
        self._snapshot: Any = None
        self._last_pose: dict[int, records.Pose] = {}  # for panels mounted after it

    def compose(self) -> ComposeResult:
        yield ScreenHeader()
        yield NoticeBar(self.notices)
        yield Fitted(self._model_line, id="model-line")
        with Horizontal(id="main"):
            yield from body_views(self.control)
            with Vertical(id="side"):
                with VerticalScroll(id="users", can_focus=False):
                    yield Fitted(self._nobody, id="nobody")
                log = RichLog(id="announcements", markup=False, wrap=True, min_width=20,
                              max_lines=500)
                log.can_focus = False
                yield log
        yield Footer(compact=True)

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action == "back":  # recognizing with a model just trained: its results are under
            stack = self.app.screen_stack
            return len(stack) > 2 and stack[-1] is self and \
                "recognize" in getattr(stack[-2], "actions", ())  # not the demo's results
        return super().check_action(action, parameters)

    def action_back(self) -> None:
        """Stop recognizing (the announcements end) and show the results again."""
        self._timer.stop()
        self.driver.close()
        self.app.pop_screen()

    def _phrases(self) -> list[str]:
        return [label_phrase(c, self.language) for c in self.poses]

    def _model_line(self, width: int) -> Text:
        return model_line(self.model_name, self._phrases(), width)

    def _nobody(self, width: int) -> Text:
        """The people box while nobody is in view: the poses the model knows."""
        text = Text("nobody in view yet", "italic")
        if self.poses:
            text.append(f"\nthe model knows {len(self.poses)} poses:", "dim")
            for phrase in self._phrases():
                text.append(f"\n· {phrase}")
        return text

    def on_mount(self) -> None:
        self.query_one("#announcements").border_title = "announcements"
        self.query_one("#users").border_title = "people"
        self._start_driver()

    def refresh_frame(self) -> None:
        latest = self._draw_bodies()
        users = self.query_one("#users", VerticalScroll)
        shown = {panel.user: panel for panel in users.query(PersonPanel)}
        for user in sorted(set(latest) - set(shown)):
            panel = PersonPanel(user, self.poses, self.language)
            last = self._last_pose.get(user)
            if last is not None:
                panel.update_from(label=last.label, sentence=last.sentence,
                                  confidence=last.confidence)
            users.mount(panel)
            shown[user] = panel
        for user, panel in list(shown.items()):
            if user not in latest:
                panel.remove()
                del shown[user]
        nobody = self.query_one("#nobody", Fitted)
        if nobody.display != (not shown):
            nobody.display = not shown
        snap = self.driver.snapshot
        if snap is not self._snapshot:
            self._snapshot = snap
            for user, panel in shown.items():
                if user in snap.scores:
                    panel.update_from(scores=snap.scores[user])
        self._check_teller()

    @on(SessionRecord)
    def _on_record(self, message: SessionRecord) -> None:
        self.apply(message.record)

    def apply(self, record: dict[str, Any]) -> None:
        """Show one session record (read through :mod:`poseapp.records`)."""
        rec = records.from_json(record)
        if isinstance(rec, records.Ready):
            model = self.driver.model
            if model is not None and not self.poses:
                self.poses = sorted(str(c) for c in model.classes_)
                self.query_one("#model-line", Fitted).set_content(self._model_line)
                self.query_one("#nobody", Fitted).set_content(self._nobody)
        elif isinstance(rec, records.Pose):
            self._last_pose[rec.user] = rec
            for panel in self.query(f"#user-{rec.user}").results(PersonPanel):
                panel.update_from(label=rec.label, lost=False, confidence=rec.confidence,
                                  sentence=rec.sentence)
            if rec.sentence:
                self.query_one("#announcements", RichLog).write(Text.assemble(
                    (f"{float(rec.t or 0.0):6.1f} ", "dim"),
                    (f"{person_name(rec.user)}: ", user_style(rec.user)), rec.sentence))
        elif isinstance(rec, records.Lost):  # the panel goes when the frames stop coming
            for panel in self.query(f"#user-{rec.user}").results(PersonPanel):
                panel.update_from(lost=True)
        elif isinstance(rec, records.Error):
            self.notice_bar.add(f"error: {rec.message}")
        elif isinstance(rec, records.Notice):  # e.g. the source's convention or tilt
            self.notice_bar.add(rec.message)
        elif isinstance(rec, records.End):
            line = "end of the recording"
            if rec.stable_accuracy is not None:
                line += (f": announced pose matched the truth on {rec.stable_accuracy:.1%} "
                         "of the frames")
            self.query_one("#announcements", RichLog).write(Text(line, "bold"))
            self.refresh_frame()  # the last frames and the source's final counters
            self._timer.stop()
            self.post_message(RecognizeEnded(record))

    def _check_teller(self) -> None:
        teller = self.teller
        if teller is None and self.driver.session is not None:
            teller = self.teller = self.driver.session.teller
        notice = getattr(teller, "notice", None)
        if notice and not self._teller_notice_shown:
            self._teller_notice_shown = True
            self.notice_bar.add(notice)
