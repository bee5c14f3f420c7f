"""Handlers behind `poseapp teach`, `recognize` and `demo`: build the inputs, run a front end.

Imported only when one of those commands runs, so it may import the heavy modules.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from poseapp import records
from poseapp.cli import CliError
from poseapp.cli._common import frames_spec, load_grammar, load_model, notice, open_frames
from poseapp.errors import InternalError
from poseapp.speech.reasons import reason_of

if TYPE_CHECKING:  # numpy: not loaded at import time
    from poseapp.skeleton import Frame

# -- inputs ------------------------------------------------------------------------------


def frames_from_args(args: argparse.Namespace) -> tuple[Iterable[Frame], Any, Any]:
    """(frames, reader or None, script or None) from --frames / --script."""
    from poseapp.session.script import ScriptError, iter_script_frames, load_script

    spec = frames_spec(args)
    if spec:
        reader = open_frames(spec, mirror=getattr(args, "mirror", False))
        if getattr(reader, "kind", None) == "sim" and not args.headless:
            return reader.simulator, None, None  # the TUI steps it and steers it with keys
        if getattr(reader, "kind", None) in ("udp", "osc"):
            notice(f"listening on {reader.description} (Ctrl+C to stop)")
        if getattr(reader, "kind", None) in ("camera", "video"):
            notice(f"{reader.description}: {reader.notice}")
        return reader, reader, None
    if getattr(args, "script", None):
        try:
            script = load_script(args.script)
        except ScriptError as exc:
            raise CliError(str(exc)) from None
        return iter_script_frames(script), None, script
    raise CliError("no frames: give --frames FILE or --script SCRIPT")


def speech_from_args(args: argparse.Namespace, grammar: Any, script: Any) -> tuple[Any, str]:
    """(speech feed, description) from --audio / --transcript / --mic / the script."""
    from poseapp.session.runner import AudioFeed, MicFeed, TranscriptFeed

    if args.transcript:
        from poseapp.speech.transcript import TranscriptError

        try:
            return TranscriptFeed.from_file(args.transcript), f"transcript {args.transcript}"
        except (TranscriptError, OSError) as exc:
            raise CliError(f"cannot read transcript: {exc}") from None
    if args.audio or args.mic:
        model_path = resolve_asr_model(args.asr_model, grammar)
        from poseapp.speech.asr import AsrError, SpeechModel, VoskRecognizer

        try:
            delays = getattr(args, "endpoint_delays", None)
            model = model_path if delays is None else SpeechModel.load(model_path, endpoint=delays)
            recognizer = VoskRecognizer(model, grammar, **early_commit(args))
        except AsrError as exc:
            raise CliError(str(exc)) from None
        for word in recognizer.grammar_check.missing_words:
            notice(f"the speech model does not know the grammar word {word!r}")
        if args.audio:
            from poseapp.speech.audio import WavError, read_wav

            try:
                samples = read_wav(args.audio)
            except (WavError, OSError) as exc:
                raise CliError(f"cannot read audio {args.audio}: {exc}") from None
            return AudioFeed(recognizer, samples), f"audio {args.audio} via Vosk"
        from poseapp.speech.audio import AudioUnavailable, MicSource

        try:
            mic = MicSource().open()
        except AudioUnavailable as exc:
            raise CliError(str(exc)) from None
        return MicFeed(recognizer, mic), "microphone via Vosk"
    if script is not None:
        return TranscriptFeed(script.transcript()), "the script's transcript"
    raise CliError("no speech: give --audio WAV, --transcript TSV or --mic")


def early_commit(args: argparse.Namespace) -> dict[str, Any]:
    """The recognizer's ``stable_partial`` from --early-commit (absent: the default)."""
    if not hasattr(args, "early_commit"):
        return {}
    return {"stable_partial": args.early_commit}


def resolve_asr_model(explicit: str | None, grammar: Any) -> Path:
    from poseapp.speech.vosk_models import ModelNotFound, resolve_model

    try:
        return resolve_model(explicit, language=grammar.language)
    except ModelNotFound as exc:
        raise CliError(str(exc)) from None


def watch_skipped(frames: Iterable[Frame], reader: Any, warn: Any) -> Iterator[Frame]:
    """Pass frames through, reporting each malformed line the reader skipped."""
    seen = 0
    for frame in frames:
        if reader is not None and len(reader.skipped) > seen:
            for line, why in reader.skipped[seen:]:
                warn(f"skipped frame line {line}: {why}")
            seen = len(reader.skipped)
        yield frame
    if reader is not None and len(reader.skipped) > seen:
        for line, why in reader.skipped[seen:]:
            warn(f"skipped frame line {line}: {why}")


