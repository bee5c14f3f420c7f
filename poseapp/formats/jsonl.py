"""The native frame file: JSON Lines, plain (``.jsonl``) or gzip-compressed (``.jsonl.gz``).

Line 1 is the header ``{"format": "poseapp-frames", "version": 1, "joints": [...], "units": "m"}``
(extra keys are kept in ``FrameReader.header``); every other line is one frame
``{"t": ..., "user": ..., "pos": [[x, y, z] x15], "orient": [[x, y, z, w] x15], "conf": [c x15]}``
with an optional ``"label"``. ``"orient"`` may be absent or null: a position-only frame (a camera,
most public Kinect datasets); it reads as an all-NaN orientation block (see ``poseapp.skeleton``)
and is written without ``"orient"``. The header may describe the sensor under ``"sensor"``:
``{"kind": "kinect-sdk", "gives_orientations": false, "height_m": 1.0}`` (each key optional;
``sensor_of(header)`` reads it).

Reading streams the file in chunks of lines (a 1 GB file is never loaded whole) and is
forgiving per line: a malformed frame line is skipped and recorded as ``(line number, reason)``
in ``.skipped`` (unknown extra keys are ignored); a truncated gzip stream (a killed writer) yields every complete line and
then records the truncation. A wrong or missing header refuses the whole file with
``FrameFileError``. Compression is detected from the file's magic bytes, not its name.

Writing rounds values (see the ``*_DECIMALS`` constants) and flushes after every frame, so a
killed process leaves every written line readable. A file written by ``FrameWriter`` reads back
without skipped lines, and writing what was read gives a byte-identical plain file.
"""

from __future__ import annotations

import gzip
import json
import math
import zlib
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

# orjson (a declared dependency) parses frame lines 1.3-1.6x faster than json (CPU, measured
# side by side in bench/frames_io.py --archives); the stdlib still decides on lines orjson
# refuses (it accepts NaN/Infinity, refused later with a reason).
from orjson import loads as _fast_loads

from poseapp.errors import InputError
from poseapp.formats.checks import (
    MAX_ABS_TIME,
    MAX_USER,
    MIN_QUAT_NORM,  # noqa: F401 - re-exported, as before
    QUAT_NORM_TOLERANCE,  # noqa: F401 - re-exported, as before
    frame_problems,
    label_or_reason,
    normalize_quats,
)
from poseapp.skeleton import JOINTS, N_JOINTS, Frame, FrameBatch
from poseapp.text import safe

FORMAT_NAME = "poseapp-frames"
FORMAT_VERSION = 1
UNITS = "m"

#: Decimals kept when writing: 0.1 mm, quaternion components to 1e-5, time to 0.1 ms.
POS_DECIMALS = 4
QUAT_DECIMALS = 5
CONF_DECIMALS = 3
T_DECIMALS = 4

#: Longest line read (a frame line is about 1.5 KB): a longer one is skipped unread, so a
#: small compressed file holding one huge line never takes more memory than this.
MAX_LINE_BYTES = 1 << 16
#: A line longer than this stops the reading (time stays bounded too): the rest is not read.
MAX_SKIP_BYTES = 64 << 20
#: Longest header line.
MAX_HEADER_BYTES = 1 << 16

#: Frame lines parsed and validated together (vectorised); bounds the memory of a stream.
CHUNK_LINES = 256

_GZIP_MAGIC = b"\x1f\x8b"
_NOT_PARSED = object()
_REQUIRED = ("t", "user", "pos", "conf")  # "orient" may be absent or null (positions only)
_NAN_ORIENT: list[list[float]] = [[math.nan] * 4 for _ in range(N_JOINTS)]
_SHAPES = {"pos": (N_JOINTS, 3), "orient": (N_JOINTS, 4), "conf": (N_JOINTS,)}


class FrameFileError(InputError):
    """The file is not a readable poseapp frame file (missing/bad header, unreadable)."""


def header_dict(extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """The header object of a version-1 file, with optional extra keys after the fixed ones."""
    header: dict[str, Any] = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "joints": list(JOINTS),
        "units": UNITS,
    }
    for key, value in (extra or {}).items():
        if key not in header:
            header[key] = value
    return header


def sensor_of(header: dict[str, Any]) -> dict[str, Any]:
    """The header's sensor description (``kind``, ``gives_orientations``, ``height_m``), or {}."""
    sensor = header.get("sensor")
    return dict(sensor) if isinstance(sensor, dict) else {}


def _open_binary(path: Path) -> IO[bytes]:
    """Open for reading, decompressing when the file starts with the gzip magic bytes."""
    with open(path, "rb") as probe:
        magic = probe.read(2)
    if magic == _GZIP_MAGIC:
        return gzip.open(path, "rb")  # type: ignore[return-value]
    return open(path, "rb")  # noqa: SIM115 - returned to the caller, closed there


