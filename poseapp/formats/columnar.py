"""Columnar frame archives: Parquet (through pyarrow, the optional extra ``poseapp[parquet]``)
and NumPy ``.npz`` (always available).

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
and the header as JSON in ``header``; loaded without pickle. Written uncompressed (zip
"stored"), so the arrays are memory-mapped, not inflated; zlib-compressed files of earlier
versions read the same, slower.

Readers stream fixed-size batches and skip (and report) rows the JSON Lines reader would
refuse: non-finite positions or confidences, confidences outside [0, 1], negative users.
"""

from __future__ import annotations

import json
import zipfile
import zlib
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from poseapp.errors import InputError
from poseapp.formats.jsonl import FORMAT_NAME, FrameFileError, header_dict
from poseapp.skeleton import JOINTS, N_JOINTS, FrameBatch
from poseapp.text import safe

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
    flat_pos = batch.pos.reshape(n, -1)  # max and min: no |pos| temporary (NaN fails both)
    with np.errstate(invalid="ignore"):
        squares = np.einsum("ijk,ijk->ij", batch.orient, batch.orient)  # NaN: position-only
        oriented = ~np.isnan(squares).all(axis=1)
        lo, hi = squares.min(axis=1), squares.max(axis=1)
        ok = (
            (np.abs(batch.t) <= checks.MAX_ABS_TIME)
            & (batch.user >= 0) & (batch.user <= checks.MAX_USER)
            & (flat_pos.max(axis=1) <= checks.MAX_ABS_POSITION)
            & (flat_pos.min(axis=1) >= -checks.MAX_ABS_POSITION)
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

#: Arrays read straight from the file (memory-mapped) when stored uncompressed.
_MAPPED = ("t", "user", "pos", "orient", "conf", "label")
#: Rows converted and checked at once by ``NpzReader.read_all``: small enough (~8 MB of
#: float64) that the checks find the converted rows still in the CPU cache.
_CACHED_ROWS = 8192
_KINDS = {"t": "f", "pos": "f", "orient": "f", "conf": "f", "user": "iu", "label": "iu"}


def write_npz(
    path: str | Path, frames: FrameBatch | Iterable[FrameBatch], meta: dict[str, Any] | None = None,
    compressed: bool = False,
) -> int:
    """Write frames as one ``.npz`` (loaded without pickle); returns the rows.

    One array per field, float32 joint values, uncompressed by default so that reading
    memory-maps the arrays instead of inflating them (an hour of 6 people reads in well under
    a second of CPU; zlib took 1.7 s of the 3.7-5.1 s). ``compressed=True`` writes the
    earlier zlib layout (about 40 % smaller, read the same way but slower).
    """
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("t", "user", "pos", "orient", "conf")}
    labels: list[np.ndarray] = []
    for batch in _batches_of(frames):  # float32 per batch: half the memory of a concat
        parts["t"].append(batch.t.astype(np.float64))
        parts["user"].append(batch.user.astype(np.int32))
        for name in ("pos", "orient", "conf"):
            parts[name].append(getattr(batch, name).astype(np.float32))
        labels.append(batch.labels)
    empty = FrameBatch.empty()
    arrays = {k: np.concatenate(v) if v else getattr(empty, k).astype(
        np.float64 if k == "t" else np.int32 if k == "user" else np.float32)
        for k, v in parts.items()}
    label_array = np.concatenate(labels) if labels else np.empty(0, dtype=object)
    names = sorted({label for label in label_array if label is not None})
    index = {name: i for i, name in enumerate(names)}
    codes = np.fromiter((-1 if lab is None else index[lab] for lab in label_array),
                        dtype=np.int32, count=len(label_array))
    save = np.savez_compressed if compressed else np.savez
    with open(path, "wb") as out:
        save(out, **arrays, label=codes, labels=np.array(names, dtype=str),
             header=np.array(json.dumps(header_dict(meta))))
    return len(codes)