# -- headless ----------------------------------------------------------------------------


def voice_choice(args: argparse.Namespace) -> str:
    """speak | wav | none from --no-voice / --voice-out."""
    return "none" if args.no_voice else ("wav" if args.voice_out else "speak")


def session_folder(args: argparse.Namespace) -> str | None:
    """The teaching session's folder: -o (a new one) or --resume (one on disk)."""
    resume = getattr(args, "resume", None)
    if resume and args.out and Path(args.out) != Path(resume):
        raise CliError("give either -o SESSION_DIR (a new session) or --resume SESSION_DIR")
    return resume or args.out


def teach_settings(args: argparse.Namespace) -> Any:
    """TeachSettings from the options; the join window follows --endpoint-delays."""
    from poseapp.session.teach import TeachSettings

    delays = getattr(args, "endpoint_delays", None)
    extra = {} if delays is None else {"join_window": delays.join_window}
    return TeachSettings(settle=args.settle, features=args.features, **extra)


def teach_headless(args: argparse.Namespace) -> int:
    from poseapp.session.runner import json_printer, run_teach
    from poseapp.session.store import SessionFolderError
    from poseapp.session.teach import TeachSession

    out = session_folder(args)
    if out is None:
        raise CliError("headless teaching needs -o SESSION_DIR (or --resume SESSION_DIR)")
    settings = teach_settings(args)
    grammar = load_grammar(args.grammar)
    frames, reader, script = frames_from_args(args)
    feed, how = speech_from_args(args, grammar, script)
    try:
        session = TeachSession(
            out,
            grammar,
            settings,
            emit=json_printer(),
            source={"frames": frames_spec(args) or args.script, "speech": how},
            resume=bool(getattr(args, "resume", None)),
        )
    except SessionFolderError as exc:
        raise CliError(str(exc)) from None
    realtime = args.realtime or args.mic  # live speech: the frames must keep its pace
    try:
        result = run_teach(session, watch_skipped(frames, reader, session.warn), feed, realtime)
    except KeyboardInterrupt:
        session.abandon(reason="interrupted")
        close = getattr(feed, "close", None)
        if close is not None:
            close()
        notice(f"interrupted: the session is kept in {out}; train it with: poseapp train {out}")
        return 130
    if result.model_path is None:
        notice(f"no model trained; the recording is kept in {result.out_dir}")
        return 1
    return 0


def tracker_settings(args: argparse.Namespace) -> Any:
    """The recognition settings the command line chose (``--no-reject-untaught``)."""
    from poseapp.live.tracker import TrackerSettings

    return TrackerSettings(reject_untaught=getattr(args, "reject_untaught", True))


def recognize_headless(args: argparse.Namespace) -> int:
    from poseapp.live.teller import spoken_record
    from poseapp.live.tracker import IncompatibleStream
    from poseapp.session.recognize import RecognizeSession, build_teller
    from poseapp.session.runner import json_printer, run_recognize

    model = load_model(args.model)
    sink = None
    if getattr(args, "events_out", None):
        from poseapp.live.events_out import open_events_out

        sink = open_events_out(args.events_out)  # a bad value fails before anything starts
    frames, reader, _ = frames_from_args(args)
    emit = printer = json_printer()
    if sink is not None:
        events_out = sink

        def emit(record: dict[str, Any]) -> None:
            events_out.send(record)  # queued first: never waits on stdout
            printer(record)

    # --no-voice: the JSON lines carry the sentences; faster than real time, a busy
    # speaker would drop announcements: keep them all. The notice is the first record;
    # "spoken" records come only for audio really played.
    teller = build_teller(
        model, voice_choice(args), args.voice_out, keep_all=not args.realtime,
        on_notice=lambda message: printer(records.Notice(message=message).to_json()),
        on_spoken=lambda said: emit(spoken_record(said)) if said.played else None,
    )
    session = RecognizeSession(model, teller=teller, settings=tracker_settings(args),
                               emit=emit)

    def warn(message: str) -> None:
        emit(records.Warning(message=message).to_json())

    interrupted = False
    try:
        run_recognize(session, watch_skipped(frames, reader, warn), args.realtime)
    except IncompatibleStream as exc:
        if teller is not None:
            teller.close()
        raise CliError(f"these frames cannot be used with this model: {exc}") from None
    except KeyboardInterrupt:  # Ctrl+C ends a live source: stop cleanly, with the summary
        interrupted = True
        session.finish(0.0)
    finally:
        if reader is not None:
            reader.close()
        if sink is not None:
            sink.close()
            if sink.stats.dropped or sink.stats.errors:
                notice(f"events out {sink.description}: {sink.stats.dropped} dropped, "
                       f"{sink.stats.errors} send errors")
    poses = [r for r in map(records.from_json, session.events) if isinstance(r, records.Pose)]
    spoken = wavs = notice_text = None
    if teller is not None:
        spoken = tuple(s.text for s in teller.played)  # really played, nothing else
        wavs = tuple(str(s.path) for s in teller.spoken if s.path is not None) or None
        notice_text = teller.notice or None
    from poseapp.sources import source_stats

    emit(records.Summary(frames=session.frames_seen, pose_events=len(poses), spoken=spoken,
                         wavs=wavs, notice=notice_text, interrupted=interrupted,
                         source=source_stats(reader) if reader is not None else None).to_json())
    return 130 if interrupted else 0


