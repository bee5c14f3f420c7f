"""CSV export of frames, with Weka-style column names, and reading it back.

Columns: ``t``, ``user``, then per joint (in JOINTS order) ``<joint>_pos_x``, ``_pos_y``,
``_pos_z``, ``_orient_x``, ``_orient_y``, ``_orient_z``, ``_orient_w``, ``_conf``, then ``label``
(empty for an unlabelled frame). Values are rounded as in the JSON Lines format, so
JSONL -> CSV -> JSONL is lossless. A ``.gz`` suffix compresses. A position-only frame (no
orientations) has ``?`` in its 60 orientation columns (Weka's missing value); ``?`` is
accepted nowhere else.
"""

from __future__ import annotations

import csv
import gzip
import io
from collections.abc import Iterable
from pathlib import Path
from typing import IO

import numpy as np

from poseapp.formats.jsonl import (
    CONF_DECIMALS,
    POS_DECIMALS,
    QUAT_DECIMALS,
    T_DECIMALS,
    FrameFileError,
)
from poseapp.skeleton import JOINTS, N_JOINTS, FrameBatch

_PER_JOINT = ("pos_x", "pos_y", "pos_z", "orient_x", "orient_y", "orient_z", "orient_w", "conf")
_N_VALUES = N_JOINTS * len(_PER_JOINT)


def column_names() -> list[str]:
    """``["t", "user", "head_pos_x", ..., "right_foot_conf", "label"]`` (123 names)."""
    return ["t", "user", *(f"{j}_{s}" for j in JOINTS for s in _PER_JOINT), "label"]


def _orient_columns() -> np.ndarray:
    """Indices of the orientation columns within a row without its label."""
    per = len(_PER_JOINT)
    return np.array([2 + j * per + k for j in range(N_JOINTS) for k in range(3, 7)])


def _open_text(path: Path, mode: str) -> IO[str]:
    if path.suffix == ".gz":
        return io.TextIOWrapper(gzip.open(path, mode + "b"), encoding="utf-8", newline="")
    return open(path, mode, encoding="utf-8", newline="")  # noqa: SIM115 - caller closes


def _joint_values(batch: FrameBatch) -> np.ndarray:
    """(n, 15*8) rounded values in column order."""
    values = np.concatenate(
        [
            np.round(batch.pos, POS_DECIMALS),
            np.round(batch.orient, QUAT_DECIMALS),
            np.round(batch.conf, CONF_DECIMALS)[:, :, None],
        ],
        axis=2,
    )
    return values.reshape(len(batch), _N_VALUES) + 0.0


def write_csv(path: str | Path, batch: FrameBatch | Iterable[FrameBatch]) -> int:
    """Write frames (one batch, or an iterable of batches for streaming); returns the row count."""
    path = Path(path)
    batches = [batch] if isinstance(batch, FrameBatch) else batch
    rows = 0
    with _open_text(path, "w") as stream:
        # RFC 4180 line ends: a label holding "\r" or "\n" is then quoted and reads back.
        writer = csv.writer(stream, lineterminator="\r\n")
        writer.writerow(column_names())
        for part in batches:
            ts = (np.round(part.t, T_DECIMALS) + 0.0).tolist()
            users = part.user.tolist()
            values = _joint_values(part).tolist()
            if not part.has_orient.all():
                values = [["?" if v != v else v for v in row] for row in values]
            labels = ["" if label is None else label for label in part.labels.tolist()]
            writer.writerows(
                [t, u, *v, label] for t, u, v, label in zip(ts, users, values, labels, strict=True)
            )
            rows += len(part)
    return rows


def read_csv(path: str | Path) -> FrameBatch:
    """Read a file written by ``write_csv``; ``FrameFileError`` names the first bad row."""
    path = Path(path)
    expected = column_names()
    try:
        with _open_text(path, "r") as stream:
            reader = csv.reader(stream)
            header = next(reader, None)
            if header != expected:
                raise FrameFileError(
                    f"{path}: line 1 is not a poseapp frame CSV header "
                    f"(expected {len(expected)} columns t, user, head_pos_x, ..., label)"
                )
            numbers: list[list[str]] = []
            labels: list[str | None] = []
            for row in reader:
                line = reader.line_num
                if len(row) != len(expected):
                    raise FrameFileError(
                        f"{path}: line {line} has {len(row)} columns, expected {len(expected)}"
                    )
                numbers.append(row[:-1])
                labels.append(row[-1] or None)
    except (OSError, UnicodeDecodeError, EOFError) as exc:
        raise FrameFileError(f"{path}: cannot read ({exc})") from None
    if not numbers:
        return FrameBatch.empty()
    orient_cols = _orient_columns()
    missing = [[c == "?" for c in row] for row in numbers]
    for row, marks in zip(numbers, missing, strict=True):
        if any(marks):
            for k, mark in enumerate(marks):
                if mark:
                    row[k] = "nan"
    try:
        table = np.array(numbers, dtype=np.float64)
    except ValueError:
        for i, row in enumerate(numbers):
            try:
                np.array(row, dtype=np.float64)
            except ValueError:
                raise FrameFileError(f"{path}: line {i + 2} has a non-numeric value") from None
        raise
    mask = np.array(missing, dtype=bool)
    orient_missing = mask[:, orient_cols]
    partial = orient_missing.any(axis=1) & ~orient_missing.all(axis=1)
    elsewhere = mask.copy()
    elsewhere[:, orient_cols] = False
    if elsewhere.any() or partial.any():
        bad = int(np.flatnonzero(elsewhere.any(axis=1) | partial)[0])
        raise FrameFileError(f"{path}: line {bad + 2} has '?' outside a position-only frame's "
                             "orientation columns")
    if not np.isfinite(table[~mask]).all():
        bad = int(np.flatnonzero(~(np.isfinite(table) | mask).all(axis=1))[0])
        raise FrameFileError(f"{path}: line {bad + 2} has NaN or infinite values")
    users = table[:, 1]
    if (users != np.round(users)).any() or (users < 0).any():
        bad = int(np.flatnonzero((users != np.round(users)) | (users < 0))[0])
        raise FrameFileError(f"{path}: line {bad + 2} has a user that is not an integer >= 0")
    joints = table[:, 2:].reshape(len(table), N_JOINTS, len(_PER_JOINT))
    label_arr = np.empty(len(labels), dtype=object)
    label_arr[:] = labels
    return FrameBatch(
        t=table[:, 0].copy(),
        user=users.astype(np.int64),
        pos=joints[:, :, 0:3].copy(),
        orient=joints[:, :, 3:7].copy(),
        conf=joints[:, :, 7].copy(),
        labels=label_arr,
    )


__all__ = ["column_names", "read_csv", "write_csv"]