def _read_line(stream: IO[bytes]) -> bytes:
    """The next line, or (for a line over ``MAX_LINE_BYTES``) its first bytes: the rest of
    it is read and dropped in bounded pieces, so memory stays bounded whatever the line."""
    raw = stream.readline(MAX_LINE_BYTES + 1)
    if len(raw) > MAX_LINE_BYTES and not raw.endswith(b"\n"):
        dropped = 0
        while True:
            rest = stream.readline(1 << 20)
            dropped += len(rest)
            if not rest or rest.endswith(b"\n"):
                break
            if dropped > MAX_SKIP_BYTES:
                raise _Overlong
    return raw


class _Overlong(Exception):
    """A line so long that the file is not a frame file from there on."""


def _check_header(line: bytes, path: Path) -> dict[str, Any]:
    where = f"{path}: line 1"
    if not line.strip():
        raise FrameFileError(f"{path}: empty file or empty first line, expected a poseapp header")
    if len(line) > MAX_HEADER_BYTES:
        raise FrameFileError(f"{where}: header longer than {MAX_HEADER_BYTES} bytes: not a poseapp header")
    try:
        header = json.loads(line)
    except (ValueError, RecursionError):
        raise FrameFileError(
            f"{where} is not a poseapp-frames header (not JSON): is this a frame file?"
        ) from None
    if not isinstance(header, dict) or header.get("format") != FORMAT_NAME:
        raise FrameFileError(f'{where} is not a poseapp-frames header (no "format": "{FORMAT_NAME}")')
    version = header.get("version")
    if not isinstance(version, int) or isinstance(version, bool):
        raise FrameFileError(f"{where}: header has no integer version")
    if abs(version) > 1_000_000:
        raise FrameFileError(f"{where}: header version is not a small integer")
    if version > FORMAT_VERSION:
        raise FrameFileError(
            f"{where}: file format version {version} is newer than this poseapp reads "
            f"({FORMAT_VERSION}); upgrade poseapp"
        )
    if version != FORMAT_VERSION:
        raise FrameFileError(f"{where}: unsupported file format version {version}")
    if header.get("joints") != list(JOINTS):
        raise FrameFileError(
            f"{where}: header joints {safe(header.get('joints'))[:200]} do not match poseapp's "
            f"15 joints {list(JOINTS)!r}"
        )
    if header.get("units") != UNITS:
        raise FrameFileError(
            f"{where}: units {safe(repr(header.get('units')))[:80]} are not supported (only 'm')"
        )
    return header


def _contains_bool(value: Any) -> bool:
    if isinstance(value, bool):
        return True
    if isinstance(value, list):
        return any(_contains_bool(v) for v in value)
    return False


def _as_array(value: Any, name: str) -> np.ndarray | str:
    """A float array of the field's shape, or the reason it is not one."""
    shape = _SHAPES[name]
    if value is _NAN_ORIENT:
        return np.full(shape, np.nan)
    if not isinstance(value, list):
        return f"'{name}' is not a list"
    try:
        arr = np.array(value)
    except (ValueError, TypeError, OverflowError):
        return f"'{name}' is not a {'x'.join(map(str, shape))} array (ragged)"
    if arr.shape != shape:
        if arr.ndim >= 1 and arr.shape[0] != N_JOINTS:
            return f"'{name}' has {arr.shape[0]} joints, expected {N_JOINTS}"
        return f"'{name}' has shape {arr.shape}, expected {shape}"
    if arr.dtype.kind not in "iuf" or _contains_bool(value):
        return f"'{name}' has non-numeric values"
    return arr.astype(np.float64)


class _Chunk:
    """Parsed, validated frame lines: column arrays plus the skipped lines, in line order."""

    __slots__ = ("t", "user", "pos", "orient", "conf", "labels", "skipped")

    def __init__(self) -> None:
        self.skipped: list[tuple[int, str]] = []


