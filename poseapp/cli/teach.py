"""`poseapp teach`: teach poses by voice (TUI, or --headless from files)."""

from __future__ import annotations

import argparse

from poseapp.cli._common import FRAMES_HELP, add_camera_options, add_grammar_option
from poseapp.cli._dispatch import run_front_end
from poseapp.defaults import EARLY_COMMIT_SECONDS, SETTLE_SECONDS


def _endpoint_delays(text: str):
    from poseapp.speech.asr import EndpointDelays

    try:
        return EndpointDelays.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _early_commit(text: str) -> float | None:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a number of seconds, not {text!r}") from None
    if not 0.0 <= value <= 5.0:
        raise argparse.ArgumentTypeError(f"seconds from 0 (off) to 5, not {text}")
    return value or None


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "teach",
        help="teach poses by saying their names",
        description="Stand in a pose and say its name; 'cambio' marks a transition, 'borra eso' "
        "takes the last pose back and 'para' ends the session and trains the tree (continue "
        "it later with --resume). Frames and speech share one clock.",
    )
    p.add_argument("--headless", action="store_true", help="no TUI: print JSON events")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--frames", metavar="SOURCE", help=FRAMES_HELP)
    add_camera_options(src, p)
    src.add_argument(
        "--script", metavar="SCRIPT", help="a session script: frames and words rendered from it"
    )
    speech = p.add_mutually_exclusive_group()
    speech.add_argument("--audio", metavar="WAV", help="speech from a WAV file, through Vosk")
    speech.add_argument("--transcript", metavar="TSV", help="START<TAB>END<TAB>TEXT lines")
    speech.add_argument("--mic", action="store_true", help="speech from the microphone")
    p.add_argument("--asr-model", metavar="PATH", help="Vosk model folder (see poseapp models)")
    p.add_argument(
        "--endpoint-delays", metavar="R2,R3,R4", type=_endpoint_delays,
        help="seconds of silence that end an utterance, for Kaldi's endpoint rules 2-4 "
        "(confident, fairly confident, always; default 0.2,0.7,1.2; the model's own: 0.5,1,2)",
    )
    p.add_argument(
        "--early-commit", metavar="SECONDS", type=_early_commit, default=EARLY_COMMIT_SECONDS,
        help="show a command once the recognizer's partial result has held it this long, "
        f"before the utterance ends; the final result confirms or corrects it (default "
        f"{EARLY_COMMIT_SECONDS}; 0: off)",
    )
    add_grammar_option(p)
    p.add_argument("-o", "--out", metavar="SESSION_DIR", help="session folder to create")
    p.add_argument(
        "--resume",
        metavar="SESSION_DIR",
        help="continue a session folder on disk (after its STOP, too) and retrain it",
    )
    p.add_argument("--settle", type=float, default=SETTLE_SECONDS,
                   help=f"seconds after a label before its frames count ({SETTLE_SECONDS})")
    p.add_argument(
        "--features",
        default="body",
        choices=("body", "all", "orientation", "auto"),
        help="feature set of the model (default: body, which carries over between people)",
    )
    p.add_argument("--realtime", action="store_true", help="replay at the recording's pace")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    return run_front_end(args, "teach")
