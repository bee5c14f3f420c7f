"""The TUI-or-headless choice for teach, recognize and demo (standard library only).

Apart from :mod:`poseapp.cli._common` so the handlers (:mod:`poseapp.cli._frontends`, which
import ``_common``) are imported by this module only: no import circle.
"""

from __future__ import annotations

import argparse

from poseapp.cli._common import interactive_terminal, notice


def run_front_end(args: argparse.Namespace, command: str) -> int:
    """The TUI in a terminal, headless otherwise (or with --headless), for teach/recognize/demo."""
    from poseapp.cli import _frontends

    if not args.headless and interactive_terminal():
        return getattr(_frontends, f"{command}_tui")(args)
    if not args.headless:
        notice(f"no terminal for the TUI: running {command} headless")
    return getattr(_frontends, f"{command}_headless")(args)
