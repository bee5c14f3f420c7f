"""The poseapp Textual application and its entry points for the CLI.

- :func:`run_teach_tui`: teach poses by voice (or typed phrases), train on STOP, then look
  at the result and recognize with it, continue teaching or save the model;
- :func:`run_recognize_tui`: recognize and announce poses with a trained model;
- :func:`run_demo_tui`: the scripted demo (teach, tree, recognize other people, score),
  driven by :class:`~poseapp.tui.demo.DemoFlow`.

Each ``*_app`` function builds the :class:`PoseApp` without running it (tests use
``App.run_test()``); the ``run_*`` functions run it in the terminal and return what the
session produced. Frame sources: a ``BodySimulator`` (steerable with keys), a list of
them, any iterable of ``Frame`` (a recording, replayed on the session clock), or a
ready :class:`~poseapp.tui.drivers.SimulatorSource` / ``ReplaySource``. Speech feeds follow
``poseapp.session.runner.SpeechFeed``, or are a zero-argument factory run off the UI thread
(loading a Vosk model must not delay the first screen); None means typed phrases only.
"""

from __future__ import annotations

import asyncio
import shutil
import signal
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from textual import on, work
from textual.app import App
from textual.binding import Binding
from textual.screen import Screen

from poseapp.errors import InternalError
from poseapp.tui import crash
from poseapp.tui.commands import PoseCommands
from poseapp.tui.drivers import (
    RecognizeDriver,
    ReplaySource,
    SessionClock,
    SimulatorControl,
    SimulatorSource,
    TeachDriver,
)
from poseapp.tui.messages import RecognizeEnded, ResultAction, TeachFinished, TrainingValidated
from poseapp.tui.screens import (
    HelpScreen,
    PathPrompt,
    RecognizeScreen,
    ResultScreen,
    TeachScreen,
)


@dataclass
class Studio:
    """What the app needs to start sessions from its screens and its command palette:
    the grammar, where frames come from, speech, settings, and how to speak."""

    grammar: Any = None
    #: A fresh frame source for a new session (None: nothing live to use).
    live_frames: Callable[[], Any] | None = None
    speech: Any = None
    settings: Any = None
    source_info: dict[str, Any] = field(default_factory=dict)
    #: Builds a Teller for a model's language (None: announcements as text only).
    make_teller: Callable[[Any], Any] | None = None
    speed: float = 1.0
    manual_clock: bool = False


