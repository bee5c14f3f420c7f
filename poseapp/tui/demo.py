"""The TUI demo as a small state machine: TEACH -> TREE -> RECOGNIZE -> END.

The app hands the flow each screen's outcome (teach finished, an action on the results
screen, recognition ended); the flow moves to the next phase and builds its screen. The
teacher is scripted, so the teach screen has no phrase box.
"""

from __future__ import annotations

import enum
import shutil
from pathlib import Path
from typing import TYPE_CHECKING, Any

from textual.screen import Screen

from poseapp import records
from poseapp.tui.messages import RecognizeEnded, ResultAction, TeachFinished
from poseapp.tui.screens import DemoEndScreen, ResultScreen

if TYPE_CHECKING:
    from poseapp.tui.app import PoseApp

#: Demo speed: session seconds per wall-clock second.
DEMO_SPEED = 2.5
#: The demo's tree stays on screen this long before recognition starts (Enter skips).
DEMO_TREE_SECONDS = 12.0


class Phase(enum.Enum):
    TEACH = "teach"
    TREE = "tree"
    RECOGNIZE = "recognize"
    END = "end"


class DemoFlow:
    """Which phase the demo is in, and what each phase's end leads to."""

    def __init__(self, out_dir: str | Path | None = None, voice: str = "speak",
                 voice_out: str | Path | None = None, prefer_audio: bool = True,
                 speed: float = DEMO_SPEED, tree_seconds: float = DEMO_TREE_SECONDS,
                 manual_clock: bool = False) -> None:
        from poseapp.session import demo
        from poseapp.session.script import load_script

        if speed <= 0:
            raise ValueError("the demo's speed must be positive")
        self.keep = out_dir is not None
        self.out = demo.demo_out_dir(out_dir)
        self.voice, self.voice_out = voice, voice_out
        self.prefer_audio = prefer_audio
        self.speed, self.tree_seconds, self.manual_clock = speed, tree_seconds, manual_clock
        self.teach_script = load_script(demo.asset_path(demo.TEACH_SCRIPT))
        self.recognize_script = load_script(demo.asset_path(demo.RECOGNIZE_SCRIPT))
        self.phase = Phase.TEACH
        self.lines: list[str] = []
        self.result: Any = None

    # -- phases ------------------------------------------------------------------------------

    def first_screen(self, app: PoseApp) -> Screen:
        from poseapp.session import demo
        from poseapp.session.script import iter_script_frames
        from poseapp.speech.grammar import Grammar
        from poseapp.tui.app import teach_driver, teach_screen

        grammar = Grammar.load(self.teach_script.grammar)
        app.language = grammar.language

        def speech() -> Any:
            plan = demo.plan_speech(self.teach_script, grammar, self.out, self.prefer_audio)
            driver.emit(records.Notice(
                message=plan.notice or f"the teacher's words: {plan.how}").to_json())
            return plan.feed

        driver = teach_driver(self.out / "teach", grammar,
                              iter_script_frames(self.teach_script), speech,
                              source_info={"frames": "simulator", "speech": "demo"},
                              speed=self.speed, manual_clock=self.manual_clock)
        app.drivers.append(driver)
        return teach_screen(driver, typing=False)  # the teacher is scripted: no phrase box

    def teach_finished(self, app: PoseApp, message: TeachFinished) -> None:
        from poseapp.tui.phrases import label_phrase

        result = self.result = message.record["result"]
        self.lines.append(f"taught {len(result.counts)} poses:")
        width = max((len(label_phrase(k, app.language)) for k in result.counts), default=0)
        for label, n in sorted(result.counts.items()):
            self.lines.append(f"  {label_phrase(label, app.language):<{width}}  {n:4d} frames"
                              f"  {label}")
        if result.model_path is None:
            self.lines.append("no model was trained")
            self._end(app)
            return
        self.phase = Phase.TREE
        screen = ResultScreen(message.record, message.warnings, actions=("next",),
                              language=app.language)
        app.push_screen(screen)
        if self.tree_seconds > 0:
            screen.set_timer(self.tree_seconds, screen.action_continue)

    def result_action(self, app: PoseApp, message: ResultAction) -> None:
        if self.phase is not Phase.TREE or message.action != "next":
            return
        self.phase = Phase.RECOGNIZE
        from poseapp.learning.tree import PoseModel
        from poseapp.session.script import iter_script_frames
        from poseapp.tui.app import recognize_driver, recognize_screen, teller_factory

        model = PoseModel.load(self.result.model_path)
        make = teller_factory(self.voice, self.voice_out or self.out / "voice")
        driver = recognize_driver(model, iter_script_frames(self.recognize_script),
                                  speed=self.speed, manual_clock=self.manual_clock, score=True,
                                  make_teller=(lambda: make(model)) if make else None)
        app.drivers.append(driver)
        notices = [] if make else ["voice off: announcements as text"]
        # after the next refresh: a Header mounting while the previous screen's Header is
        # still being set up can miss its title widget (a Textual race seen under load)
        app.call_after_refresh(app.push_screen, recognize_screen(
            driver, notices, model_path=self.result.model_path, steer=False))

    def recognize_ended(self, app: PoseApp, message: RecognizeEnded) -> None:
        if self.phase is not Phase.RECOGNIZE:
            return
        end = records.End.from_json(message.record)
        self.lines.append(f"recognized {len(self.recognize_script.people)} people never "
                          "seen in training:")
        if end.frame_accuracy is not None:
            self.lines.append(f"  frame by frame: {end.frame_accuracy:.1%} correct")
        if end.stable_accuracy is not None:
            self.lines.append(f"  announced pose: {end.stable_accuracy:.1%} of the frames")
        said = [r.sentence for r in map(records.from_json, app.recognize_events)
                if isinstance(r, records.Pose) and r.sentence]
        self.lines.append(f"  {len(said)} announcements, e.g. “{said[0]}”" if said else
                          "  no announcements")
        self.lines.append(f"session folder: {self.out}" if self.keep else
                          "the session folder is temporary (give -o DIR to keep it)")
        self._end(app)

    def _end(self, app: PoseApp) -> None:
        self.phase = Phase.END
        app.call_after_refresh(app.push_screen, DemoEndScreen(self.lines))

    def clean_up(self) -> None:
        """Remove the temporary session folder (kept when one was asked for)."""
        if not self.keep:
            shutil.rmtree(self.out, ignore_errors=True)
