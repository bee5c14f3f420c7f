"""Hostile inputs for the public readers: valid seed files, mutations, and the checks.

Shared by the hypothesis tests in this folder (bounded, part of the suite) and by
``bench/fuzz_counts.py`` (thousands of seeded cases, counts for BENCHMARKS.md).

A case is a seed file (real or written by poseapp itself) with a list of mutations
``(op, position, value)``. Running a case through a loader gives one outcome:

- ``ok``: read, and everything read satisfies the invariants,
- ``refused``: a ``PoseappError`` (the one-line message a user sees),
- ``crash``: any other exception (a traceback would reach the user),
- ``accepted``: read, but a value breaks an invariant (garbage silently accepted).

Hangs are measured by the caller (the elapsed time of the run).
"""

from __future__ import annotations

import gzip
import re
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from poseapp.errors import PoseappError
from poseapp.skeleton import FrameBatch

# The invariants are written out here (not imported) so the same cases also measure older
# versions of poseapp (bench/fuzz_counts.py --before).
MAX_ABS_TIME, MAX_ABS_POSITION, MAX_USER = 1e10, 1e3, 2**31 - 1
_LABEL_RE = re.compile(r"[A-Z0-9_]{1,64}")


def is_label(text: object) -> bool:
    return isinstance(text, str) and _LABEL_RE.fullmatch(text) is not None

DATA = Path(__file__).resolve().parents[1] / "data"
REPO = Path(__file__).resolve().parents[2]

#: Values substituted for numbers and labels.
HOSTILE_NUMBERS = (
    "1" + "0" * 309, "1e999", "-1e999", "1e308", "-1e308", "nan", "NaN", "Infinity",
    "-Infinity", "inf", "9223372036854775808", "18446744073709551616", "1e30", "-1e30", "5",
    "-3", "0", "-0", "1e-320", "0x10", "1_000", "", "?", "true", "null", "[]", "{}", '"x"',
    "1e19", "10000000000000000000", "1.5", "-1", "2147483648", "9" * 5000,
)
HOSTILE_TEXT = (
    "[" * 1000, "]" * 1000, "{" * 1000, "(" * 400, "[" * 400 + "]" * 400, "\x1b[2J",
    "\x1b]0;pwned\x07", "\r", "\n", "\x00", "\ufeff", "\u202e", '"', "'", ",", ";", "%",
    "@data", "{0 1,}", "{,}", "=HYPERLINK(\"http://x\")", "A" * 140_000, " " * 40_000,
    "$r $r $r $r $r $r $r $r $r", "\xff\xfe", "ü", "1e999", "-", "@", "+", "STAND\nSIT",
    "{<@X $value>}", "$GARBAGE", "/*", "//", "\\", "\t",
)
OPS = ("number", "quat_zero", "truncate", "byte", "insert", "dup_line", "swap_lines",
       "delete", "label", "repeat")
BYTES = b"\x00\x1b\xff\"[],{}\n\r:;'$|()?-e.9 "

Mutation = tuple[str, int, int]
_NUMBER = re.compile(rb"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")
_LABEL = re.compile(rb"[A-Z][A-Z0-9_]{2,}")


def mutate(seed: bytes, mutations: list[Mutation]) -> bytes:
    """Apply ``(op, position, choice)`` mutations in order (positions wrap around)."""
    data = seed
    for op, position, choice in mutations:
        if op == "number":
            found = list(_NUMBER.finditer(data))
            if found:
                m = found[position % len(found)]
                value = HOSTILE_NUMBERS[choice % len(HOSTILE_NUMBERS)].encode()
                data = data[: m.start()] + value + data[m.end():]
        elif op == "quat_zero":
            found = list(_NUMBER.finditer(data))
            if len(found) >= 4:
                start = position % (len(found) - 3)
                for m in reversed(found[start : start + 4]):
                    data = data[: m.start()] + b"0" + data[m.end():]
        elif op == "truncate" and data:
            data = data[: position % len(data)]
        elif op == "byte" and data:
            i = position % len(data)
            data = data[:i] + BYTES[choice % len(BYTES) : choice % len(BYTES) + 1] + data[i + 1:]
        elif op == "insert":
            i = position % (len(data) + 1)
            data = data[:i] + HOSTILE_TEXT[choice % len(HOSTILE_TEXT)].encode() + data[i:]
        elif op == "delete" and data:
            i = position % len(data)
            data = data[:i] + data[i + 1 + choice % 40:]
        elif op in ("dup_line", "swap_lines", "repeat"):
            lines = data.split(b"\n")
            i, j = position % len(lines), choice % len(lines)
            if op == "dup_line":
                lines.insert(i, lines[i])
            elif op == "swap_lines":
                lines[i], lines[j] = lines[j], lines[i]
            else:
                lines[i:i] = [lines[i]] * (1 + choice % 50)
            data = b"\n".join(lines)
        elif op == "label":
            found = list(_LABEL.finditer(data))
            if found:
                m = found[position % len(found)]
                value = HOSTILE_TEXT[choice % len(HOSTILE_TEXT)][:64].encode()
                data = data[: m.start()] + value + data[m.end():]
    return data