def _parse_chunk(
    lines: list[tuple[int, bytes]], last_t: dict[int, float]
) -> _Chunk:
    """Validate a list of (line number, raw line); updates ``last_t`` (per-user clock)."""
    chunk = _Chunk()
    reasons: dict[int, str] = {}
    numbers: list[int] = []
    ts: list[float] = []
    users: list[int] = []
    labels: list[str | None] = []
    pos_l: list[Any] = []
    orient_l: list[Any] = []
    has_o: list[bool] = []
    conf_l: list[Any] = []
    for number, raw in lines:
        if len(raw) > MAX_LINE_BYTES:
            reasons[number] = f"line longer than {MAX_LINE_BYTES} bytes (skipped unread)"
            continue
        if not raw.strip():
            reasons[number] = "empty line"
            continue
        try:
            obj = _fast_loads(raw)
        except (ValueError, RecursionError):
            obj = _NOT_PARSED
        if obj is _NOT_PARSED:
            # The stdlib parser decides (it also accepts NaN/Infinity, refused later).
            try:
                obj = json.loads(raw)
            except RecursionError:
                reasons[number] = "invalid JSON (nested too deeply)"
                continue
            except ValueError as exc:
                if not raw.endswith(b"\n"):
                    reasons[number] = "incomplete last line (file cut off while writing?)"
                else:
                    reasons[number] = f"invalid JSON ({safe(exc)[:120]})"
                continue
        if not isinstance(obj, dict):
            reasons[number] = "not a JSON object"
            continue
        missing = [key for key in _REQUIRED if key not in obj]
        if missing:
            reasons[number] = "missing field " + ", ".join(repr(m) for m in missing)
            continue
        t, user = obj["t"], obj["user"]
        if isinstance(t, bool) or not isinstance(t, (int, float)):
            reasons[number] = "'t' is not a finite number"
            continue
        if isinstance(t, int) and abs(t) > MAX_ABS_TIME:  # also 10**309, beyond any float
            reasons[number] = f"'t' is beyond +-{MAX_ABS_TIME:g} s"
            continue
        if not math.isfinite(t):
            reasons[number] = "'t' is not a finite number"
            continue
        if isinstance(user, bool) or not isinstance(user, int) or not 0 <= user <= MAX_USER:
            reasons[number] = f"'user' is not a non-negative integer (at most {MAX_USER})"
            continue
        label, problem = label_or_reason(obj.get("label"))
        if problem is not None:
            reasons[number] = problem
            continue
        numbers.append(number)
        ts.append(float(t))
        users.append(user)
        labels.append(label)
        pos_l.append(obj["pos"])
        orient = obj.get("orient")
        has_o.append(orient is not None)
        orient_l.append(_NAN_ORIENT if orient is None else orient)
        conf_l.append(obj["conf"])

    n = len(numbers)
    arrays: dict[str, np.ndarray] = {}
    fast = n > 0
    if fast:
        # One conversion per field for the whole chunk; any irregular line sends the
        # chunk through the per-line path, which names the offending lines.
        try:
            for name, values in (("pos", pos_l), ("orient", orient_l), ("conf", conf_l)):
                arr = np.array(values)
                if arr.shape != (n, *_SHAPES[name]) or arr.dtype.kind not in "iuf":
                    fast = False
                    break
                arrays[name] = arr.astype(np.float64, copy=False)
        except (ValueError, TypeError, OverflowError):
            fast = False
        if fast:
            raw_by_number = dict(lines)
            if any(b"true" in raw_by_number[k] or b"false" in raw_by_number[k] for k in numbers):
                fast = False
    ok = np.ones(n, dtype=bool)
    if not fast and n:
        per_field = {"pos": pos_l, "orient": orient_l, "conf": conf_l}
        for name, shape in _SHAPES.items():
            arrays[name] = np.zeros((n, *shape))
        for i in range(n):
            for name in _SHAPES:
                result = _as_array(per_field[name][i], name)
                if isinstance(result, str):
                    reasons[numbers[i]] = result
                    ok[i] = False
                    break
                arrays[name][i] = result
    if n:
        pos, orient, conf = arrays["pos"], arrays["orient"], arrays["conf"]
        oriented = np.array(has_o, dtype=bool)
        problems = frame_problems(
            np.array(ts, dtype=np.float64), np.array(users, dtype=np.int64), pos, orient, conf,
            oriented,
        )
        for i, problem in enumerate(problems):
            if ok[i] and problem is not None:
                reasons[numbers[i]] = problem
                ok[i] = False
        if (ok & oriented).any():
            sub = orient[ok & oriented]
            normalize_quats(sub)
            orient[ok & oriented] = sub
        for i in np.flatnonzero(ok):
            user, t = users[i], ts[i]
            previous = last_t.get(user)
            if previous is not None and t < previous:
                reasons[numbers[i]] = f"time goes backwards for user {user} ({t} < {previous})"
                ok[i] = False
            else:
                last_t[user] = t
    keep = np.flatnonzero(ok)
    chunk.t = np.array(ts, dtype=np.float64)[keep] if n else np.zeros(0)
    chunk.user = np.array(users, dtype=np.int64)[keep] if n else np.zeros(0, dtype=np.int64)
    if n:
        chunk.pos, chunk.orient, chunk.conf = (arrays[k][keep] for k in ("pos", "orient", "conf"))
    else:
        empty = FrameBatch.empty()
        chunk.pos, chunk.orient, chunk.conf = empty.pos, empty.orient, empty.conf
    label_arr = np.empty(n, dtype=object)
    label_arr[:] = labels
    chunk.labels = label_arr[keep]
    chunk.skipped = sorted(reasons.items())
    return chunk


