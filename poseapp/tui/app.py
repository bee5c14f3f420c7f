"""The poseapp Textual application and its entry points for the CLI.

- :func:`run_teach_tui`: teach poses by voice (or typed phrases) and train on STOP;
- :func:`run_recognize_tui`: recognize and announce poses with a trained model;
- :func:`run_demo_tui`: the scripted demo (teach, tree, recognize other people, score).

Each ``*_app`` function builds the :class:`PoseApp` without running it (tests use
``App.run_test()``); the ``run_*`` functions run it in the terminal and return what the
session produced. Frame sources: a ``BodySimulator`` (steerable with keys), a list of
them, any iterable of ``Frame`` (a recording, replayed on the session clock), or a
ready :class:`~poseapp.tui.drivers.SimulatorSource` / ``ReplaySource``. Speech feeds follow
``poseapp.session.runner.SpeechFeed``, or are a zero-argument factory run off the UI thread
(loading a Vosk model must not delay the first screen); None means typed phrases only.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from textual.app import App
from textual.binding import Binding
from textual.screen import Screen

from poseapp import records
from poseapp.tui.drivers import (
    RecognizeDriver,
    ReplaySource,
    SessionClock,
    SimulatorControl,
    SimulatorSource,
    TeachDriver,
)
from poseapp.tui.screens import DemoEndScreen, RecognizeScreen, ResultScreen, TeachScreen

#: Demo speed: session seconds per wall-clock second.
DEMO_SPEED = 2.5
#: The demo's tree stays on screen this long before recognition starts (Enter skips).
DEMO_TREE_SECONDS = 12.0


class PoseApp(App):
    """One app, several screens; ``first_screen()`` builds the screen shown at start."""

    CSS_PATH = "poseapp.tcss"
    TITLE = "poseapp"
    BINDINGS = [Binding("ctrl+q", "quit", "quit", priority=True)]

    def __init__(self, first_screen: Callable[[PoseApp], Screen]) -> None:
        super().__init__()
        self._first_screen = first_screen
        self.teach_result: Any = None
        self.recognize_events: list[dict[str, Any]] = []
        self.drivers: list[Any] = []

    def on_mount(self) -> None:
        self.push_screen(self._first_screen(self))

    def on_unmount(self) -> None:
        for driver in self.drivers:
            driver.close()


def frame_source(frames: Any) -> SimulatorSource | ReplaySource:
    """A frame source from a BodySimulator, a list of them, or an iterable of frames."""
    if isinstance(frames, (SimulatorSource, ReplaySource)):
        return frames
    if getattr(frames, "live", False) and hasattr(frames, "due"):
        return frames  # a live poseapp.sources source: due() hands over what has arrived
    if hasattr(frames, "step") and hasattr(frames, "set_pose"):
        return SimulatorSource(frames)
    if isinstance(frames, Sequence) and frames and all(hasattr(f, "set_pose") for f in frames):
        return SimulatorSource(list(frames))
    return ReplaySource(frames)


def simulator_control(source: SimulatorSource | ReplaySource) -> SimulatorControl | None:
    """The steering keys act on the first simulated body, when the frames are simulated."""
    return SimulatorControl(source.sims[0]) if isinstance(source, SimulatorSource) else None


def teach_driver(out_dir: str | Path, grammar: Any, frames: Any, speech: Any = None,
                 settings: Any = None, source_info: dict[str, Any] | None = None,
                 speed: float = 1.0, manual_clock: bool = False,
                 resume: bool = False) -> TeachDriver:
    """A TeachSession in ``out_dir`` behind a driver (raises SessionFolderError at once);
    ``resume``: continue the session folder on disk."""
    from poseapp.session.teach import TeachSession

    def make_session(emit: Callable[[dict], None]) -> Any:
        return TeachSession(out_dir, grammar, settings=settings, emit=emit, source=source_info,
                            resume=resume)

    return TeachDriver(make_session, frame_source(frames), speech,
                       SessionClock(speed=speed, manual=manual_clock))


def teach_app(driver: TeachDriver, notices: Iterable[str] = ()) -> PoseApp:
    """The teaching app over a ready driver (see :func:`teach_driver`)."""
    source = driver.frames
    notices = list(notices) + _source_notices(source)
    if not driver.has_speech:
        notices.append("no speech input: press Enter and type what you would say")

    def first(app: PoseApp) -> Screen:
        app.drivers.append(driver)

        def on_result(record: dict[str, Any], warnings: list[str]) -> None:
            app.teach_result = record["result"]
            app.push_screen(ResultScreen(record, warnings))

        return TeachScreen(driver, simulator_control(source), notices, on_result=on_result)

    app = PoseApp(first)
    app.title = "poseapp teach"
    app.sub_title = str(driver.session.out_dir)
    return app


def run_teach_tui(out_dir: str | Path, grammar: Any, frames: Any, *, speech: Any = None,
                  settings: Any = None, source_info: dict[str, Any] | None = None,
                  notices: Iterable[str] = (), speed: float = 1.0,
                  resume: bool = False) -> Any:
    """Run the teaching TUI; returns the TeachResult, or None if quit before STOP.

    ``grammar``: a loaded ``Grammar``; ``frames``: BodySimulator(s) or frames (see the module
    doc); ``speech``: a SpeechFeed, a factory of one, or None (typed phrases);
    ``settings``: ``TeachSettings``; ``source_info``: recorded in the session's log;
    ``notices``: lines for the notice bar (e.g. "Vosk model not found: ...").
    Raises ``SessionFolderError`` before the screen opens if ``out_dir`` holds a session.
    """
    driver = teach_driver(out_dir, grammar, frames, speech, settings, source_info, speed,
                          resume=resume)
    app = teach_app(driver, notices)
    app.run()
    driver.wait(timeout=None)
    return app.teach_result


def recognize_driver(model: Any, frames: Any, teller: Any = None, settings: Any = None,
                     speed: float = 1.0, manual_clock: bool = False,
                     score: bool = False,
                     make_teller: Callable[[], Any] | None = None) -> RecognizeDriver:
    """A RecognizeSession behind a driver; ``make_teller`` (optional) runs off the UI thread."""
    from poseapp.session.recognize import RecognizeSession

    def make_session(emit: Callable[[dict], None]) -> Any:
        chosen = make_teller() if make_teller is not None else teller
        return RecognizeSession(model, teller=chosen, settings=settings, emit=emit)

    return RecognizeDriver(make_session, frame_source(frames),
                           SessionClock(speed=speed, manual=manual_clock), score=score)


def _source_notices(source: Any) -> list[str]:
    """A camera source's notice (MediaPipe tracks one person) for the notice bar."""
    notice = getattr(source, "notice", None)
    return [notice] if isinstance(notice, str) else []


