"""One policy for every command that writes a file: checked before any work, never an
overwrite without ``--force``, written through a temporary file, one-line errors.

``check_output`` runs before a command reads or computes anything, so an impossible output
(``-o a_file/sub``, a missing or read-only folder, an existing file without ``--force``)
costs nothing and says so in one line. ``atomic_output`` writes to ``NAME.part`` beside the
target and renames it into place, so a failed or interrupted run leaves the old file (or
nothing), never half a file.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Iterable, Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

from poseapp.errors import OutputError
from poseapp.text import safe

FORCE_HELP = "overwrite the output if it exists"


def add_force(parser: argparse.ArgumentParser) -> None:
    """The ``--force`` option, the same on every command that writes."""
    parser.add_argument("--force", action="store_true", help=FORCE_HELP)


def _check_folder(folder: Path, target: Path) -> None:
    if not folder.exists():
        raise OutputError(f"cannot write {safe(target)}: folder {safe(folder)} does not exist")
    if not folder.is_dir():
        raise OutputError(f"cannot write {safe(target)}: {safe(folder)} is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write {safe(target)}: folder {safe(folder)} is read-only")


def check_output(path: str | os.PathLike[str], force: bool) -> Path:
    """Refuse (``OutputError``, one line) an output file that cannot or must not be written."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{safe(path)} is a folder: give a file name to write")
    if path.exists() and not force:
        raise OutputError(f"{safe(path)} exists; use --force to overwrite it")
    _check_folder(path.parent, path)
    return path


def check_output_dir(path: str | os.PathLike[str], force: bool, names: Iterable[str]) -> Path:
    """An output folder (created later): refuse a file in its place, a parent that cannot
    hold it, or (without ``--force``) any of ``names`` already in it."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"cannot write into {safe(path)}: it is a file, not a folder")
    if path.is_dir():
        existing = [name for name in names if (path / name).exists()]
        if existing and not force:
            raise OutputError(
                f"{safe(path / existing[0])} exists; use --force to overwrite it")
        _check_folder(path, path / (existing[0] if existing else "."))
    else:
        parent = path.parent
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
        _check_folder(parent, path)
    return path


def make_dir(path: Path) -> None:
    """``mkdir -p`` with a one-line error."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create folder {safe(path)}: {exc.strerror or exc}") from None


def part_path(path: Path) -> Path:
    """``NAME.part`` (keeping a ``.gz`` suffix last, since writers compress by suffix)."""
    if path.name.lower().endswith(".gz"):
        return path.with_name(path.name[:-3] + ".part.gz")
    return path.with_name(path.name + ".part")


def discard(path: Path) -> None:
    """Remove a temporary file if it is there; never raises."""
    with suppress(OSError):
        path.unlink(missing_ok=True)


@contextmanager
def atomic_output(path: str | os.PathLike[str], tmp: Path | None = None) -> Iterator[Path]:
    """Yield a temporary path to write (``tmp``, default ``part_path(path)``); on success
    it replaces ``path``.

    Any ``OSError`` (full disk, ``ulimit -f``, permissions) becomes one ``OutputError``
    line; on any failure the temporary file is removed.
    """
    path = Path(path)
    tmp = part_path(path) if tmp is None else tmp
    try:
        yield tmp
        os.replace(tmp, path)
    except OutputError:
        discard(tmp)
        raise
    except OSError as exc:
        discard(tmp)
        raise OutputError(f"cannot write {safe(path)}: {exc.strerror or exc}") from None
    except BaseException:
        discard(tmp)
        raise


__all__ = [
    "FORCE_HELP",
    "add_force",
    "atomic_output",
    "check_output",
    "check_output_dir",
    "discard",
    "make_dir",
    "part_path",
]