class PoseApp(App):
    """One app, several screens; ``first_screen()`` builds the screen shown at start."""

    CSS_PATH = "poseapp.tcss"
    TITLE = "poseapp"
    COMMANDS = App.COMMANDS | {PoseCommands}
    BINDINGS = [Binding("ctrl+q", "quit", "quit", priority=True),
                Binding("f1", "help", "help", priority=True)]

    def __init__(self, first_screen: Callable[[PoseApp], Screen],
                 studio: Studio | None = None, flow: Any = None) -> None:
        super().__init__()
        self._first_screen = first_screen
        self.studio = studio or Studio()
        self.flow = flow
        self.teach_result: Any = None
        self.recognize_events: list[dict[str, Any]] = []
        self.drivers: list[Any] = []
        self.language = getattr(self.studio.grammar, "language", "es")
        #: An internal error that closed the app (a bug), and the file with its traceback.
        self.crash: BaseException | None = None
        self.crash_report: Path | None = None

    def _handle_exception(self, error: Exception) -> None:
        """Textual's hook for an exception a handler let escape (the app then closes): keep it
        for :meth:`raise_if_crashed`, with its traceback in a report file."""
        if self.crash is None:
            self.crash = error
            self.crash_report = crash.write_report(error)
        super()._handle_exception(error)

    def _fatal_error(self) -> None:
        """Close after an internal error without printing Textual's traceback on the terminal:
        :meth:`raise_if_crashed` says it in one line once the terminal is restored."""
        self.bell()
        self._close_messages_no_wait()

    def raise_if_crashed(self) -> None:
        """After ``run()``: an ``InternalError`` if the app closed on one."""
        if self.crash is not None:
            raise InternalError(crash.one_line(self.crash, self.crash_report))

    def on_mount(self) -> None:
        self._exit_on_termination()
        self.push_screen(self._first_screen(self))

    def _exit_on_termination(self) -> None:
        """SIGTERM or SIGHUP (the terminal closed) close the app as Ctrl+Q does, so the
        session keeps what it recorded and the terminal is restored."""
        loop = asyncio.get_running_loop()
        for name in ("SIGTERM", "SIGHUP"):
            number = getattr(signal, name, None)
            if number is None:
                continue
            try:
                loop.add_signal_handler(number, self.exit)
            except (NotImplementedError, RuntimeError, ValueError):
                return  # not the main thread, or a loop without signal support

    def on_unmount(self) -> None:
        for driver in self.drivers:
            driver.close()

    def action_help(self) -> None:
        if isinstance(self.screen, HelpScreen):
            self.screen.dismiss()
            return
        self.push_screen(HelpScreen(self.screen, self.language))

    # -- moving between screens ------------------------------------------------------------

    @on(TeachFinished)
    def _teach_finished(self, message: TeachFinished) -> None:
        result = message.record["result"]
        self.teach_result = result
        if self.flow is not None:
            self.flow.teach_finished(self, message)
            return
        self.push_screen(ResultScreen(message.record, message.warnings, language=self.language))

    def show_training(self, training: dict[str, Any], model_path: Any = None,
                      tree: str | None = None) -> None:
        """A training summary that arrived after the tree (its cross-validation): the cards
        of the teach screen and the results screen of that model show it."""
        for screen in self.screen_stack:
            if isinstance(screen, ResultScreen):
                path = screen.record["result"].model_path
            elif isinstance(screen, TeachScreen):
                path = screen.driver.session.model_path
            else:
                continue
            if model_path is None or path is None or Path(path) == Path(model_path):
                if isinstance(screen, ResultScreen):
                    screen.show_training(training, tree)
                else:
                    screen.show_training(training)

    @on(TrainingValidated)
    def _training_validated(self, message: TrainingValidated) -> None:
        """The tree on screen was cross-validated (the driver's ``validated``): the results
        screen and the cards show the pruned tree, the accuracies and the warnings."""
        record = message.record
        self.teach_result = record["result"]
        for screen in self.screen_stack:
            if isinstance(screen, ResultScreen) and screen.record.get("result") is not None \
                    and screen.record["result"].out_dir == self.teach_result.out_dir:
                training = record.get("training") or {}
                from_model = {w.get("message") for w in training.get("warnings") or []
                              if isinstance(w, dict)}
                screen.session_warnings = [w for w in dict.fromkeys(message.warnings)
                                           if w not in from_model]
                screen.record = {**screen.record, "result": self.teach_result, "pending": False}
        # after the next refresh: the results screen may still be composing (the tree and
        # its cross-validation can arrive within a few milliseconds of each other)
        self.screen.call_after_refresh(self.show_training, record.get("training") or {},
                                       self.teach_result.model_path, record.get("tree"))
        validated = getattr(self.flow, "training_validated", None)
        if validated is not None:
            validated(self, message)

    @on(ResultAction)
    def _result_action(self, message: ResultAction) -> None:
        if self.flow is not None:
            self.flow.result_action(self, message)
            return
        result = message.record["result"]
        if message.action == "recognize":
            self.recognize_model(result.model_path)
        elif message.action == "continue":
            self.continue_teaching(result.out_dir, message.record.get("training"))
        elif message.action == "save_as":
            self.save_model_as(result.model_path)

    @on(RecognizeEnded)
    def _recognize_ended(self, message: RecognizeEnded) -> None:
        driver = self.drivers[-1] if self.drivers else None
        if isinstance(driver, RecognizeDriver) and driver.session is not None:
            self.recognize_events = list(driver.session.events)
        if self.flow is not None:
            self.flow.recognize_ended(self, message)

    def recognize_model(self, model_path: Any, frames: Any = None) -> None:
        """Recognize with the model in ``model_path`` on fresh live frames."""
        from poseapp.errors import PoseappError
        from poseapp.learning.tree import PoseModel

        try:
            model = PoseModel.load(model_path)
        except (PoseappError, OSError, ValueError) as exc:
            self.notify(f"cannot open the model: {exc}", severity="error")
            return
        if frames is None:
            if self.studio.live_frames is None:
                self.notify("no live frames to recognize", severity="warning")
                return
            frames = self.studio.live_frames()
        make = self.studio.make_teller
        driver = recognize_driver(model, frames, speed=self.studio.speed,
                                  manual_clock=self.studio.manual_clock,
                                  make_teller=(lambda: make(model)) if make else None)
        self.drivers.append(driver)
        notices = [] if make else ["no voice output: announcements are shown as text only"]
        self.push_screen(recognize_screen(driver, notices, model_path=model_path))

    def continue_teaching(self, out_dir: Any, training: dict[str, Any] | None = None) -> None:
        """Teach more in a session folder on disk (the session resumes and retrains); the
        cards show the last training's accuracy (``training``, else the folder's model's)."""
        studio = self.studio
        if studio.grammar is None or studio.live_frames is None:
            self.notify("nothing to teach with here", severity="warning")
            return
        try:
            driver = teach_driver(out_dir, studio.grammar, studio.live_frames(), studio.speech,
                                  studio.settings, studio.source_info, studio.speed,
                                  studio.manual_clock, resume=True)
        except Exception as exc:  # a folder that cannot be resumed: say why, stay here
            self.notify(f"cannot continue {out_dir}: {exc}", severity="error")
            return
        self.drivers.append(driver)
        self.sub_title = str(out_dir)
        screen = teach_screen(driver)
        screen.show_training(training if training is not None else _last_training(out_dir))
        self.open_teach_screen(screen)

    def open_teach_screen(self, screen: Screen) -> None:
        """Show a new teaching screen in place of the finished ones under the current one
        (a session that trained has nothing more to show: its results are in the folder)."""
        while len(self.screen_stack) > 2 and self._finished_screen(self.screen):
            self.pop_screen()
        if self._finished_screen(self.screen):
            self.switch_screen(screen)
        else:
            self.push_screen(screen)

    @staticmethod
    def _finished_screen(screen: Screen) -> bool:
        return isinstance(screen, ResultScreen) or (isinstance(screen, TeachScreen)
                                                    and screen.finished)

    def save_model_as(self, model_path: Any) -> None:
        def chosen(target: str | None) -> None:
            if target:
                self._copy_model(Path(model_path), Path(target))

        self.push_screen(PathPrompt("save the model as", str(model_path)), chosen)

    @work(thread=True, exclusive=True, group="save")
    def _copy_model(self, source: Path, target: Path) -> None:
        if target.is_dir():
            target = target / source.name
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source, target)
        except OSError as exc:
            self.call_from_thread(self.notify, f"not saved: {exc}", severity="error")
            return
        self.call_from_thread(self.notify, f"model saved as {target}")