def recognize_app(driver: RecognizeDriver, teller: Any = None,
                  notices: Iterable[str] = ()) -> PoseApp:
    notices = list(notices) + _source_notices(driver.frames)
    if teller is None:
        notices.append("no voice output: announcements are shown as text only")

    def first(app: PoseApp) -> Screen:
        app.drivers.append(driver)

        def on_end(record: dict[str, Any]) -> None:
            app.recognize_events = list(getattr(driver.session, "events", []))

        return RecognizeScreen(driver, simulator_control(driver.frames), notices, teller,
                               on_end=on_end)

    app = PoseApp(first)
    app.title = "poseapp recognize"
    return app


def run_recognize_tui(model: Any, frames: Any, *, teller: Any = None, settings: Any = None,
                      notices: Iterable[str] = (), speed: float = 1.0) -> list[dict[str, Any]]:
    """Run the recognition TUI; returns the pose event records.

    ``model``: a loaded ``PoseModel``; ``frames``: BodySimulator(s) or frames; ``teller``: a
    ``Teller`` (its fallback notice is shown) or None for text only; ``settings``:
    ``TrackerSettings``.
    """
    driver = recognize_driver(model, frames, teller, settings, speed)
    app = recognize_app(driver, teller, notices)
    app.run()
    driver.wait(timeout=30.0)
    return list(getattr(driver.session, "events", []))


# -- the demo -------------------------------------------------------------------------------


