"""Frame file writer: rounded values, one flushed line per frame."""

from __future__ import annotations

import gzip
import json
from collections.abc import Iterable
from pathlib import Path
from typing import IO, Any

import numpy as np

from poseapp.errors import InputError
from poseapp.formats.checks import frame_problems, label_or_reason
from poseapp.formats.jsonl.header import (
    _SHAPES,
    CONF_DECIMALS,
    POS_DECIMALS,
    QUAT_DECIMALS,
    T_DECIMALS,
    header_dict,
)
from poseapp.skeleton import N_JOINTS, Frame, FrameBatch
from poseapp.text import safe


def _clean(values: np.ndarray, decimals: int) -> Any:
    """Rounded values as (nested) lists; ``+ 0.0`` turns -0.0 into 0.0."""
    return (np.round(values, decimals) + 0.0).tolist()


def _line(t: float, user: int, pos: Any, orient: Any, conf: Any, label: str | None) -> bytes:
    obj: dict[str, Any] = {"t": t, "user": user, "pos": pos}
    if orient is not None:
        obj["orient"] = orient
    obj["conf"] = conf
    if label is not None:
        obj["label"] = label
    return (json.dumps(obj, separators=(",", ":"), ensure_ascii=False) + "\n").encode("utf-8")


def frame_line(frame: Frame) -> bytes:
    """The compact JSON line (with newline) the writer stores for ``frame``."""
    return _line(
        round(float(frame.t), T_DECIMALS) + 0.0,
        int(frame.user),
        _clean(np.asarray(frame.pos), POS_DECIMALS),
        None if _no_orient(frame.orient) else _clean(np.asarray(frame.orient), QUAT_DECIMALS),
        _clean(np.asarray(frame.conf), CONF_DECIMALS),
        frame.label,
    )


def stored_frame(frame: Frame) -> Frame:
    """``frame`` exactly as the reader gives it back once the writer stored it: values
    rounded as written, float64, quaternions normalised as the reader normalises them.

    A session keeps these in memory, so training on them equals training on a re-read of
    its frames.jsonl (``poseapp train SESSION_DIR``) without reading the file again.
    """
    from poseapp.formats.checks import normalize_quats

    orient = None
    if not _no_orient(frame.orient):
        orient = np.round(np.asarray(frame.orient, dtype=np.float64), QUAT_DECIMALS) + 0.0
        normalize_quats(orient)
    return Frame(
        t=round(float(frame.t), T_DECIMALS) + 0.0,
        user=int(frame.user),
        pos=np.round(np.asarray(frame.pos, dtype=np.float64), POS_DECIMALS) + 0.0,
        orient=orient,
        conf=np.round(np.asarray(frame.conf, dtype=np.float64), CONF_DECIMALS) + 0.0,
        label=frame.label,
    )


def _no_orient(orient: Any) -> bool:
    """True for a position-only frame's orientation (None or all NaN)."""
    return orient is None or bool(np.isnan(np.asarray(orient, dtype=np.float64)).all())


def _check_arrays(
    pos: np.ndarray, orient: np.ndarray, conf: np.ndarray, t: np.ndarray, user: np.ndarray,
    labels: Iterable[Any],
) -> None:
    """Raise ``InputError`` for values the reader would refuse (leading axis: frames). A frame
    whose orientation block is all NaN is a position-only frame, written without "orient"."""
    for name, arr in (("pos", pos), ("orient", orient), ("conf", conf)):
        if arr.shape[1:] != _SHAPES[name]:
            raise InputError(f"frame {name} has shape {arr.shape[1:]}, expected {_SHAPES[name]}")
    oriented = ~np.isnan(orient).all(axis=(1, 2))
    for i, problem in enumerate(frame_problems(t, user, pos, orient, conf, oriented)):
        if problem is not None:
            raise InputError(f"frame {i} cannot be written: {problem}")
    for label in labels:
        problem = label_or_reason(label)[1]
        if problem is not None:
            raise InputError(f"frame cannot be written: {problem}")
        if label is not None and label_or_reason(label)[0] != label:
            raise InputError(f"frame label {safe(label)!r} is not normalised (upper case, no spaces)")