# -- building blocks --------------------------------------------------------------------------


def _last_training(out_dir: Any) -> dict[str, Any]:
    """The training summary of the model in a session folder ({} when there is none)."""
    from poseapp.errors import PoseappError
    from poseapp.learning.tree import PoseModel
    from poseapp.session import store

    path = Path(out_dir) / store.MODEL
    if not path.is_file():
        return {}
    try:
        return dict(PoseModel.load(path).training_summary)
    except (PoseappError, OSError, ValueError):
        return {}


def frame_source(frames: Any) -> SimulatorSource | ReplaySource:
    """A frame source from a BodySimulator, a list of them, or an iterable of frames."""
    from poseapp.sim.simulator import BodySimulator

    if isinstance(frames, (SimulatorSource, ReplaySource)):
        return frames
    if getattr(frames, "live", False) and hasattr(frames, "due"):
        return frames  # a live poseapp.sources source: due() hands over what has arrived
    if isinstance(frames, BodySimulator):
        return SimulatorSource(frames)
    if isinstance(frames, Sequence) and frames and all(isinstance(f, BodySimulator)
                                                       for f in frames):
        return SimulatorSource(list(frames))
    return ReplaySource(frames)


def simulator_control(source: SimulatorSource | ReplaySource) -> SimulatorControl | None:
    """The steering keys act on the first simulated body, when the frames are simulated."""
    return SimulatorControl(source.sims[0]) if isinstance(source, SimulatorSource) else None