class DemoPrinter:
    """Readable progress lines for the headless demo."""

    def __init__(self, stream: Any = None) -> None:
        self.out = stream or sys.stdout
        self.language = "es"  # the session's, from its first record

    def __call__(self, data: dict[str, Any]) -> None:
        from poseapp.tui.phrases import label_phrase  # the TUI's wording of a pose

        r = records.from_json(data)
        t = f"[{r.t:6.1f}s]" if r is not None else ""
        line = None
        if isinstance(r, records.Session):
            self.language = r.grammar
            line = f"Teaching: a simulated teacher; speech from {r.speech}"
        elif isinstance(r, records.Utterance):
            line = f"{t} heard  \u00ab{r.text}\u00bb"
        elif isinstance(r, records.Command):
            if r.kind == "LABEL":
                extra = " (position kept from before)" if r.position_inferred else ""
                phrase = label_phrase(r.label, self.language)
                line = f"{'':9} -> label {phrase} ({r.label}){extra}"
            elif r.kind in ("CHANGE", "STOP", "UNDO"):
                line = f"{'':9} -> {r.kind}"
        elif isinstance(r, records.Rejected):
            line = f"{'':9} -> not understood: {reason_of(r)}"
        elif isinstance(r, records.SegmentDropped):
            line = (f"{'':9} -> {label_phrase(r.label, self.language)} ({r.label}) taken back "
                    f"({r.why}): its frames are not used")
        elif isinstance(r, records.Notice):
            line = f"note: {r.message}"
        elif isinstance(r, records.Warning):
            line = f"warning: {r.message}"
        elif isinstance(r, records.Trained):
            acc = r.cv_accuracy
            acc_text = f", cross-validated accuracy {acc:.1%}" if acc is not None else ""
            line = (
                f"Trained a decision tree on {sum(r.frames_per_label.values())} frames "
                f"(features: {r.feature_set}{acc_text})"
            )
        elif isinstance(r, records.CrossValidated):
            acc = r.cv_accuracy
            acc_text = f"accuracy {acc:.1%}" if acc is not None else "too little data to estimate"
            leaves = (r.tree or {}).get("leaves")
            line = (f"Cross-validated: {acc_text}"
                    + (f"; the pruned tree has {leaves} leaves" if r.changed and leaves else ""))
        elif isinstance(r, records.Pose):
            line = f"{t} person {r.user}: {r.label or '':<22} \u00ab{r.sentence}\u00bb"
        elif isinstance(r, records.Lost):
            line = f"{t} person {r.user} left"
        if line is not None:
            self.out.write(line + "\n")
            self.out.flush()


def show_tree(model: Any) -> None:
    print("\nThe tree it learnt:\n")
    print(model.describe())
    print("\nRecognising two other simulated people:")


def demo_headless(args: argparse.Namespace) -> int:
    from poseapp.session.demo import run_demo
    from poseapp.session.runner import json_printer

    emit = json_printer() if args.json else DemoPrinter()
    voice = voice_choice(args)
    try:
        result = run_demo(
            args.out, voice=voice, voice_out=args.voice_out, emit=emit,
            prefer_audio=not args.transcript_only,
            on_trained=None if args.json else show_tree,
        )
    except FileExistsError as exc:
        raise CliError(str(exc)) from None
    for message in result.notices:
        notice(message)
    if result.model is None:
        notice("the demo trained no model")
        return 1
    if args.json:
        emit(
            records.DemoResult(
                session=None if result.out_dir is None else str(result.out_dir),
                frame_accuracy=result.frame_accuracy,
                stable_accuracy=result.stable_accuracy,
                announcements=len(result.announcements),
            ).to_json()
        )
        return 0
    if result.frame_accuracy is not None:
        print(
            f"\nCross-user accuracy: {result.frame_accuracy:.1%} of frames "
            f"(stable announced pose right {result.stable_accuracy:.1%} of the time, "
            "transitions included)"
        )
    if result.out_dir is not None:
        print(f"Session folder: {result.out_dir}")
    return 0