def _mapped_member(buffer: Any, info: zipfile.ZipInfo) -> np.ndarray | None:
    """The array of an uncompressed .npz member as a read-only view of the mapped file
    (``buffer``), its CRC checked; None when it is not a plain stored array (then the
    member is read the ordinary way).

    Written here because ``np.load(mmap_mode=...)`` ignores the mode for .npz members; a
    stored member is the .npy bytes at an offset given by its zip local header.
    """
    if info.compress_type != zipfile.ZIP_STORED or info.flag_bits & 0x1:
        return None
    fixed = bytes(buffer[info.header_offset:info.header_offset + 30])
    if len(fixed) < 30 or fixed[:4] != b"PK\x03\x04":
        raise ValueError(f"member {info.filename} has no local header")
    name_len = int.from_bytes(fixed[26:28], "little")
    extra_len = int.from_bytes(fixed[28:30], "little")
    begin = info.header_offset + 30 + name_len + extra_len
    end = begin + info.file_size
    if end > len(buffer):
        raise ValueError(f"member {info.filename} runs past the end of the file")
    data = buffer[begin:end]
    if zlib.crc32(data) != info.CRC:
        raise ValueError(f"member {info.filename} is damaged (CRC mismatch)")
    import io

    probe = io.BytesIO(bytes(data[: min(len(data), 1 << 16)]))
    version = np.lib.format.read_magic(probe)
    if version == (1, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_1_0(probe)
    elif version == (2, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_2_0(probe)
    else:
        return None
    if fortran or dtype.hasobject:
        return None
    count = int(np.prod(shape, dtype=np.int64))
    offset = probe.tell()
    if offset + count * dtype.itemsize != len(data):
        raise ValueError(f"member {info.filename} has {len(data) - offset} data bytes, "
                         f"expected {count * dtype.itemsize}")
    return np.frombuffer(data, dtype=dtype, count=count, offset=offset).reshape(shape)


class NpzReader:
    """Read a ``.npz`` frame archive (streamed in batches; ``skipped``: bad rows).

    Uncompressed archives (what :func:`write_npz` writes) are memory-mapped, each array's
    CRC checked once; compressed ones (earlier poseapp versions) are inflated by ``np.load``.
    """

    _KEYS = ("t", "user", "pos", "orient", "conf", "label", "labels", "header")

    def __init__(self, path: str | Path, batch_rows: int = BATCH_ROWS) -> None:
        self.path = Path(path)
        self.batch_rows = batch_rows
        self.skipped: list[tuple[int, str]] = []
        self._arrays = self._load()
        self.header = _archive_header(str(self._arrays["header"]).encode("utf-8"), self.path)
        self.rows = len(self._arrays["t"])

    def _load(self) -> dict[str, np.ndarray]:
        import mmap

        try:
            arrays: dict[str, np.ndarray] = {}
            with open(self.path, "rb") as raw, zipfile.ZipFile(raw) as archive:
                members = {i.filename[:-4]: i for i in archive.infolist()
                           if i.filename.endswith(".npy")}
                missing = [k for k in self._KEYS if k not in members]
                if missing:
                    raise FrameFileError(
                        f"{self.path}: .npz lacks the frame array(s) {', '.join(missing)}"
                    )
                buffer = None
                if any(members[k].compress_type == zipfile.ZIP_STORED for k in _MAPPED):
                    buffer = memoryview(mmap.mmap(raw.fileno(), 0, access=mmap.ACCESS_READ))
                for key in self._KEYS:
                    array = (_mapped_member(buffer, members[key])
                             if buffer is not None and key in _MAPPED else None)
                    if array is None:
                        with archive.open(members[key]) as member:
                            array = np.lib.format.read_array(member, allow_pickle=False)
                    arrays[key] = array
        except FileNotFoundError:
            raise FrameFileError(f"{self.path}: no such file") from None
        except FrameFileError:
            raise
        except (OSError, ValueError, zipfile.BadZipFile, EOFError, TypeError, zlib.error,
                NotImplementedError, RuntimeError) as exc:  # zipfile: unknown method, encrypted
            reason = safe(" ".join(str(exc).split())[:200])
            raise FrameFileError(
                f"{self.path}: not a readable .npz frame archive ({reason})") from None
        n = len(arrays["t"]) if arrays["t"].ndim else -1
        shapes = {"t": (n,), "user": (n,), "pos": (n, N_JOINTS, 3), "orient": (n, N_JOINTS, 4),
                  "conf": (n, N_JOINTS), "label": (n,)}
        for key, shape in shapes.items():
            if arrays[key].shape != shape:
                raise FrameFileError(
                    f"{self.path}: .npz array {key!r} has shape {arrays[key].shape}, expected {shape}"
                )
            if arrays[key].dtype.kind not in _KINDS[key]:
                raise FrameFileError(
                    f"{self.path}: .npz array {key!r} has type {arrays[key].dtype}, expected "
                    f"{'floats' if _KINDS[key] == 'f' else 'integers'}"
                )
        if arrays["labels"].ndim != 1 or arrays["labels"].dtype.kind != "U":
            raise FrameFileError(f"{self.path}: .npz array 'labels' is not a list of names")
        if arrays["header"].ndim != 0 or arrays["header"].dtype.kind != "U":
            raise FrameFileError(f"{self.path}: .npz array 'header' is not one string")
        return arrays

    def _fill(self, out: FrameBatch, s: slice) -> np.ndarray | None:
        """Convert rows ``s`` into ``out`` (arrays of their length); returns the label
        reasons (see ``_decode_labels``)."""
        a = self._arrays
        codes = a["label"][s].astype(np.int64)
        if len(codes) and (codes.max() >= len(a["labels"]) or codes.min() < -1):
            raise FrameFileError(f"{self.path}: .npz label codes out of range")
        labels, bad = _decode_labels(a["labels"].tolist(), codes)
        out.labels[:] = labels
        for name in ("t", "user", "pos", "orient", "conf"):
            np.copyto(getattr(out, name), a[name][s], casting="unsafe")
        return bad

    def _slice(self, s: slice) -> tuple[FrameBatch, np.ndarray | None]:
        n = len(range(*s.indices(self.rows)))
        batch = _empty_batch(n)
        return batch, self._fill(batch, s)

    def batches(self) -> Iterator[FrameBatch]:
        self.skipped = []
        for start in range(0, self.rows, self.batch_rows):
            batch, bad = self._slice(slice(start, start + self.batch_rows))
            batch = _valid_rows(batch, start + 1, self.skipped, bad)
            if len(batch):
                yield batch

    def read_all(self) -> FrameBatch:
        """Every frame as one batch: each chunk is converted straight into its place in the
        final arrays and checked there (bad rows close up behind it)."""
        self.skipped = []
        out = _empty_batch(self.rows)
        filled = 0
        step = min(self.batch_rows, _CACHED_ROWS)
        for start in range(0, self.rows, step):
            s = slice(start, min(start + step, self.rows))
            view = out.select(s)
            bad = self._fill(view, s)
            kept = _valid_rows(view, start + 1, self.skipped, bad)
            if kept is not view or filled != start:
                _put(out, filled, kept)
            filled += len(kept)
        return out if filled == self.rows else out.select(slice(0, filled))

    def __iter__(self):
        for batch in self.batches():
            yield from batch


def _empty_batch(rows: int) -> FrameBatch:
    return FrameBatch(
        t=np.empty(rows), user=np.empty(rows, dtype=np.int64), pos=np.empty((rows, N_JOINTS, 3)),
        orient=np.empty((rows, N_JOINTS, 4)), conf=np.empty((rows, N_JOINTS)),
        labels=np.empty(rows, dtype=object),
    )


def _put(out: FrameBatch, at: int, batch: FrameBatch) -> None:
    end = at + len(batch)
    for name in ("t", "user", "pos", "orient", "conf", "labels"):
        getattr(out, name)[at:end] = getattr(batch, name)


def _gather(batches: Iterable[FrameBatch], rows: int) -> FrameBatch:
    """Concatenate streamed batches into arrays allocated once for ``rows`` frames.

    Converting and validating 65k rows at a time and copying them into place costs half
    the CPU of converting the whole archive at once (measured on 648k frames: the whole-file
    temporaries, ~1.5 GB, are page-faulted in fresh)."""
    out = _empty_batch(rows)
    filled = 0
    for batch in batches:
        _put(out, filled, batch)
        filled += len(batch)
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
