"""Frame lines to FrameBatch chunks: bounded line reading and vectorised validation."""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from typing import IO, Any

import numpy as np

# orjson (a declared dependency) parses frame lines 1.3-1.6x faster than json (CPU, measured
# side by side in bench/frames_io.py --archives); the stdlib still decides on lines orjson
# refuses (it accepts NaN/Infinity, refused later with a reason).
from orjson import loads as _fast_loads

from poseapp.formats.checks import (
    MAX_ABS_TIME,
    MAX_USER,
    frame_problems,
    label_or_reason,
    normalize_quats,
)
from poseapp.formats.jsonl.header import _SHAPES
from poseapp.skeleton import N_JOINTS, FrameBatch
from poseapp.text import safe

#: Longest line read (a frame line is about 1.5 KB): a longer one is skipped unread, so a
#: small compressed file holding one huge line never takes more memory than this.
MAX_LINE_BYTES = 1 << 16
#: A line longer than this stops the reading (time stays bounded too): the rest is not read.
MAX_SKIP_BYTES = 64 << 20

_NOT_PARSED = object()
_REQUIRED = ("t", "user", "pos", "conf")  # "orient" may be absent or null (positions only)
_NAN_ORIENT: list[list[float]] = [[math.nan] * 4 for _ in range(N_JOINTS)]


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


