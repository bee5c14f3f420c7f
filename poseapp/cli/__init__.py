"""Command line entry point. Each command group lives in its own module with ``register``.

Command modules must import only the standard library at module level: heavy imports
(numpy, sklearn, vosk, textual) belong inside the handlers, so ``--help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
from types import FrameType

from poseapp import __version__
from poseapp.errors import PoseappError

#: Modules under poseapp.cli, each defining ``register(subparsers)``.
COMMAND_MODULES = (
    "demo",
    "teach",
    "recognize",
    "simulate",
    "script",
    "frames",
    "grammar",
    "vosk_models",
    "dataset",
    "train",
    "evaluate",
    "pose_model",
)


class CliError(PoseappError):
    """A user-facing error: printed as one line, exit status 2."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="poseapp",
        description="Teach a computer body poses by voice, then recognise them live.",
    )
    parser.add_argument("--version", action="version", version=f"poseapp {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(f"poseapp.cli.{name}").register(sub)
    return parser


def _interrupt(signum: int, frame: FrameType | None) -> None:
    """SIGTERM and SIGHUP end a command as Ctrl+C does: what was recorded is kept and the
    command says how to go on (the TUI installs its own handlers that close the app)."""
    raise KeyboardInterrupt


def _stop_on_termination() -> None:
    for name in ("SIGTERM", "SIGHUP"):
        number = getattr(signal, name, None)  # SIGHUP does not exist on Windows
        if number is not None and signal.getsignal(number) is signal.SIG_DFL:
            signal.signal(number, _interrupt)


def main(argv: list[str] | None = None) -> int:
    _stop_on_termination()
    parser = build_parser()
    args = parser.parse_args(argv)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 0
    try:
        return int(func(args) or 0)
    except PoseappError as exc:
        from poseapp.text import safe  # the message may quote file names and contents

        print(f"poseapp: {safe(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return 0
