"""Columnar frame archives: Parquet (through pyarrow, the optional extra ``poseapp[parquet]``)
and compressed NumPy ``.npz`` (always available).

JSON Lines stays the live and session format (append-safe, one flushed line per frame); these
archives are for reading a long recording fast (an hour of 6 people, 650k frames, in about a
second instead of ~30 s of JSON parsing; see BENCHMARKS.md).

Parquet: one row per frame with the CSV export's Weka-style column names (``t``, ``user``,
``<joint>_pos_x`` ... ``<joint>_conf``, ``label``), zstd-compressed, so pandas, polars or
DuckDB read it as a plain table; the poseapp header is kept as JSON in the schema metadata
(key ``poseapp``). Joint values are float32 (the JSON Lines writer keeps 0.1 mm and 1e-5 of a
quaternion, well inside float32's precision); ``t`` is float64; a position-only frame has
NaN orientations. ``.npz``: the arrays ``t``, ``user``, ``pos`` (n, 15, 3), ``orient``
(n, 15, 4), ``conf`` (n, 15), label codes ``label`` (-1 = none) with their names ``labels``,
and the header as JSON in ``header``; loaded without pickle.

Readers stream fixed-size batches and skip (and report) rows the JSON Lines reader would
refuse: non-finite positions or confidences, confidences outside [0, 1], negative users.
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from poseapp.errors import InputError
from poseapp.formats.jsonl import FORMAT_NAME, FrameFileError, header_dict
from poseapp.skeleton import JOINTS, N_JOINTS, FrameBatch

#: Rows handed over per batch when streaming an archive.
BATCH_ROWS = 65_536
PARQUET_MAGIC = b"PAR1"
NPZ_MAGIC = b"PK\x03\x04"
_META_KEY = b"poseapp"
_PER_JOINT = ("pos_x", "pos_y", "pos_z", "orient_x", "orient_y", "orient_z", "orient_w", "conf")


class ParquetUnavailable(InputError):
    """pyarrow is not installed: Parquet archives need the ``poseapp[parquet]`` extra."""


def archive_kind(path: str | Path) -> str | None:
    """``"parquet"`` or ``"npz"`` from the file's magic bytes (then its name), else None."""
    path = Path(path)
    try:
        with open(path, "rb") as probe:
            magic = probe.read(4)
    except OSError:
        magic = b""
    if magic == PARQUET_MAGIC:
        return "parquet"
    if magic == NPZ_MAGIC:
        return "npz"
    name = path.name.lower()
    if name.endswith(".parquet"):
        return "parquet"
    if name.endswith(".npz"):
        return "npz"
    return None


def _pyarrow() -> tuple[Any, Any]:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ParquetUnavailable(
            "Parquet needs pyarrow: pip install 'poseapp[parquet]' (or use .npz)"
        ) from None
    return pa, pq


def _columns() -> list[str]:
    return [f"{j}_{s}" for j in JOINTS for s in _PER_JOINT]


def _joint_block(batch: FrameBatch) -> np.ndarray:
    """(n, 15, 8) float32: pos, orient, conf per joint, in column order."""
    return np.concatenate(
        [batch.pos, batch.orient, batch.conf[:, :, None]], axis=2, dtype=np.float32
    )