# ---------------------------------------------------------------------------- invariants


def frame_violation(batch: FrameBatch) -> str | None:
    """Why frames read from a file are garbage that should have been refused, or None."""
    n = len(batch)
    if n == 0:
        return None
    t, user = np.asarray(batch.t, dtype=float), np.asarray(batch.user)
    if not np.isfinite(t).all() or (np.abs(t) > MAX_ABS_TIME).any():
        return "time not finite or out of range"
    if (user < 0).any() or (user > MAX_USER).any():
        return "user out of range"
    if not np.isfinite(batch.pos).all() or (np.abs(batch.pos) > MAX_ABS_POSITION).any():
        return "position not finite or out of range"
    if not ((batch.conf >= 0) & (batch.conf <= 1)).all():
        return "confidence outside [0, 1]"
    orient = np.asarray(batch.orient, dtype=float)
    oriented = ~np.isnan(orient).all(axis=(1, 2))
    norms = np.linalg.norm(orient[oriented], axis=2)
    if not np.isfinite(norms).all() or (np.abs(norms - 1.0) > 2e-3).any():
        return "quaternion not a unit rotation"
    for label in batch.labels.tolist():
        if label is not None and not is_label(label):
            return f"label {label!r} outside the label alphabet"
    for u in np.unique(user):
        if (np.diff(t[user == u]) < 0).any():
            return "time goes backwards"
    return None


# ---------------------------------------------------------------------------- seeds


@cache
def _frames_batch() -> FrameBatch:
    from poseapp.sim.recordings import simulate_batch

    batch = simulate_batch(2, ["STAND_TURNED_LEFT", "SIT_LOOKING_RIGHT"], 0.2)
    return batch


def _written(writer: Callable[[Path], object], suffix: str) -> bytes:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / f"seed{suffix}"
        writer(path)
        return path.read_bytes()


@cache
def seeds(loader: str) -> tuple[bytes, ...]:
    """The valid files mutations start from, per loader."""
    if loader == "frames":
        from poseapp.formats.jsonl import write_frames

        plain = _written(lambda p: write_frames(p, _small_batch(8)), ".jsonl")
        return plain, gzip.compress(plain, mtime=0)
    if loader == "npz":
        from poseapp.formats.columnar import write_npz

        batch = _small_batch(8)
        return (_written(lambda p: write_npz(p, batch), ".npz"),  # memory-mapped
                _written(lambda p: write_npz(p, batch, compressed=True), ".npz"))  # older
    if loader == "csv":
        from poseapp.formats.csv import write_csv

        return (_written(lambda p: write_csv(p, _small_batch()), ".csv"),)
    if loader == "arff":
        from poseapp.learning.arff import write_arff

        rng = np.random.default_rng(0)
        x = rng.normal(size=(6, 4))
        x[2, 1] = np.nan
        labels = ["STAND_TURNED_LEFT", "SIT_LOOKING_RIGHT"] * 3
        return (_written(lambda p: write_arff(p, "poses", ["a", "b", "c", "d"], x, labels),
                         ".arff"),)
    if loader == "cad60":
        lines = (DATA / "cad60" / "0512172825.txt").read_bytes().splitlines(keepends=True)
        return (b"".join(lines[:4]),)
    if loader == "grammar":
        return tuple((REPO / "grammars" / f"{name}.abnf").read_bytes() for name in ("ko", "en"))
    if loader == "model":
        return _model_seeds()
    raise KeyError(loader)


def _small_batch(n: int = 6) -> FrameBatch:
    batch = _frames_batch()
    keep = np.zeros(len(batch), dtype=bool)
    keep[:n] = True
    return batch.select(keep)


@cache
def _model_seeds() -> tuple[bytes, ...]:
    from poseapp.sim.recordings import simulate_batch

    PoseModel = _pose_model_class()
    batch = simulate_batch(1, ["STAND_TURNED_LEFT", "STAND_TURNED_RIGHT"], 2.0)
    model = PoseModel().fit(batch)
    plain = _written(model.save, ".json")
    return plain, gzip.compress(plain, mtime=0)