class FrameWriter:
    """Write a frame file; ``.gz`` suffix means gzip. Use as a context manager.

    Every ``write`` ends with a flush (for gzip a sync flush), so a killed process leaves a
    file whose complete lines are all readable. Frames the reader would refuse (wrong shapes,
    NaN, zero quaternions, confidence outside [0, 1], time going backwards for a user) raise
    ``ValueError`` instead of being written.
    """

    def __init__(
        self, path: str | Path, meta: dict[str, Any] | None = None, append: bool = False
    ) -> None:
        self.path = Path(path)
        self.count = 0
        self._last_t: dict[int, float] = {}
        if append:  # continue a plain file that already has its header (a resumed session)
            self._raw = self._stream = open(self.path, "ab")  # noqa: SIM115
            return
        self._raw: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._stream: IO[bytes]
        if self.path.suffix == ".gz":
            self._stream = gzip.GzipFile(  # type: ignore[assignment]
                filename="", fileobj=self._raw, mode="wb", mtime=0, compresslevel=6
            )
        else:
            self._stream = self._raw
        header = header_dict(meta)
        self._stream.write((json.dumps(header, separators=(",", ":")) + "\n").encode("utf-8"))
        self.flush()

    def flush(self) -> None:
        self._stream.flush()
        if self._stream is not self._raw:
            self._raw.flush()

    def _check_time(self, user: int, t: float) -> None:
        previous = self._last_t.get(user)
        if previous is not None and t < previous:
            raise ValueError(f"time goes backwards for user {user}: {t} < {previous}")
        self._last_t[user] = t

    def write(self, frame: Frame, flush: bool = True) -> None:
        """Append one frame line and flush it to disk."""
        pos, conf = (np.asarray(a, dtype=np.float64) for a in (frame.pos, frame.conf))
        orient = (np.full((N_JOINTS, 4), np.nan) if frame.orient is None
                  else np.asarray(frame.orient, dtype=np.float64))
        _check_arrays(
            pos[None], orient[None], conf[None], np.array([frame.t], dtype=np.float64),
            np.array([int(frame.user)]), [frame.label],
        )
        line = frame_line(frame)
        self._check_time(int(frame.user), round(float(frame.t), T_DECIMALS) + 0.0)
        self._stream.write(line)
        self.count += 1
        if flush:
            self.flush()

    def write_batch(self, batch: FrameBatch | Iterable[Frame]) -> None:
        """Append many frames (rounded together: fast); flushed once at the end."""
        if not isinstance(batch, FrameBatch):
            batch = FrameBatch.from_frames(batch)
        if not len(batch):
            return
        _check_arrays(
            batch.pos, batch.orient, batch.conf, np.asarray(batch.t, dtype=np.float64),
            np.asarray(batch.user), set(batch.labels.tolist()),
        )
        ts = _clean(batch.t, T_DECIMALS)
        users = batch.user.tolist()
        for user, t in zip(users, ts, strict=True):
            self._check_time(user, t)
        orients = _clean(batch.orient, QUAT_DECIMALS)
        has_orient = batch.has_orient
        if not has_orient.all():
            orients = [o if h else None for o, h in zip(orients, has_orient.tolist(), strict=True)]
        lines = map(
            _line, ts, users, _clean(batch.pos, POS_DECIMALS), orients,
            _clean(batch.conf, CONF_DECIMALS), batch.labels.tolist(),
        )
        for line in lines:
            self._stream.write(line)
            self.count += 1
        self.flush()

    def close(self) -> None:
        if self._raw.closed:
            return
        try:
            if self._stream is not self._raw:
                self._stream.close()
        finally:
            self._raw.close()

    def __enter__(self) -> FrameWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_frames(
    path: str | Path, frames: FrameBatch | Iterable[Frame], meta: dict[str, Any] | None = None
) -> int:
    """Write a whole file; returns the number of frames written."""
    with FrameWriter(path, meta=meta) as writer:
        writer.write_batch(frames)
        return writer.count