def _split_block(block: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    block = block.astype(np.float64, copy=False)
    return block[:, :, 0:3], block[:, :, 3:7], block[:, :, 7]


def _batches_of(frames: FrameBatch | Iterable[FrameBatch]) -> Iterator[FrameBatch]:
    if isinstance(frames, FrameBatch):
        yield frames
    else:
        yield from frames


# -- validation shared by both readers -----------------------------------------------------


def _valid_rows(
    batch: FrameBatch, first_row: int, skipped: list[tuple[int, str]],
    bad_label: np.ndarray | None = None,
) -> FrameBatch:
    """The batch without rows the JSON Lines reader would refuse (``poseapp.formats.checks``),
    quaternions normalised as it does; reasons go to ``skipped`` as ``(row from 1, reason)``.
    ``bad_label``: per row, why its label is refused (None: fine), or None when none is.

    A cheap vectorised screen (one min/max per row and field: NaN fails every comparison)
    finds the suspicious rows; only those go through the readers' full checks for a reason.
    """
    from poseapp.formats import checks

    n = len(batch)
    if n == 0:
        return batch
    with np.errstate(invalid="ignore"):
        squares = np.einsum("ijk,ijk->ij", batch.orient, batch.orient)  # NaN: position-only
        oriented = ~np.isnan(squares).all(axis=1)
        lo, hi = squares.min(axis=1), squares.max(axis=1)
        ok = (
            (np.abs(batch.t) <= checks.MAX_ABS_TIME)
            & (batch.user >= 0) & (batch.user <= checks.MAX_USER)
            & (np.abs(batch.pos).max(axis=(1, 2)) <= checks.MAX_ABS_POSITION)
            & (batch.conf.min(axis=1) >= 0.0) & (batch.conf.max(axis=1) <= 1.0)
            & (~oriented | ((lo >= checks.MIN_QUAT_NORM**2) & (hi <= checks.MAX_QUAT_NORM**2)))
        )
    if bad_label is not None:
        ok &= np.equal(bad_label, None)
    if not ok.all():
        rows = np.flatnonzero(~ok)
        sub = batch.select(rows)
        problems = checks.frame_problems(
            sub.t, sub.user, sub.pos, sub.orient, sub.conf, oriented=oriented[rows]
        )
        for row, problem in zip(rows.tolist(), problems, strict=True):
            reason = problem or (bad_label[row] if bad_label is not None else None)
            if reason is None:
                ok[row] = True  # the screen was stricter than the checks
            else:
                skipped.append((first_row + row, reason))
        skipped.sort()
        batch = batch.select(ok)
        squares = squares[ok]
    with np.errstate(invalid="ignore"):
        off = np.abs(np.sqrt(squares) - 1.0) > checks.QUAT_NORM_TOLERANCE
    if off.any():
        checks.normalize_quats(batch.orient)
    return batch


# -- Parquet ---------------------------------------------------------------------------------


def write_parquet(
    path: str | Path,
    frames: FrameBatch | Iterable[FrameBatch],
    meta: dict[str, Any] | None = None,
    compression: str = "zstd",
) -> int:
    """Write frames (a batch or an iterable of batches) as one Parquet file; returns the rows."""
    pa, pq = _pyarrow()
    names = _columns()
    header = json.dumps(header_dict(meta), separators=(",", ":")).encode("utf-8")
    fields = [pa.field("t", pa.float64()), pa.field("user", pa.int32())]
    fields += [pa.field(name, pa.float32()) for name in names]
    fields.append(pa.field("label", pa.dictionary(pa.int32(), pa.string())))
    schema = pa.schema(fields, metadata={_META_KEY: header})
    rows = 0
    # Dictionary encoding only for the label; byte-stream-split floats compress ~15 % smaller
    # and decode ~2x faster than the default (measured in bench/frames_io.py's first run).
    with pq.ParquetWriter(
        str(path), schema, compression=compression, use_dictionary=["label"],
        use_byte_stream_split=names,
    ) as writer:
        for batch in _batches_of(frames):
            if not len(batch):
                continue
            block = _joint_block(batch).reshape(len(batch), -1)
            arrays = [pa.array(batch.t, pa.float64()), pa.array(batch.user, pa.int32())]
            arrays += [pa.array(block[:, k]) for k in range(block.shape[1])]
            labels = pa.array(batch.labels.tolist(), pa.string()).dictionary_encode()
            arrays.append(labels.cast(pa.dictionary(pa.int32(), pa.string())))
            writer.write_table(pa.Table.from_arrays(arrays, schema=schema))
            rows += len(batch)
    return rows


def _decode_labels(names: list[Any], codes: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Labels from dictionary ``names`` and ``codes`` (-1: none): the (n,) object array and,
    when the label alphabet refuses some names, the (n,) reasons (None for a good row)."""
    from poseapp.formats.checks import label_or_reason

    table = np.empty(len(names) + 1, dtype=object)
    reasons = np.empty(len(names) + 1, dtype=object)
    for i, name in enumerate(names):
        table[i], reasons[i] = label_or_reason(name)
    table[-1] = reasons[-1] = None  # code -1: no label
    if all(reason is None for reason in reasons):
        return table[codes], None
    return table[codes], reasons[codes]


class ParquetReader:
    """Stream a Parquet frame archive as FrameBatch chunks (``skipped``: bad rows)."""

    def __init__(self, path: str | Path, batch_rows: int = BATCH_ROWS) -> None:
        _, pq = _pyarrow()
        self.path = Path(path)
        self.batch_rows = batch_rows
        self.skipped: list[tuple[int, str]] = []
        try:
            self._file = pq.ParquetFile(str(self.path))
        except FileNotFoundError:
            raise FrameFileError(f"{self.path}: no such file") from None
        except Exception as exc:  # pyarrow raises ArrowInvalid / OSError for non-Parquet bytes
            raise FrameFileError(f"{self.path}: not a readable Parquet file ({exc})") from None
        meta = self._file.schema_arrow.metadata or {}
        self.header = _archive_header(meta.get(_META_KEY), self.path)
        columns = set(self._file.schema_arrow.names)
        missing = [c for c in ("t", "user", *_columns()) if c not in columns]
        if missing:
            raise FrameFileError(
                f"{self.path}: Parquet file lacks the frame column(s) {', '.join(missing[:4])}"
            )
        self._has_label = "label" in columns
        self.rows = self._file.metadata.num_rows

    def _batch(self, table: Any) -> tuple[FrameBatch, np.ndarray | None]:
        """Columns (a pyarrow Table or RecordBatch) -> FrameBatch of float64 arrays."""
        pa, _ = _pyarrow()
        n = table.num_rows
        # (15, 8, n) float32 from contiguous column copies, then one transposing conversion
        # per field: 5-10x faster than filling float64 arrays column by column (strided).
        cols = np.stack([_numpy(table.column(name)) for name in _columns()])
        cols = cols.reshape(N_JOINTS, len(_PER_JOINT), n)
        pos = np.ascontiguousarray(cols[:, 0:3, :].transpose(2, 0, 1), dtype=np.float64)
        orient = np.ascontiguousarray(cols[:, 3:7, :].transpose(2, 0, 1), dtype=np.float64)
        conf = np.ascontiguousarray(cols[:, 7, :].T, dtype=np.float64)
        labels, bad = np.full(n, None, dtype=object), None
        if self._has_label:
            column = table.column("label")
            if isinstance(column, pa.ChunkedArray):
                column = column.combine_chunks()
            if not pa.types.is_dictionary(column.type):
                column = column.cast(pa.string()).dictionary_encode()
            codes = column.indices.fill_null(-1).to_numpy(zero_copy_only=False)
            labels, bad = _decode_labels(column.dictionary.to_pylist(), codes.astype(np.int64))
        batch = FrameBatch(
            t=_numpy(table.column("t")).astype(np.float64, copy=False),
            user=_numpy(table.column("user")).astype(np.int64),
            pos=pos, orient=orient, conf=conf, labels=labels,
        )
        return batch, bad

    def batches(self) -> Iterator[FrameBatch]:
        self.skipped = []
        first = 1
        for record in self._file.iter_batches(batch_size=self.batch_rows):
            batch, bad = self._batch(record)
            n = len(batch)
            batch = _valid_rows(batch, first, self.skipped, bad)
            first += n
            if len(batch):
                yield batch

    def read_all(self) -> FrameBatch:
        """Every frame as one batch (streamed into arrays of the final size: no concatenation)."""
        return _gather(self.batches(), self.rows)

    def __iter__(self):
        for batch in self.batches():
            yield from batch


def _numpy(column: Any) -> np.ndarray:
    """A pyarrow (chunked) array as numpy (nulls as NaN)."""
    return column.to_numpy() if hasattr(column, "chunks") else column.to_numpy(
        zero_copy_only=False)


# -- npz -------------------------------------------------------------------------------------


def write_npz(
    path: str | Path, frames: FrameBatch | Iterable[FrameBatch], meta: dict[str, Any] | None = None
) -> int:
    """Write frames as one compressed ``.npz`` (loaded without pickle); returns the rows."""
    batch = frames if isinstance(frames, FrameBatch) else FrameBatch.concat(list(frames))
    names = sorted({label for label in batch.labels if label is not None})
    index = {name: i for i, name in enumerate(names)}
    codes = np.array([-1 if lab is None else index[lab] for lab in batch.labels], dtype=np.int32)
    with open(path, "wb") as out:
        np.savez_compressed(
            out,
            t=batch.t.astype(np.float64),
            user=batch.user.astype(np.int32),
            pos=batch.pos.astype(np.float32),
            orient=batch.orient.astype(np.float32),
            conf=batch.conf.astype(np.float32),
            label=codes,
            labels=np.array(names, dtype=str),
            header=np.array(json.dumps(header_dict(meta))),
        )
    return len(batch)


class NpzReader:
    """Read a ``.npz`` frame archive (streamed in batches; ``skipped``: bad rows)."""

    _KEYS = ("t", "user", "pos", "orient", "conf", "label", "labels", "header")

    def __init__(self, path: str | Path, batch_rows: int = BATCH_ROWS) -> None:
        self.path = Path(path)
        self.batch_rows = batch_rows
        self.skipped: list[tuple[int, str]] = []
        self._arrays = self._load()
        self.header = _archive_header(str(self._arrays["header"]).encode("utf-8"), self.path)
        self.rows = len(self._arrays["t"])

    def _load(self) -> dict[str, np.ndarray]:
        try:
            with np.load(self.path, allow_pickle=False) as data:
                missing = [k for k in self._KEYS if k not in data.files]
                if missing:
                    raise FrameFileError(
                        f"{self.path}: .npz lacks the frame array(s) {', '.join(missing)}"
                    )
                arrays = {k: data[k] for k in self._KEYS}
        except FileNotFoundError:
            raise FrameFileError(f"{self.path}: no such file") from None
        except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
            raise FrameFileError(f"{self.path}: not a readable .npz frame archive ({exc})") from None
        n = len(arrays["t"])
        shapes = {"user": (n,), "pos": (n, N_JOINTS, 3), "orient": (n, N_JOINTS, 4),
                  "conf": (n, N_JOINTS), "label": (n,)}
        for key, shape in shapes.items():
            if arrays[key].shape != shape:
                raise FrameFileError(
                    f"{self.path}: .npz array {key!r} has shape {arrays[key].shape}, expected {shape}"
                )
        return arrays

    def _slice(self, s: slice) -> tuple[FrameBatch, np.ndarray | None]:
        a = self._arrays
        codes = a["label"][s].astype(np.int64)
        if len(codes) and (codes.max() >= len(a["labels"]) or codes.min() < -1):
            raise FrameFileError(f"{self.path}: .npz label codes out of range")
        labels, bad = _decode_labels(a["labels"].tolist(), codes)
        batch = FrameBatch(
            t=a["t"][s].astype(np.float64),
            user=a["user"][s].astype(np.int64),
            pos=a["pos"][s].astype(np.float64),
            orient=a["orient"][s].astype(np.float64),
            conf=a["conf"][s].astype(np.float64),
            labels=labels,
        )
        return batch, bad

    def batches(self) -> Iterator[FrameBatch]:
        self.skipped = []
        for start in range(0, self.rows, self.batch_rows):
            batch, bad = self._slice(slice(start, start + self.batch_rows))
            batch = _valid_rows(batch, start + 1, self.skipped, bad)
            if len(batch):
                yield batch

    def read_all(self) -> FrameBatch:
        """Every frame as one batch (streamed into arrays of the final size: no concatenation)."""
        return _gather(self.batches(), self.rows)

    def __iter__(self):
        for batch in self.batches():
            yield from batch


def _gather(batches: Iterable[FrameBatch], rows: int) -> FrameBatch:
    """Concatenate streamed batches into arrays allocated once for ``rows`` frames.

    Converting and validating 65k rows at a time and copying them into place costs half
    the CPU of converting the whole archive at once (measured on 648k frames: the whole-file
    temporaries, ~1.5 GB, are page-faulted in fresh)."""
    out = FrameBatch(
        t=np.empty(rows), user=np.empty(rows, dtype=np.int64), pos=np.empty((rows, N_JOINTS, 3)),
        orient=np.empty((rows, N_JOINTS, 4)), conf=np.empty((rows, N_JOINTS)),
        labels=np.empty(rows, dtype=object),
    )
    filled = 0
    for batch in batches:
        end = filled + len(batch)
        for name in ("t", "user", "pos", "orient", "conf", "labels"):
            getattr(out, name)[filled:end] = getattr(batch, name)
        filled = end
    return out if filled == rows else out.select(slice(0, filled))


def _archive_header(raw: bytes | None, path: Path) -> dict[str, Any]:
    if raw is None:
        return header_dict({"note": "archive without a poseapp header"})
    try:
        header = json.loads(raw)
    except ValueError:
        raise FrameFileError(f"{path}: the archive's poseapp header is not JSON") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT_NAME:
        raise FrameFileError(f"{path}: the archive's header is not a poseapp-frames header")
    if header.get("joints") not in (None, list(JOINTS)):
        raise FrameFileError(f"{path}: the archive's joints do not match poseapp's 15 joints")
    return header


def open_archive(path: str | Path) -> ParquetReader | NpzReader:
    """A streaming reader for a Parquet or .npz archive (``FrameFileError`` if neither)."""
    kind = archive_kind(path)
    if kind == "parquet":
        return ParquetReader(path)
    if kind == "npz":
        return NpzReader(path)
    raise FrameFileError(f"{path}: not a Parquet or .npz frame archive")


def write_archive(
    path: str | Path, frames: FrameBatch | Iterable[FrameBatch], meta: dict[str, Any] | None = None
) -> int:
    """Write ``path`` as Parquet or .npz by its suffix; returns the rows written."""
    name = Path(path).name.lower()
    if name.endswith(".parquet"):
        return write_parquet(path, frames, meta)
    if name.endswith(".npz"):
        return write_npz(path, frames, meta)
    raise ValueError(f"not a columnar archive name (.parquet or .npz): {path}")


__all__ = [
    "NpzReader",
    "ParquetReader",
    "ParquetUnavailable",
    "archive_kind",
    "open_archive",
    "write_archive",
    "write_npz",
    "write_parquet",
]