class FrameReader:
    """Stream the frames of a ``.jsonl`` / ``.jsonl.gz`` file.

    The header is checked on construction (``FrameFileError`` if bad). Each iteration reads
    the file afresh and resets ``skipped`` to that pass's ``(line number, reason)`` list.
    """

    def __init__(self, path: str | Path, chunk_lines: int = CHUNK_LINES) -> None:
        self.path = Path(path)
        self.chunk_lines = chunk_lines
        self.skipped: list[tuple[int, str]] = []
        with self._open() as stream:
            self.header: dict[str, Any] = self._read_header(stream)

    def _open(self) -> IO[bytes]:
        try:
            return _open_binary(self.path)
        except FileNotFoundError:
            raise FrameFileError(f"{self.path}: no such file") from None
        except IsADirectoryError:
            raise FrameFileError(f"{self.path}: is a directory, not a frame file") from None
        except OSError as exc:
            raise FrameFileError(f"{self.path}: cannot open ({exc.strerror or exc})") from None

    def _read_header(self, stream: IO[bytes]) -> dict[str, Any]:
        try:
            first = stream.readline(MAX_HEADER_BYTES + 1)
        except (EOFError, OSError, zlib.error) as exc:
            raise FrameFileError(f"{self.path}: unreadable compressed data ({exc})") from None
        return _check_header(first, self.path)

    def batches(self) -> Iterator[FrameBatch]:
        """The frames as consecutive FrameBatch chunks (the fast way to stream a file)."""
        self.skipped = []
        last_t: dict[int, float] = {}
        with self._open() as stream:
            self._read_header(stream)
            number = 1
            pending: list[tuple[int, bytes]] = []
            notice: tuple[int, str] | None = None
            while True:
                try:
                    raw = _read_line(stream)
                except _Overlong:
                    notice = (number + 1, f"line longer than {MAX_SKIP_BYTES >> 20} MB: not a "
                              "frame file from here on, the rest was not read")
                    raw = b""
                except EOFError:
                    notice = (number + 1, "compressed stream is truncated (writer killed?): "
                              "the frames before this line were read")
                    raw = b""
                except (OSError, zlib.error) as exc:
                    notice = (number + 1, f"compressed data is corrupt from here on ({exc})")
                    raw = b""
                if raw:
                    number += 1
                    pending.append((number, raw))
                if pending and (not raw or len(pending) >= self.chunk_lines):
                    chunk = _parse_chunk(pending, last_t)
                    pending = []
                    self.skipped.extend(chunk.skipped)
                    if len(chunk.t):
                        yield FrameBatch(
                            t=chunk.t, user=chunk.user, pos=chunk.pos, orient=chunk.orient,
                            conf=chunk.conf, labels=chunk.labels,
                        )
                if not raw:
                    break
            if notice is not None:
                self.skipped.append(notice)

    def __iter__(self) -> Iterator[Frame]:
        for batch in self.batches():
            yield from batch


def read_batch(path: str | Path) -> tuple[FrameBatch, list[tuple[int, str]]]:
    """All frames of a file as one batch, with the skipped ``(line number, reason)`` list."""
    reader = FrameReader(path)
    batch = FrameBatch.concat(list(reader.batches()))
    return batch, reader.skipped


def parse_lines(
    lines: Iterable[bytes], first_number: int = 1
) -> tuple[FrameBatch, list[tuple[int, str]]]:
    """Frame lines of a stream (stdin, datagrams), validated exactly as the file reader does:
    the valid frames and the skipped ``(line number, reason)`` list. No check of time order
    (live sources stamp frames on arrival)."""
    chunk = _parse_chunk(list(enumerate(lines, first_number)), {})
    batch = FrameBatch(
        t=chunk.t, user=chunk.user, pos=chunk.pos, orient=chunk.orient, conf=chunk.conf,
        labels=chunk.labels,
    )
    return batch, chunk.skipped


def check_header(line: bytes, where: str) -> dict[str, Any]:
    """The header of a frame stream's first line, or ``FrameFileError`` saying why not."""
    return _check_header(line, where)  # type: ignore[arg-type]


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


__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "FrameFileError",
    "FrameReader",
    "FrameWriter",
    "frame_line",
    "header_dict",
    "read_batch",
    "sensor_of",
    "write_frames",
]
