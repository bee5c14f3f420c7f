"""`poseapp demo`: the whole loop on simulated people, needing nothing but the package."""

from __future__ import annotations

import argparse

from poseapp.cli._dispatch import run_front_end


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "demo",
        help="teach, train and recognize on simulated people (no sensor, mic or model needed)",
        description="A simulated teacher teaches six poses by voice, the tree is trained and "
        "shown, then two other simulated people are recognized and their poses announced.",
    )
    p.add_argument("--headless", action="store_true", help="no TUI: print the steps as text")
    p.add_argument("--json", action="store_true",
                   help="JSON lines instead of the TUI or the text (implies --headless)")
    p.add_argument("--speed", type=float, default=None, metavar="X",
                   help="TUI: session seconds per wall-clock second (default 2.5)")
    p.add_argument("-o", "--out", metavar="DIR", help="keep the demo session in DIR")
    voice = p.add_mutually_exclusive_group()
    voice.add_argument("--voice-out", metavar="DIR", help="write announcements as WAV files")
    voice.add_argument("--no-voice", action="store_true", help="print announcements only")
    p.add_argument(
        "--transcript-only",
        action="store_true",
        help="use the script's transcript even when a Vosk model is installed",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.json:  # JSON lines are for a program reading them, in a terminal or not
        args.headless = True
    return run_front_end(args, "demo")