# ---------------------------------------------------------------------------- loaders


def _load_frames(path: Path) -> str | None:
    from poseapp.formats.jsonl import read_batch

    batch, _ = read_batch(path)
    return frame_violation(batch)


def _load_npz(path: Path) -> str | None:
    from poseapp.sources.files import read_frames

    batch, _ = read_frames(path)
    return frame_violation(batch)


def _load_csv(path: Path) -> str | None:
    from poseapp.formats.csv import read_csv

    return frame_violation(read_csv(path))


def _load_cad60(path: Path) -> str | None:
    from poseapp.formats.cad60 import read_cad60

    return frame_violation(read_cad60(path, label="STAND"))


def _load_arff(path: Path) -> str | None:
    from poseapp.learning.arff import read_arff

    data = read_arff(path)
    for attribute, column in zip(data.attributes, data.columns, strict=True):
        if attribute.kind == "numeric":
            if np.isinf(np.asarray(column, dtype=float)).any():
                return f"infinite value in numeric attribute {attribute.name!r}"
        elif attribute.kind == "nominal":
            bad = [v for v in column.tolist() if v is not None and v not in attribute.values]
            if bad:
                return f"value {bad[0]!r} not declared for {attribute.name!r}"
    return None


_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f]")


def _load_grammar(path: Path) -> str | None:
    from poseapp.speech import abnf

    reader = getattr(abnf, "read_grammar_bytes", Path.read_bytes)
    compiled = abnf.compile_grammar(abnf.parse(abnf.decode(reader(path), str(path)), str(path)))
    for phrase in compiled.phrases:
        if not phrase or _CONTROL.search(phrase):
            return f"recognizer phrase {phrase!r} is empty or has control characters"
    for slot in compiled.slot_phrases:
        if not is_label(slot.value):
            return f"slot value {slot.value!r} outside the label alphabet"
    return None


def _pose_model_class():
    try:
        from poseapp.learning.tree import PoseModel
    except ImportError:  # poseapp before the learning.tree split
        from poseapp.learning.model import PoseModel
    return PoseModel


def _load_model(path: Path) -> str | None:
    model = _pose_model_class().load(path)
    for name in model.classes_.tolist():
        if not is_label(name):
            return f"class {name!r} outside the label alphabet"
    tree = model.tree_
    internal = ~tree.is_leaf
    if not np.isfinite(tree.threshold[internal]).all():
        return "a threshold is not finite"
    x = np.random.default_rng(0).normal(size=(4, len(model.feature_names)))
    proba = tree.predict_proba(x)
    if not np.isfinite(proba).all() or not np.allclose(proba.sum(axis=1), 1.0):
        return "predicted probabilities are not a distribution"
    return None


LOADERS: dict[str, tuple[str, Callable[[Path], str | None]]] = {
    "frames": (".jsonl", _load_frames),
    "npz": (".npz", _load_npz),
    "csv": (".csv", _load_csv),
    "arff": (".arff", _load_arff),
    "cad60": (".txt", _load_cad60),
    "grammar": (".abnf", _load_grammar),
    "model": (".json", _load_model),
}


@dataclass(frozen=True)
class Outcome:
    kind: str  # ok | refused | crash | accepted
    detail: str = ""


def run_case(loader: str, data: bytes, folder: Path) -> Outcome:
    """Write ``data`` to a file and read it through the public reader."""
    suffix, load = LOADERS[loader]
    if data[:2] == b"\x1f\x8b":
        suffix += ".gz"
    path = folder / f"case{suffix}"
    path.write_bytes(data)
    try:
        violation = load(path)
    except PoseappError as exc:
        message = str(exc)
        if "\n" in message or "\x1b" in message:
            return Outcome("crash", f"multi-line or unsafe message: {message[:200]!r}")
        return Outcome("refused", message[:200])
    except Exception as exc:  # noqa: BLE001 - the point is to catch everything else
        return Outcome("crash", f"{type(exc).__name__}: {str(exc)[:200]}")
    if violation is not None:
        return Outcome("accepted", violation)
    return Outcome("ok")


def random_mutations(rng, count: int) -> list[Mutation]:
    """``count`` mutations from a ``random.Random``."""
    return [(rng.choice(OPS), rng.randrange(1 << 30), rng.randrange(1 << 16))
            for _ in range(count)]

