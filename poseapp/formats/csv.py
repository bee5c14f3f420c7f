"""CSV export of frames, with Weka-style column names, and reading it back.

Columns: ``t``, ``user``, then per joint (in JOINTS order) ``<joint>_pos_x``, ``_pos_y``,
``_pos_z``, ``_orient_x``, ``_orient_y``, ``_orient_z``, ``_orient_w``, ``_conf``, then ``label``
(empty for an unlabelled frame). Values are rounded as in the JSON Lines format, so
JSONL -> CSV -> JSONL is lossless. A ``.gz`` suffix compresses. A position-only frame (no
orientations) has ``?`` in its 60 orientation columns (Weka's missing value); ``?`` is
accepted nowhere else.
A label cell that a spreadsheet would read as a formula (leading ``=``, ``+``, ``-``,
``@``, tab, CR) is written with a leading ``'`` (OWASP CSV injection), removed on reading.
"""

from __future__ import annotations

import csv
import gzip
import io
import zlib
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO

import numpy as np

from poseapp.formats.checks import frame_problems, label_or_reason, normalize_quats
from poseapp.formats.jsonl import (
    CONF_DECIMALS,
    POS_DECIMALS,
    QUAT_DECIMALS,
    T_DECIMALS,
    FrameFileError,
)
from poseapp.skeleton import JOINTS, N_JOINTS, FrameBatch
from poseapp.text import check_label, csv_cell, csv_uncell, safe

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
            labels = ["" if label is None else csv_cell(check_label(label, str(path)))
                      for label in part.labels.tolist()]
            writer.writerows(
                [t, u, *v, label] for t, u, v, label in zip(ts, users, values, labels, strict=True)
            )
            rows += len(part)
    return rows


#: Longest CSV line read (a row is about 1.3 KB); a longer one refuses the file unread.
MAX_LINE_CHARS = 1 << 16


def _bounded_lines(stream: IO[str], path: Path) -> Iterator[str]:
    """The stream's lines, refusing (without reading it whole) a line over the limit."""
    number = 0
    while True:
        line = stream.readline(MAX_LINE_CHARS + 1)
        if not line:
            return
        number += 1
        if len(line) > MAX_LINE_CHARS and not line.endswith("\n"):
            raise FrameFileError(
                f"{path}: line {number} is longer than {MAX_LINE_CHARS} characters: "
                "not a poseapp frame CSV"
            )
        yield line


def read_csv(path: str | Path) -> FrameBatch:
    """Read a file written by ``write_csv``; ``FrameFileError`` names the first bad row.

    Every value is checked as the frame reader checks it (``formats.checks``): finite,
    plausible times and positions, confidences in [0, 1], non-zero quaternions, labels in
    the label alphabet, time never going backwards for a user.
    """
    path = Path(path)
    expected = column_names()
    numbers: list[list[str]] = []
    labels: list[str | None] = []
    line = 1
    try:
        with _open_text(path, "r") as stream:
            reader = csv.reader(_bounded_lines(stream, path))
            header = next(reader, None)
            if header != expected:
                raise FrameFileError(
                    f"{path}: line 1 is not a poseapp frame CSV header "
                    f"(expected {len(expected)} columns t, user, head_pos_x, ..., label)"
                )
            for row in reader:
                line = reader.line_num
                if len(row) != len(expected):
                    raise FrameFileError(
                        f"{path}: line {line} has {len(row)} columns, expected {len(expected)}"
                    )
                label, problem = label_or_reason(csv_uncell(row[-1]) or None)
                if problem is not None:
                    raise FrameFileError(f"{path}: line {line}: {problem}")
                numbers.append(row[:-1])
                labels.append(label)
    except csv.Error as exc:
        raise FrameFileError(f"{path}: line {line + 1} is not valid CSV ({safe(exc)})") from None
    except (OSError, UnicodeDecodeError, EOFError, zlib.error) as exc:
        raise FrameFileError(f"{path}: cannot read ({safe(exc)})") from None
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
    joints = table[:, 2:].reshape(len(table), N_JOINTS, len(_PER_JOINT))
    t, users = table[:, 0].copy(), table[:, 1]
    pos, orient, conf = (joints[:, :, 0:3].copy(), joints[:, :, 3:7].copy(),
                         joints[:, :, 7].copy())
    oriented = ~orient_missing.any(axis=1)
    for i, problem in enumerate(frame_problems(t, users, pos, orient, conf, oriented)):
        if problem is not None:
            raise FrameFileError(f"{path}: line {i + 2}: {problem}")
    user_ids = users.astype(np.int64)
    last: dict[int, float] = {}
    for i, (u, time) in enumerate(zip(user_ids.tolist(), t.tolist(), strict=True)):
        if u in last and time < last[u]:
            raise FrameFileError(
                f"{path}: line {i + 2}: time goes backwards for user {u} ({time} < {last[u]})"
            )
        last[u] = time
    normalize_quats(orient)
    label_arr = np.empty(len(labels), dtype=object)
    label_arr[:] = labels
    return FrameBatch(t=t, user=user_ids, pos=pos, orient=orient, conf=conf, labels=label_arr)


__all__ = ["column_names", "read_csv", "write_csv"]