def teach_driver(out_dir: str | Path, grammar: Any, frames: Any, speech: Any = None,
                 settings: Any = None, source_info: dict[str, Any] | None = None,
                 speed: float = 1.0, manual_clock: bool = False,
                 resume: bool = False) -> TeachDriver:
    """A TeachSession in ``out_dir`` behind a driver (raises SessionFolderError at once)."""
    from poseapp.session.teach import TeachSession
    from poseapp.session.training import fit_in_child

    def make_session(emit: Callable[[dict], None]) -> Any:
        # the tree grows in a child process (the screen keeps refreshing) and is shown
        # before its cross-validation, which the driver asks for next
        return TeachSession(out_dir, grammar, settings=settings, emit=emit, source=source_info,
                            resume=resume, fit=fit_in_child, validate_later=True)

    return TeachDriver(make_session, frame_source(frames), speech,
                       SessionClock(speed=speed, manual=manual_clock))


def _source_notices(source: Any) -> list[str]:
    """A camera source's notice (MediaPipe tracks one person) for the notice bar."""
    notice = getattr(source, "notice", None)
    return [notice] if isinstance(notice, str) else []


def teach_screen(driver: TeachDriver, notices: Iterable[str] = (),
                 typing: bool = True) -> TeachScreen:
    notices = list(notices) + _source_notices(driver.frames)
    if typing and not driver.has_speech:
        notices.append("no speech input: press Enter and type what you would say")
    return TeachScreen(driver, simulator_control(driver.frames), notices, typing=typing)


def teach_app(driver: TeachDriver, notices: Iterable[str] = (),
              studio: Studio | None = None) -> PoseApp:
    """The teaching app over a ready driver (see :func:`teach_driver`)."""
    studio = studio or Studio(grammar=driver.session.grammar)

    def first(app: PoseApp) -> Screen:
        app.drivers.append(driver)
        screen = teach_screen(driver, notices)
        # teach --resume: the cards start with the last training's accuracy
        screen.show_training(_last_training(driver.session.out_dir))
        return screen

    app = PoseApp(first, studio)
    app.title = "poseapp teach"
    app.sub_title = str(driver.session.out_dir)
    return app


def live_simulator_frames(seed: int = 0) -> Callable[[], Any]:
    """A factory of fresh simulated people to steer (recognize now, continue teaching)."""
    def make() -> Any:
        from poseapp.sim.people import Person
        from poseapp.sim.simulator import BodySimulator

        return BodySimulator(Person(), seed=seed)

    return make


def run_teach_tui(out_dir: str | Path, grammar: Any, frames: Any, *, speech: Any = None,
                  settings: Any = None, source_info: dict[str, Any] | None = None,
                  notices: Iterable[str] = (), speed: float = 1.0,
                  make_teller: Callable[[Any], Any] | None = None,
                  resume: bool = False) -> Any:
    """Run the teaching TUI; returns the TeachResult, or None if quit before STOP.

    ``grammar``: a loaded ``Grammar``; ``frames``: BodySimulator(s) or frames (see the module
    doc); ``speech``: a SpeechFeed, a factory of one, or None (typed phrases);
    ``settings``: ``TeachSettings``; ``source_info``: recorded in the session's log;
    ``notices``: lines for the notice bar (e.g. "Vosk model not found: ...");
    ``make_teller(model)``: a Teller for recognizing from the results screen.
    Raises ``SessionFolderError`` before the screen opens if ``out_dir`` holds a session.
    """
    driver = teach_driver(out_dir, grammar, frames, speech, settings, source_info, speed,
                          resume=resume)
    studio = Studio(grammar=grammar, live_frames=live_simulator_frames(), speech=speech,
                    settings=settings, source_info=dict(source_info or {}),
                    make_teller=make_teller, speed=speed)
    app = teach_app(driver, notices, studio)
    app.run()
    driver.wait(timeout=None)
    app.raise_if_crashed()
    return app.teach_result


def recognize_driver(model: Any, frames: Any, teller: Any = None, settings: Any = None,
                     speed: float = 1.0, manual_clock: bool = False,
                     score: bool = False,
                     make_teller: Callable[[], Any] | None = None,
                     events_out: Any = None) -> RecognizeDriver:
    """A RecognizeSession behind a driver; ``make_teller`` (optional) runs off the UI thread;
    ``events_out`` (an ``EventsOut``, optional) also gets every record, queued, never waited on."""
    from poseapp.session.recognize import RecognizeSession

    def make_session(emit: Callable[[dict], None]) -> Any:
        chosen = make_teller() if make_teller is not None else teller
        if events_out is not None:
            screen_emit = emit

            def emit(record: dict) -> None:
                events_out.send(record)
                screen_emit(record)

        return RecognizeSession(model, teller=chosen, settings=settings, emit=emit)

    return RecognizeDriver(make_session, frame_source(frames),
                           SessionClock(speed=speed, manual=manual_clock), score=score,
                           model=model)


