"""The session folder: everything a teaching session records, written as it goes.

Layout of ``SESSION_DIR``::

    frames.jsonl    every frame received, flushed per frame (poseapp frame format)
    events.jsonl    the event log: utterances, commands, segments, warnings, training summary
    dataset.arff    the labelled frames (the thesis's 120 attributes, feature set ``all``),
                    appended and flushed as frames are committed; opens in Weka as it is
    model.json      the trained model (after STOP)
    summary.json    a short summary, rewritten at each segment change and at the end

A killed session keeps ``frames.jsonl`` and ``events.jsonl`` up to its last flush;
``poseapp train SESSION_DIR`` re-fuses them with the trainer's pure function.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from poseapp import records
from poseapp.errors import OutputError, PoseappError
from poseapp.events import ALL_LABELS, Command
from poseapp.learning.features import compute_frame_features, feature_names
from poseapp.skeleton import Frame, FrameBatch

FRAMES = "frames.jsonl"
EVENTS = "events.jsonl"
DATASET = "dataset.arff"
MODEL = "model.json"
SUMMARY = "summary.json"


class SessionFolderError(PoseappError):
    """The folder is not a poseapp session (or cannot be written)."""


def is_session_dir(path: str | Path) -> bool:
    path = Path(path)
    return path.is_dir() and (path / FRAMES).exists() and (path / EVENTS).exists()


class ArffAppender:
    """Writes an ARFF header once, then one flushed data row per labelled frame."""

    def __init__(self, path: Path, relation: str, labels: tuple[str, ...] = ALL_LABELS) -> None:
        self.path = path
        self._file: TextIO = open(path, "w", encoding="utf-8")  # noqa: SIM115 - long-lived
        self._file.write(f"% poseapp teaching session dataset\n@relation {relation}\n\n")
        for name in feature_names("all"):
            self._file.write(f"@attribute {name} numeric\n")
        self._file.write("@attribute class {" + ",".join(labels) + "}\n\n@data\n")
        self._file.flush()
        self.rows = 0
        self._keys: list[tuple[float, str]] = []  # (t, label) of each data row

    def write(self, frame: Frame, label: str) -> None:
        values = ",".join(f"{v:.5g}" for v in compute_frame_features("all", frame))
        self._file.write(f"{values},{label}\n")
        self._keys.append((frame.t, label))
        self.rows += 1

    def retain(self, keep: Callable[[float, str], bool]) -> None:
        """Rewrite the file with only the rows ``keep(t, label)`` accepts (an UNDO)."""
        self._file.close()
        lines = self.path.read_text(encoding="utf-8").splitlines(keepends=True)
        head = len(lines) - len(self._keys)
        kept = [i for i, (t, label) in enumerate(self._keys) if keep(t, label)]
        tmp = self.path.with_suffix(".arff.tmp")
        with open(tmp, "w", encoding="utf-8") as out:
            out.writelines(lines[:head])
            out.writelines(lines[head + i] for i in kept)
        os.replace(tmp, self.path)
        self._keys = [self._keys[i] for i in kept]
        self.rows = len(kept)
        self._file = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 - long-lived

    def flush(self) -> None:
        self._file.flush()

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()


def rewrite_dataset(path: Path, batch: FrameBatch, labels: tuple[str, ...] = ALL_LABELS) -> None:
    """Replace the live-appended dataset with the final fusion of the whole session."""
    tmp = path.with_suffix(".arff.tmp")
    appender = ArffAppender(tmp, relation="poseapp-session", labels=labels)
    for frame in batch:
        appender.write(frame, frame.label)
    appender.close()
    os.replace(tmp, path)


class EventLog:
    """Line-buffered JSON Lines log of records (:mod:`poseapp.records`, as their JSON
    objects); each record is flushed before ``write`` returns."""

    def __init__(self, path: Path) -> None:
        self._file: TextIO = open(path, "a", encoding="utf-8", buffering=1)  # noqa: SIM115

    def write(self, record: dict[str, Any]) -> None:
        self._file.write(json.dumps(record, ensure_ascii=False, default=_json_default) + "\n")

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    """Write JSON to a temporary file and rename it over ``path`` (never half a file)."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(
        json.dumps(data, ensure_ascii=False, indent=2, default=_json_default) + "\n",
        encoding="utf-8",
    )
    os.replace(tmp, path)


def read_events(path: str | Path) -> records.RecordsRead:
    """The records of an event log; unknown kinds and malformed lines (a torn last line of
    a killed writer, a line that is not an object, ...) are counted, never fatal."""
    return records.read_records_file(path)


