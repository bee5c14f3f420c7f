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
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from poseapp import records
from poseapp.errors import PoseappError
from poseapp.events import ALL_LABELS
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
        self._file: TextIO = open(path, "w", encoding="utf-8")  # noqa: SIM115 - long-lived
        self._file.write(f"% poseapp teaching session dataset\n@relation {relation}\n\n")
        for name in feature_names("all"):
            self._file.write(f"@attribute {name} numeric\n")
        self._file.write("@attribute class {" + ",".join(labels) + "}\n\n@data\n")
        self._file.flush()
        self.rows = 0

    def write(self, frame: Frame, label: str) -> None:
        values = ",".join(f"{v:.5g}" for v in compute_frame_features("all", frame))
        self._file.write(f"{values},{label}\n")
        self.rows += 1

    def flush(self) -> None:
        self._file.flush()

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()


def rewrite_dataset(path: Path, batch: FrameBatch) -> None:
    """Replace the live-appended dataset with the final fusion of the whole session."""
    tmp = path.with_suffix(".arff.tmp")
    appender = ArffAppender(tmp, relation="poseapp-session")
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


def load_session(path: str | Path, settle: float | None = None) -> tuple[FrameBatch, list]:
    """A session folder's frames with the labels fused from its logged commands.

    Returns the labelled batch (unused frames dropped) and the reader's skipped lines.
    Works on the folder of a killed session: everything flushed before the kill counts.
    """
    from poseapp.formats.jsonl import read_batch
    from poseapp.learning.trainer import DEFAULT_SETTLE, fuse

    path = Path(path)
    if not is_session_dir(path):
        raise SessionFolderError(f"{path} is not a session folder (no {FRAMES} and {EVENTS})")
    batch, skipped = read_batch(path / FRAMES)
    log = read_events(path / EVENTS)
    commands = [rec.command() for rec in log.of(records.Command)]
    if settle is None:
        sessions = log.of(records.Session)
        settle = sessions[0].settle if sessions else None
    labels = fuse(batch, commands, settle=DEFAULT_SETTLE if settle is None else float(settle))
    drop_segments(batch.t, labels, log.of(records.SegmentDropped))
    batch.labels = labels
    return batch.select(np.array([label is not None for label in labels], dtype=bool)), skipped


def drop_segments(t: np.ndarray, labels: np.ndarray, dropped: list[records.SegmentDropped]) -> int:
    """Unlabel (None) the frames of each dropped segment, in place; returns how many."""
    n = 0
    for drop in dropped:
        hit = (t >= drop.start) & (t < drop.end) & (labels == drop.label)
        n += int(hit.sum())
        labels[hit] = None
    return n