def demo_app(out_dir: str | Path | None = None, voice: str = "speak",
             voice_out: str | Path | None = None, prefer_audio: bool = True,
             speed: float = DEMO_SPEED, tree_seconds: float = DEMO_TREE_SECONDS,
             manual_clock: bool = False) -> PoseApp:
    """The scripted demo as screens: teach (live, accelerated), tree, recognize, scores."""
    from poseapp.session import demo
    from poseapp.session.script import iter_script_frames, load_script

    out = demo.demo_out_dir(out_dir)
    teach_script = load_script(demo.asset_path(demo.TEACH_SCRIPT))
    recognize_script = load_script(demo.asset_path(demo.RECOGNIZE_SCRIPT))
    lines: list[str] = []

    def first(app: PoseApp) -> Screen:
        from poseapp.speech.grammar import Grammar

        grammar = Grammar.load(teach_script.grammar)

        def speech() -> Any:
            plan = demo.plan_speech(teach_script, grammar, out, prefer_audio)
            driver.emit(records.Notice(
                message=plan.notice or f"the teacher's words: {plan.how}").to_json())
            return plan.feed

        driver = teach_driver(out / "teach", grammar, iter_script_frames(teach_script), speech,
                              source_info={"frames": "simulator", "speech": "demo"},
                              speed=speed, manual_clock=manual_clock)
        app.drivers.append(driver)

        def on_result(record: dict[str, Any], warnings: list[str]) -> None:
            result = record["result"]
            app.teach_result = result
            taught = ", ".join(f"{k} ({v} frames)" for k, v in sorted(result.counts.items()))
            lines.append(f"taught: {taught}")
            if result.model_path is None:
                lines.append("no model was trained")
                app.push_screen(DemoEndScreen(lines))
                return
            screen = ResultScreen(record, warnings, on_continue=lambda: recognize(result))
            app.push_screen(screen)
            if tree_seconds > 0:
                screen.set_timer(tree_seconds, screen.action_continue)

        def recognize(result: Any) -> None:
            from poseapp.learning.model import PoseModel

            model = PoseModel.load(result.model_path)

            def make_teller() -> Any:
                from poseapp.session.recognize import build_teller

                # The screen shows the teller's notice; nothing goes to the terminal.
                return build_teller(model, voice, voice_out or out / "voice")

            rdriver = recognize_driver(model, iter_script_frames(recognize_script),
                                       speed=speed, manual_clock=manual_clock, score=True,
                                       make_teller=make_teller)
            app.drivers.append(rdriver)

            def on_end(record: dict[str, Any]) -> None:
                app.recognize_events = list(rdriver.session.events)
                people = len(recognize_script.people)
                lines.append(f"recognized {people} people never seen in training:")
                end = records.End.from_json(record)
                if end.frame_accuracy is not None:
                    lines.append(f"  frame by frame: {end.frame_accuracy:.1%} correct")
                if end.stable_accuracy is not None:
                    lines.append(f"  announced pose: {end.stable_accuracy:.1%} of the frames")
                said = [r.sentence for r in map(records.from_json, app.recognize_events)
                        if isinstance(r, records.Pose) and r.sentence]
                lines.append(f"  {len(said)} announcements, e.g. “{said[0]}”" if said else
                             "  no announcements")
                lines.append(f"session folder: {out}")
                app.push_screen(DemoEndScreen(lines))

            notices = [] if voice != "none" else ["voice off: announcements as text"]
            screen = RecognizeScreen(rdriver, None, notices, teller=None, on_end=on_end)
            app.push_screen(screen)

            def watch_teller() -> None:
                screen.teller = getattr(rdriver.session, "teller", None)

            screen.set_interval(0.5, watch_teller)

        return TeachScreen(driver, None, [], on_result=on_result)

    app = PoseApp(first)
    app.title = "poseapp demo"
    app.sub_title = str(out)
    return app


def run_demo_tui(out_dir: str | Path | None = None, *, voice: str = "speak",
                 voice_out: str | Path | None = None, prefer_audio: bool = True,
                 speed: float = DEMO_SPEED) -> PoseApp:
    """Run the demo in the TUI. ``voice``: speak | wav | none. Returns the finished app
    (``.teach_result``, ``.recognize_events``)."""
    app = demo_app(out_dir, voice, voice_out, prefer_audio, speed)
    app.run()
    for driver in app.drivers:
        driver.wait(timeout=30.0)
    return app
