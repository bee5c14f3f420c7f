"""`poseapp recognize`: recognize poses live and say them."""

from __future__ import annotations

import argparse

from poseapp.cli._common import FRAMES_HELP, add_camera_options
from poseapp.cli._dispatch import run_front_end


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "recognize",
        help="recognize poses with a trained model and announce them",
        description="Classify every frame of every person and announce each pose change.",
    )
    p.add_argument("--headless", action="store_true", help="no TUI: one JSON line per pose event")
    p.add_argument("--model", required=True, metavar="MODEL", help="a model from poseapp train")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--frames", metavar="SOURCE", help=FRAMES_HELP)
    add_camera_options(src, p)
    src.add_argument("--script", metavar="SCRIPT", help="frames rendered from a session script")
    voice = p.add_mutually_exclusive_group()
    voice.add_argument("--voice-out", metavar="DIR", help="write each announcement as a WAV")
    voice.add_argument("--no-voice", action="store_true", help="print only, do not speak")
    p.add_argument("--realtime", action="store_true", help="replay at the recording's pace")
    p.add_argument(
        "--no-reject-untaught", dest="reject_untaught", action="store_false",
        help="always announce the nearest taught pose, even for a pose far from all of them "
        "(by default such frames are 'none of the taught poses')",
    )
    p.add_argument(
        "--events-out", metavar="udp://HOST:PORT|osc://HOST:PORT",
        help="also send each pose event: a JSON record per UDP datagram, or OSC /poseapp/pose "
        "(user, label, confidence, t) and /poseapp/lost (user)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    return run_front_end(args, "recognize")