def recognize_screen(driver: RecognizeDriver, notices: Iterable[str] = (), teller: Any = None,
                     model_path: Any = None, steer: bool = True) -> RecognizeScreen:
    model = driver.model
    notices = list(notices) + _source_notices(driver.frames)
    return RecognizeScreen(driver, simulator_control(driver.frames) if steer else None,
                           list(notices), teller,
                           model_name=str(model_path or ""),
                           classes=sorted(str(c) for c in model.classes_),
                           language=getattr(model, "language", "es") or "es")


def recognize_app(driver: RecognizeDriver, teller: Any = None,
                  notices: Iterable[str] = (), model_path: Any = None) -> PoseApp:
    notices = list(notices)
    if teller is None:
        notices.append("no voice output: announcements are shown as text only")

    def first(app: PoseApp) -> Screen:
        app.drivers.append(driver)
        return recognize_screen(driver, notices, teller, model_path)

    app = PoseApp(first, Studio(live_frames=live_simulator_frames()))
    app.language = getattr(driver.model, "language", "es") or "es"
    app.title = "poseapp recognize"
    return app


def run_recognize_tui(model: Any, frames: Any, *, teller: Any = None, settings: Any = None,
                      notices: Iterable[str] = (), speed: float = 1.0,
                      model_path: Any = None, events_out: Any = None) -> list[dict[str, Any]]:
    """Run the recognition TUI; returns the pose event records.

    ``model``: a loaded ``PoseModel``; ``frames``: BodySimulator(s) or frames; ``teller``: a
    ``Teller`` (its fallback notice is shown) or None for text only; ``settings``:
    ``TrackerSettings``; ``events_out``: an ``EventsOut`` that also gets the records.
    """
    driver = recognize_driver(model, frames, teller, settings, speed, events_out=events_out)
    app = recognize_app(driver, teller, notices, model_path)
    app.run()
    driver.wait(timeout=30.0)
    app.raise_if_crashed()
    return list(driver.session.events) if driver.session is not None else []


def teller_factory(voice: str = "speak", voice_out: str | Path | None = None
                   ) -> Callable[[Any], Any] | None:
    """``make_teller(model)`` for a voice mode: speak | wav | none (None: text only)."""
    if voice == "none":
        return None

    def make(model: Any) -> Any:
        from poseapp.session.recognize import build_teller

        # The screen shows the teller's notice; nothing goes to the terminal.
        return build_teller(model, voice, voice_out)

    return make


# -- the demo -------------------------------------------------------------------------------


def demo_app(out_dir: str | Path | None = None, voice: str = "speak",
             voice_out: str | Path | None = None, prefer_audio: bool = True,
             speed: float | None = None, tree_seconds: float | None = None,
             manual_clock: bool = False) -> PoseApp:
    """The scripted demo as screens: teach (live, accelerated), tree, recognize, scores."""
    from poseapp.tui.demo import DEMO_SPEED, DEMO_TREE_SECONDS, DemoFlow

    flow = DemoFlow(out_dir, voice=voice, voice_out=voice_out, prefer_audio=prefer_audio,
                    speed=DEMO_SPEED if speed is None else speed,
                    tree_seconds=DEMO_TREE_SECONDS if tree_seconds is None else tree_seconds,
                    manual_clock=manual_clock)
    app = PoseApp(flow.first_screen, Studio(), flow)
    app.title = "poseapp demo"
    app.sub_title = str(flow.out)
    return app


def run_demo_tui(out_dir: str | Path | None = None, *, voice: str = "speak",
                 voice_out: str | Path | None = None, prefer_audio: bool = True,
                 speed: float | None = None) -> PoseApp:
    """Run the demo in the TUI. ``voice``: speak | wav | none. Returns the finished app
    (``.teach_result``, ``.recognize_events``, ``.flow``). Without ``out_dir`` the demo's
    temporary folder is removed at the end."""
    app = demo_app(out_dir, voice, voice_out, prefer_audio, speed)
    try:
        app.run()
        for driver in app.drivers:
            driver.wait(timeout=30.0)
    finally:
        app.flow.clean_up()
    app.raise_if_crashed()
    return app