@dataclass
class SessionOnDisk:
    """A session folder as read back: everything needed to train it or to continue it."""

    path: Path
    frames: FrameBatch  # every frame recorded (labels fused: None = not used)
    skipped: list  # (line, why) of frame lines that could not be read
    log: records.RecordsRead
    commands: list[Command]
    drops: list  # explicit drops (learning.segments.Drop): poses deleted or re-recorded
    settle: float

    @property
    def last_t(self) -> float | None:
        return float(self.frames.t.max()) if len(self.frames) else None

    @property
    def batch(self) -> FrameBatch:
        """The labelled frames (the ones training uses)."""
        used = np.array([label is not None for label in self.frames.labels], dtype=bool)
        return self.frames.select(used)


def read_session(path: str | Path, settle: float | None = None) -> SessionOnDisk:
    """Read a session folder (also of a killed session): frames fused with its commands.

    An empty or header-less frames.jsonl reads as no frames; unreadable event lines are
    skipped and counted (``log.malformed``).
    """
    from poseapp.formats.jsonl import FrameFileError, read_batch
    from poseapp.learning.segments import DEFAULT_SETTLE, Drop, fuse

    path = Path(path)
    if not is_session_dir(path):
        raise SessionFolderError(f"{path} is not a session folder (no {FRAMES} and {EVENTS})")
    try:
        if (path / FRAMES).stat().st_size == 0:
            batch, skipped = FrameBatch.empty(), []
        else:
            batch, skipped = read_batch(path / FRAMES)
    except FrameFileError as exc:
        raise SessionFolderError(f"{path}: {FRAMES} cannot be read ({exc})") from None
    except OSError as exc:
        raise SessionFolderError(describe_os_error(path, exc, reading=True)) from None
    try:
        log = read_events(path / EVENTS)
    except OSError as exc:
        raise SessionFolderError(describe_os_error(path, exc, reading=True)) from None
    commands = [rec.command() for rec in log.of(records.Command)]
    drops = [Drop(d.label, d.start, d.end, d.why) for d in log.of(records.SegmentDropped)
             if d.why != "undo"]  # UNDO's drops follow from its command
    if settle is None:
        sessions = log.of(records.Session)
        settle = sessions[0].settle if sessions else DEFAULT_SETTLE
    settle = float(settle)
    batch.labels = fuse(batch, commands, settle=settle, drops=drops)
    return SessionOnDisk(path, batch, skipped, log, commands, drops, settle)


def load_session(path: str | Path, settle: float | None = None) -> tuple[FrameBatch, list]:
    """A session folder's labelled frames (unused frames dropped) and the skipped lines.

    Works on the folder of a killed session: everything flushed before the kill counts.
    """
    session = read_session(path, settle)
    return session.batch, session.skipped


def prepare_folder(path: Path, resume: bool) -> SessionOnDisk | None:
    """Make (or, with ``resume``, read) a session folder; one-line errors for bad paths."""
    if resume:
        if not is_session_dir(path):
            raise SessionFolderError(
                f"{path} is not a session folder to continue (no {FRAMES} and {EVENTS})"
            )
        old = read_session(path)
        if not os.access(path, os.W_OK):
            raise OutputError(f"cannot write the session folder {path}: permission denied")
        return old
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(describe_os_error(path, exc)) from None
    if (path / FRAMES).exists():
        raise SessionFolderError(
            f"{path} already holds a session: choose another folder "
            f"(or continue it with --resume {path})"
        )
    if not os.access(path, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write the session folder {path}: permission denied")
    return None


def describe_os_error(path: Path, exc: OSError, reading: bool = False) -> str:
    """One line for a failed read or write in a session folder."""
    import errno

    what = exc.strerror or str(exc)
    if exc.errno in (errno.ENOSPC, errno.EFBIG, errno.EDQUOT):
        what = f"{what} (the disk is full or a file size limit was reached)"
    verb = "read" if reading else "write"
    where = Path(exc.filename) if exc.filename else path
    if not reading and exc.errno in (errno.ENOSPC, errno.EFBIG, errno.EDQUOT):
        return (f"cannot {verb} {where}: {what}; what was recorded is kept: "
                f"poseapp train {path}")
    return f"cannot {verb} {where}: {what}"


def open_frame_writer(path: Path, append: bool = False) -> Any:
    from poseapp.formats.jsonl import FrameWriter

    return FrameWriter(path, append=append)


def dataset_labels(grammar: Any, old: SessionOnDisk | None, batch: FrameBatch | None = None
                   ) -> tuple[str, ...]:
    """The class values of dataset.arff: the grammar's labels (and any already taught)."""
    labels = list(getattr(grammar, "labels", None) or ALL_LABELS)
    for source in (old.frames if old is not None else None, batch):
        if source is not None:
            labels += sorted({str(x) for x in source.labels if x is not None} - set(labels))
    return tuple(labels)