# -- TUI ---------------------------------------------------------------------------------


def _live_simulator(seed: int = 0) -> Any:
    from poseapp.sim.people import Person
    from poseapp.sim.simulator import BodySimulator

    return BodySimulator(Person(), seed=seed)


def teach_tui(args: argparse.Namespace) -> int:
    from poseapp.session.store import SessionFolderError
    from poseapp.tui.app import run_teach_tui
    from poseapp.tui.drivers import mic_speech

    settings = teach_settings(args)  # checked first
    grammar = load_grammar(args.grammar)
    if frames_spec(args) or args.script:
        frames, _, script = frames_from_args(args)
        frames_how = frames_spec(args) or args.script
    else:
        frames, script, frames_how = _live_simulator(), None, "simulator (steered with keys)"
    if args.audio or args.transcript or script is not None and not args.mic:
        # Built in the session thread: loading Vosk does not delay the first screen.
        def speech() -> Any:
            return speech_from_args(args, grammar, script)[0]
    else:
        speech = mic_speech(grammar, args.asr_model,  # no mic/model: a notice, typing works
                            endpoint=getattr(args, "endpoint_delays", None), **early_commit(args))
    out = Path(session_folder(args) or f"sessions/teach-{time.strftime('%Y%m%d-%H%M%S')}")
    try:
        result = run_teach_tui(
            out, grammar, frames, speech=speech, settings=settings,
            source_info={"frames": frames_how, "speech": "tui"},
            resume=bool(getattr(args, "resume", None)),
        )
    except SessionFolderError as exc:
        raise CliError(str(exc)) from None
    except InternalError as exc:  # a bug closed the screen: what was recorded is on disk
        raise CliError(f"{exc}; what was recorded is kept in {out}: continue it with "
                       f"poseapp teach --resume {out}") from None
    if result is None or result.model_path is None:
        notice(f"no model trained; the recording is kept in {out}: continue it with "
               f"poseapp teach --resume {out}, or train what it has with poseapp train {out}")
        return 1
    print(f"model: {result.model_path}")
    return 0


def recognize_tui(args: argparse.Namespace) -> int:
    from poseapp.session.recognize import build_teller
    from poseapp.tui.app import run_recognize_tui

    model = load_model(args.model)
    sink = None
    if getattr(args, "events_out", None):
        from poseapp.live.events_out import open_events_out

        sink = open_events_out(args.events_out)  # a bad value fails before the screen opens
    if frames_spec(args) or args.script:
        frames, _, _ = frames_from_args(args)
    else:
        frames = _live_simulator()
    teller = build_teller(model, voice_choice(args), args.voice_out)
    notices = [f"pose events also go to {sink.description}"] if sink is not None else []
    try:
        events = run_recognize_tui(model, frames, teller=teller, events_out=sink,
                                   notices=notices, model_path=args.model,
                                   settings=tracker_settings(args))
    finally:
        if sink is not None:
            sink.close()
            if sink.stats.dropped or sink.stats.errors:
                notice(f"events out {sink.description}: {sink.stats.dropped} dropped, "
                       f"{sink.stats.errors} send errors")
    poses = [r for r in map(records.from_json, events) if isinstance(r, records.Pose)]
    print(f"{len(poses)} pose announcements")
    return 0


def demo_tui(args: argparse.Namespace) -> int:
    from poseapp.tui.app import run_demo_tui

    voice = voice_choice(args)
    speed = getattr(args, "speed", None)
    if speed is not None and not speed > 0:
        raise CliError(f"--speed must be a positive number, not {speed}")
    try:
        app = run_demo_tui(args.out, voice=voice, voice_out=args.voice_out,
                           prefer_audio=not args.transcript_only, speed=speed)
    except FileExistsError as exc:
        raise CliError(str(exc)) from None
    result = app.teach_result
    return 0 if result is not None and result.model_path is not None else 1
