"""What the TUI does with an internal error (a bug): the traceback goes to a report file and
the terminal gets one line, instead of the screenful Textual would print.

Textual calls ``App._handle_exception`` with any exception a handler lets escape and then
closes the app; :class:`~poseapp.tui.app.PoseApp` hands it here.
"""

from __future__ import annotations

import os
import time
import traceback
from pathlib import Path

from poseapp.paths import cache_dir


def write_report(error: BaseException, folder: Path | None = None) -> Path | None:
    """The traceback of ``error`` in a new file under ``folder``; None if it cannot be written."""
    folder = cache_dir("crashes") if folder is None else folder
    text = "".join(traceback.format_exception(error))
    try:
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"crash-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.txt"
        path.write_text(text, encoding="utf-8")
    except OSError:
        return None
    return path


def one_line(error: BaseException, report: Path | None) -> str:
    """What the user is told: the error in a line, and where its details are."""
    what = " ".join(str(error).split()) or "no message"
    where = f"the details are in {report}" if report else "its details could not be saved"
    return (f"stopped on an internal error ({type(error).__name__}: {what[:200]}); "
            f"{where}: please report it")
