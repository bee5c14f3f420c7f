"""The demo: the whole teach -> train -> recognize -> tell loop on the embedded default.

Needs nothing but the package. A simulated teacher (``assets/demo-teach.script``) teaches
six poses by voice: through real audio and Vosk when a Spanish model is installed and
espeak-ng can synthesize the script's phrases, by the script's timed transcript otherwise.
The tree is trained and shown; then two other simulated people
(``assets/demo-recognize.script``) are recognized and their poses announced (spoken when
espeak-ng and a sound device are there, printed otherwise), with a final cross-user score.

The steps are plain functions over the session objects; the headless runner and the TUI
both drive them.
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from poseapp import records
from poseapp.session.script import SessionScript, iter_script_frames, load_script

Emit = Callable[[dict[str, Any]], None]

TEACH_SCRIPT = "demo-teach.script"
RECOGNIZE_SCRIPT = "demo-recognize.script"


def asset_path(name: str) -> Path:
    """Path of a file shipped in poseapp.assets (the repository's assets/ folder)."""
    return Path(str(resources.files("poseapp.assets").joinpath(name)))


@dataclass
class SpeechPlan:
    """How the demo's speech is heard: ``feed`` for the session, ``how`` for the user."""

    feed: Any
    how: str
    notice: str | None = None


def plan_speech(
    script: SessionScript, grammar: Any, workdir: Path, prefer_audio: bool = True
) -> SpeechPlan:
    """Real audio through Vosk when a model and espeak-ng are here, else the transcript."""
    from poseapp.session.runner import AudioFeed, TranscriptFeed

    transcript = TranscriptFeed(script.transcript())
    if not prefer_audio:
        return SpeechPlan(transcript, "timed transcript (audio not requested)")
    try:
        from poseapp.speech.vosk_models import ModelNotFound, resolve_model
    except ImportError:  # pragma: no cover - the speech package is part of poseapp
        return SpeechPlan(transcript, "timed transcript")
    try:
        model_path = resolve_model(None, language=grammar.language)
    except ModelNotFound:
        return SpeechPlan(
            transcript,
            "timed transcript",
            notice=f"no {grammar.language} Vosk model installed: the teacher's words come from "
            f"the script's transcript (poseapp models download {grammar.language} "
            "to hear them through real speech recognition)",
        )
    if shutil.which("espeak-ng") is None:
        return SpeechPlan(
            transcript,
            "timed transcript",
            notice="espeak-ng is not installed: the teacher's words come from the transcript",
        )
    from poseapp.speech.asr import VoskRecognizer
    from poseapp.speech.synth import render_timeline

    voice = script.voice or grammar.language
    samples, _ = render_timeline(
        [(s.t, s.args[0]) for s in script.says], voice, word_by_word=False
    )
    recognizer = VoskRecognizer(model_path, grammar)
    return SpeechPlan(AudioFeed(recognizer, samples), f"espeak-ng audio through Vosk ({model_path.name})")


@dataclass
class DemoResult:
    """What the headless demo did. ``out_dir``: the session folder, None when it was a
    temporary one (removed at the end)."""

    out_dir: Path | None
    teach: Any = None
    model: Any = None
    tree_text: str = ""
    recognize_events: list[dict[str, Any]] = field(default_factory=list)
    frame_accuracy: float | None = None
    stable_accuracy: float | None = None
    announcements: list[str] = field(default_factory=list)
    notices: list[str] = field(default_factory=list)


def demo_out_dir(out_dir: str | Path | None) -> Path:
    """A fresh folder for the demo's session (a temporary one unless given)."""
    if out_dir is None:
        return Path(tempfile.mkdtemp(prefix="poseapp-demo-"))
    from poseapp.errors import OutputError
    from poseapp.session.store import describe_os_error

    path = Path(out_dir)
    try:
        if path.exists() and not path.is_dir():
            raise OutputError(f"{path} is a file, not a folder: choose a new folder for the demo")
        if path.exists() and any(path.iterdir()):
            raise FileExistsError(f"{path} is not empty: choose a new folder for the demo")
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".poseapp-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except (FileExistsError, OutputError):
        raise
    except OSError as exc:
        raise OutputError(describe_os_error(path, exc)) from None
    return path


def run_teach_phase(out_dir: Path, emit: Emit | None = None, prefer_audio: bool = True):
    """Teach the demo poses; returns (TeachResult, SpeechPlan)."""
    from poseapp.session.runner import run_teach
    from poseapp.session.teach import TeachSession
    from poseapp.speech.grammar import Grammar

    script = load_script(asset_path(TEACH_SCRIPT))
    grammar = Grammar.load(script.grammar)
    plan = plan_speech(script, grammar, out_dir, prefer_audio)
    if plan.notice and emit is not None:
        emit(records.Notice(message=plan.notice).to_json())
    session = TeachSession(
        out_dir / "teach", grammar, emit=emit, source={"speech": plan.how, "frames": "simulator"}
    )
    result = run_teach(session, iter_script_frames(script), plan.feed)
    return result, plan


def run_recognize_phase(
    model: Any, teller: Any | None, emit: Emit | None = None
) -> tuple[list[dict[str, Any]], float | None, float | None]:
    """Recognize the other simulated people; returns events, frame and stable accuracy."""
    from poseapp.session.recognize import RecognizeSession, frame_accuracy, recognition_scores
    from poseapp.session.runner import run_recognize

    script = load_script(asset_path(RECOGNIZE_SCRIPT))
    frames = list(iter_script_frames(script))
    session = RecognizeSession(model, teller=teller, emit=emit)
    events = run_recognize(session, frames)
    stable = recognition_scores(session)["stable_accuracy"]
    return events, frame_accuracy(model, frames), stable


def run_demo(
    out_dir: str | Path | None = None,
    voice: str = "speak",
    voice_out: str | Path | None = None,
    emit: Emit | None = None,
    prefer_audio: bool = True,
    on_trained: Callable[[Any], None] | None = None,
) -> DemoResult:
    """The whole demo, headless. ``voice``: speak | wav | none.

    ``on_trained(model)`` is called between teaching and recognition (to show the tree).
    Without ``out_dir`` the session lives in a temporary folder, removed at the end (also
    on an error or Ctrl+C); the result's ``out_dir`` is None then.
    """
    out = demo_out_dir(out_dir)
    try:
        result = _run_demo_in(out, voice, voice_out, emit, prefer_audio, on_trained)
    finally:
        if out_dir is None:
            shutil.rmtree(out, ignore_errors=True)
    if out_dir is None:
        result.out_dir = None
    return result


def _run_demo_in(out: Path, voice: str, voice_out: str | Path | None, emit: Emit | None,
                 prefer_audio: bool, on_trained: Callable[[Any], None] | None) -> DemoResult:
    result = DemoResult(out_dir=out)
    teach, plan = run_teach_phase(out, emit, prefer_audio)
    result.teach = teach
    if teach.model_path is None:
        return result
    from poseapp.learning.model import PoseModel

    model = PoseModel.load(teach.model_path)
    result.model = model
    result.tree_text = model.describe()
    if on_trained is not None:
        on_trained(model)
    from poseapp.live.teller import spoken_record
    from poseapp.session.recognize import build_teller

    def on_notice(message: str) -> None:
        # Reported at once (before the first announcement), as a record when there is an
        # emit; otherwise kept for the caller to show.
        if emit is not None:
            emit(records.Notice(message=message).to_json())
        else:
            result.notices.append(message)

    def on_spoken(said: Any) -> None:
        if emit is not None and said.played:
            emit(spoken_record(said))

    teller = build_teller(model, voice, voice_out or out / "voice", keep_all=True,
                          on_notice=on_notice, on_spoken=on_spoken)
    events, result.frame_accuracy, result.stable_accuracy = run_recognize_phase(
        model, teller, emit
    )
    result.recognize_events = events
    result.announcements = [
        rec.sentence for rec in map(records.from_json, events) if isinstance(rec, records.Pose)
    ]
    return result
