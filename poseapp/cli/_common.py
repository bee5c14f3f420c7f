"""Helpers shared by the command modules (standard library only at import time)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from poseapp.cli import CliError


def add_grammar_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--grammar",
        default="es",
        metavar="es|en|ko|FILE",
        help="pose grammar: a built-in language or an .abnf file (default: es)",
    )


def load_grammar(name: str) -> Any:
    from poseapp.speech.abnf import GrammarError
    from poseapp.speech.grammar import Grammar

    try:
        return Grammar.load(name)
    except (GrammarError, OSError, ValueError) as exc:
        raise CliError(f"cannot load grammar {name!r}: {exc}") from None


#: ``--frames SOURCE`` help, shared by teach, recognize and frames info.
FRAMES_HELP = (
    "skeleton frames: a file (.jsonl, .jsonl.gz, .parquet, .npz), - (JSON lines on stdin, "
    "header first), udp://HOST:PORT, osc://HOST:PORT (listen), camera:N, video:PATH or sim"
)


def open_frames(spec: str, mirror: bool = False) -> Any:
    """The frame source a ``--frames`` value names (a file, ``-``, ``udp://``, ``osc://``,
    ``camera:N``, ``video:PATH``, ``sim``: see ``poseapp.sources``); a bad one raises a
    one-line ``PoseappError``. ``mirror``: un-mirror a selfie camera or video."""
    from poseapp.sources import open_source

    return open_source(spec, mirror=mirror)


def add_camera_options(group: argparse._MutuallyExclusiveGroup,
                       parser: argparse.ArgumentParser) -> None:
    """``--camera [N]`` and ``--video PATH`` (shorthands of ``--frames camera:N|video:PATH``,
    in the frame-source group) and ``--mirror``."""
    group.add_argument(
        "--camera", nargs="?", type=int, const=0, metavar="N",
        help="camera N (default 0) through MediaPipe pose, one person (poseapp[camera])",
    )
    group.add_argument("--video", metavar="PATH", help="a video file through MediaPipe pose")
    parser.add_argument(
        "--mirror", action="store_true", help="the camera or video is mirrored (a selfie view)"
    )


def frames_spec(args: argparse.Namespace) -> str | None:
    """The ``--frames`` value, with ``--camera N`` / ``--video PATH`` spelt out."""
    if getattr(args, "camera", None) is not None:
        return f"camera:{args.camera}"
    if getattr(args, "video", None):
        return f"video:{args.video}"
    return getattr(args, "frames", None)


def load_model(path: str) -> Any:
    """A trained PoseModel, or a one-line error saying why the file is refused."""
    from poseapp.learning.model import ModelFileError, PoseModel

    try:
        return PoseModel.load(path)
    except ModelFileError as exc:
        raise CliError(str(exc)) from None


def interactive_terminal() -> bool:
    return sys.stdin.isatty() and sys.stdout.isatty()


def notice(message: str) -> None:
    print(f"poseapp: {message}", file=sys.stderr)
