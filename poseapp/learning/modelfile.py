"""The decision tree as plain arrays, its evaluation in numpy, and the safe model file.

A model file is JSON (gzip when the name ends in ``.gz``) and never executes code when it
is loaded: no pickle, no joblib. Layout::

    {"format": "poseapp-model", "version": 1, "sha256": "<hex>", "payload": {...}}

``sha256`` is the digest of the canonical payload (``json.dumps(payload, sort_keys=True,
separators=(",", ":"), ensure_ascii=False)`` as UTF-8), so any edit is detected. The
payload holds ``feature_set``, ``feature_names``, ``classes``, ``language``, ``tree``
(``children_left``, ``children_right``, ``feature``, ``threshold``, ``missing_go_to_left``,
``value``: class counts per node), ``training`` (summary) and ``poseapp_version``.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import math
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from poseapp.errors import InputError
from poseapp.text import label_problem, safe

FORMAT = "poseapp-model"
VERSION = 1
_BLOCK = 8192  # rows walked together (their temporaries stay in cache)
#: Largest model file, and largest decompressed content of a ``.gz`` one (a 20,000-deep
#: tree is about 9 MB of JSON): a decompression bomb stops here, unread beyond it.
MAX_MODEL_BYTES = 64 << 20
#: Deepest JSON nesting in a model file (the format itself nests 5 deep).
MAX_JSON_DEPTH = 32
#: Longest integer literal (node indices and counts have fewer digits).
MAX_INT_DIGITS = 20


class ModelFileError(InputError):
    """A model file that cannot be used, with the reason in words."""


@dataclass
class TreeArrays:
    """A fitted binary decision tree. Node 0 is the root; leaves have children -1.

    An internal node sends a sample left when ``x[feature] <= threshold``, or when the value
    is missing (NaN) and ``missing_go_to_left`` is set. ``value[node]`` are class counts.
    """

    children_left: np.ndarray  # (m,) int
    children_right: np.ndarray  # (m,) int
    feature: np.ndarray  # (m,) int, -2 at leaves
    threshold: np.ndarray  # (m,) float64
    missing_go_to_left: np.ndarray  # (m,) bool
    value: np.ndarray  # (m, k) float64 class counts

    def __post_init__(self) -> None:
        self.children_left = np.asarray(self.children_left, dtype=np.intp)
        self.children_right = np.asarray(self.children_right, dtype=np.intp)
        self.feature = np.asarray(self.feature, dtype=np.intp)
        self.threshold = np.asarray(self.threshold, dtype=np.float64)
        self.missing_go_to_left = np.asarray(self.missing_go_to_left, dtype=bool)
        self.value = np.asarray(self.value, dtype=np.float64)
        self._prepare()

    @classmethod
    def from_sklearn(cls, tree: Any) -> TreeArrays:
        """From a fitted ``DecisionTreeClassifier.tree_`` (class counts, not fractions)."""
        value = tree.value[:, 0, :] * tree.weighted_n_node_samples[:, None]
        mgl = getattr(tree, "missing_go_to_left", np.zeros(tree.node_count, dtype=bool))
        return cls(
            tree.children_left.copy(), tree.children_right.copy(), tree.feature.copy(),
            tree.threshold.copy(), np.asarray(mgl, dtype=bool), np.round(value, 6),
        )

    def _prepare(self) -> None:
        m = len(self.children_left)
        self.is_leaf = self.children_left < 0
        nodes = np.arange(m)
        # self-loops at leaves make the batch walk branch-free
        self._left = np.where(self.is_leaf, nodes, self.children_left)
        self._right = np.where(self.is_leaf, nodes, self.children_right)
        self._feature = np.where(self.is_leaf, 0, self.feature)
        totals = self.value.sum(axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            self.proba = np.where(totals > 0, self.value / totals, 0.0)
        self.depth = self._depths().max() if m else 0
        # Python lists for the per-frame walk (faster than numpy scalars)
        self._lists = (
            self.children_left.tolist(), self.children_right.tolist(),
            self.feature.tolist(), self.threshold.tolist(), self.missing_go_to_left.tolist(),
        )
        self._proba_rows = [row for row in self.proba]

    def _depths(self) -> np.ndarray:
        depth = np.zeros(len(self.children_left), dtype=np.intp)
        for node in range(len(self.children_left)):  # children always follow their parent
            if not self.is_leaf[node]:
                depth[self.children_left[node]] = depth[self.children_right[node]] = depth[node] + 1
        return depth

    @property
    def n_nodes(self) -> int:
        return len(self.children_left)

    @property
    def n_leaves(self) -> int:
        return int(self.is_leaf.sum())

    def apply(self, x: np.ndarray, prune: np.ndarray | None = None) -> np.ndarray:
        """Node reached by each row of ``x`` (n, d); ``prune`` marks nodes treated as leaves.

        All rows walk down one level at a time (the tree's depth in numpy steps per block of
        rows), each reading its value at its node by a flat index into ``x`` (row-major, or
        column-major as the batch prediction's feature table, read in place); float32 rows
        are compared with float32 thresholds (the same decisions, see ``_prepare``)."""
        left, right = self._left, self._right
        if prune is not None:
            nodes = np.arange(self.n_nodes)
            left, right = np.where(prune, nodes, left), np.where(prune, nodes, right)
        x = np.asarray(x)
        if x.ndim != 2:
            raise ValueError(f"apply needs a (n, d) table, not shape {x.shape}")
        n, d = x.shape
        if x.flags.f_contiguous and not x.flags.c_contiguous:
            flat, row_step, feature_step = x.T.reshape(-1), 1, n  # (a view: no copy)
        else:
            x = np.ascontiguousarray(x)
            flat, row_step, feature_step = x.reshape(-1), d, 1
        threshold = self._float32_thresholds() if x.dtype == np.float32 else self.threshold
        feature, mgl = self._feature * feature_step, self.missing_go_to_left
        out = np.empty(n, dtype=np.intp)
        for start in range(0, n, _BLOCK):
            m = min(_BLOCK, n - start)
            base = np.arange(start * row_step, (start + m) * row_step, row_step)  # row starts
            node = np.zeros(m, dtype=np.intp)
            for _ in range(self.depth):
                value = flat[base + feature[node]]
                go_left = value <= threshold[node]
                missing = np.isnan(value)
                if missing.any():
                    go_left |= missing & mgl[node]
                node = np.where(go_left, left[node], right[node])
            out[start : start + m] = node
        return out

    def _float32_thresholds(self) -> np.ndarray:
        """For float32 rows: the largest float32 <= each threshold, so that x <= t32 exactly
        when x <= threshold (the rows need no conversion to float64)."""
        t32 = self.__dict__.get("_threshold32")
        if t32 is None:
            t32 = self.threshold.astype(np.float32)
            with np.errstate(invalid="ignore", over="ignore"):
                over = t32.astype(np.float64) > self.threshold
            t32[over] = np.nextafter(t32[over], np.float32(-np.inf))
            self._threshold32 = t32
        return t32

    def predict_proba(self, x: np.ndarray) -> np.ndarray:
        return self.proba[self.apply(x)]

    def predict_proba_one(self, x: np.ndarray) -> np.ndarray:
        """Class probabilities of one feature vector: a plain Python walk (microseconds)."""
        left, right, feature, threshold, mgl = self._lists
        values = x.tolist()
        node = 0
        while left[node] >= 0:
            v = values[feature[node]]
            go_left = v <= threshold[node] or (v != v and mgl[node])
            node = left[node] if go_left else right[node]
        return self._proba_rows[node]

    def to_json(self) -> dict[str, Any]:
        return {
            "children_left": self.children_left.tolist(),
            "children_right": self.children_right.tolist(),
            "feature": self.feature.tolist(),
            "threshold": [float(t) for t in self.threshold],
            "missing_go_to_left": [bool(b) for b in self.missing_go_to_left],
            "value": self.value.tolist(),
        }

    @classmethod
    def from_json(cls, data: Any, n_features: int, n_classes: int) -> TreeArrays:
        """Validate and rebuild; raises ModelFileError saying what is wrong."""
        if not isinstance(data, dict):
            raise ModelFileError("the tree is not an object")
        keys = ("children_left", "children_right", "feature", "threshold",
                "missing_go_to_left", "value")
        for key in keys:
            if not isinstance(data.get(key), list):
                raise ModelFileError(f"the tree has no list {key!r}")
        m = len(data["children_left"])
        if m == 0:
            raise ModelFileError("the tree has no nodes")
        for key in keys:
            if len(data[key]) != m:
                raise ModelFileError(
                    f"the tree's arrays differ in length ({key} has {len(data[key])}, "
                    f"children_left has {m})")
        try:
            left = np.array(data["children_left"], dtype=np.int64)
            right = np.array(data["children_right"], dtype=np.int64)
            feature = np.array(data["feature"], dtype=np.int64)
            threshold = np.array(data["threshold"], dtype=np.float64)
            mgl = np.array(data["missing_go_to_left"], dtype=bool)
            value = np.array(data["value"], dtype=np.float64)
        except (TypeError, ValueError, OverflowError) as exc:
            raise ModelFileError(f"the tree holds a value of the wrong type ({exc})") from None
        if value.shape != (m, n_classes):
            raise ModelFileError(
                f"the tree's class counts have shape {value.shape}, expected ({m}, {n_classes})")
        if not np.isfinite(value).all() or (value < 0).any():
            raise ModelFileError("the tree's class counts must be finite and not negative")
        leaf = left < 0
        if ((right < 0) != leaf).any():
            raise ModelFileError("a node has only one child")
        nodes = np.arange(m)
        internal = ~leaf
        if internal.any():
            for name, child in (("left", left), ("right", right)):
                c = child[internal]
                if (c <= nodes[internal]).any() or (c >= m).any():
                    raise ModelFileError(f"a {name} child index is out of range")
            kids = np.concatenate((left[internal], right[internal]))
            if len(np.unique(kids)) != len(kids) or len(kids) != m - 1:
                raise ModelFileError("the nodes do not form a tree")
            f = feature[internal]
            if (f < 0).any() or (f >= n_features).any():
                raise ModelFileError(f"a split uses a feature index outside 0..{n_features - 1}")
            if not np.isfinite(threshold[internal]).all():
                raise ModelFileError("a split threshold is not a finite number")
        elif m != 1:
            raise ModelFileError("the nodes do not form a tree")
        if (value[leaf].sum(axis=1) <= 0).any():
            raise ModelFileError("a leaf has no training frames")
        return cls(left, right, feature, threshold, mgl, value)


def canonical_digest(payload: dict[str, Any]) -> str:
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), ensure_ascii=False,
                      allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def write_model_file(path: str | Path, payload: dict[str, Any]) -> None:
    """Write atomically (temporary file then rename), gzip when the name ends in .gz."""
    path = Path(path)
    for name in payload.get("classes") or ():
        problem = label_problem(name)
        if problem is not None:
            raise ModelFileError(f"{path}: cannot save a model whose class {problem}")
    doc = {"format": FORMAT, "version": VERSION, "sha256": canonical_digest(payload),
           "payload": payload}
    text = json.dumps(doc, indent=1, ensure_ascii=False, allow_nan=False) + "\n"
    data = text.encode("utf-8")
    if path.suffix == ".gz":
        data = gzip.compress(data, mtime=0)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    tmp.replace(path)


def _inflate(raw: bytes, path: Path) -> bytes:
    """Decompress gzip data, stopping (refused) past ``MAX_MODEL_BYTES`` of output."""
    out = bytearray()
    stream = zlib.decompressobj(16 + zlib.MAX_WBITS)
    data = raw
    try:
        while True:
            budget = MAX_MODEL_BYTES + 1 - len(out)
            out += stream.decompress(data, budget)
            if len(out) > MAX_MODEL_BYTES:
                raise ModelFileError(
                    f"{path}: decompresses to more than {MAX_MODEL_BYTES >> 20} MB: not a model "
                    "file (a decompression bomb?)")
            if stream.eof:
                data = stream.unused_data
                if not data.strip(b"\x00"):
                    return bytes(out)
                stream = zlib.decompressobj(16 + zlib.MAX_WBITS)  # another gzip member
                continue
            data = stream.unconsumed_tail
            if not data:
                raise ModelFileError(f"{path}: the gzip data is truncated or damaged")
    except zlib.error:
        raise ModelFileError(f"{path}: the gzip data is truncated or damaged") from None


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"number {text[:20]} is not finite")
    return value


def _bounded_int(text: str) -> int:
    if len(text.lstrip("-")) > MAX_INT_DIGITS:
        raise ValueError(f"integer with more than {MAX_INT_DIGITS} digits")
    return int(text)


def _json_depth(doc: Any) -> int:
    """Nesting depth of parsed JSON (iterative)."""
    deepest = 0
    stack: list[tuple[Any, int]] = [(doc, 1)]
    while stack:
        value, depth = stack.pop()
        if isinstance(value, dict):
            deepest = max(deepest, depth)
            stack.extend((v, depth + 1) for v in value.values())
        elif isinstance(value, list):
            deepest = max(deepest, depth)
            stack.extend((v, depth + 1) for v in value)
    return deepest


def read_model_file(path: str | Path) -> dict[str, Any]:
    """The verified payload of a model file; ModelFileError with the reason otherwise.

    Bounded: at most ``MAX_MODEL_BYTES`` read or inflated, JSON nested at most
    ``MAX_JSON_DEPTH``, only finite numbers, class names in the label alphabet.
    """
    path = Path(path)
    try:
        with open(path, "rb") as stream:
            raw = stream.read(MAX_MODEL_BYTES + 1)
    except FileNotFoundError:
        raise ModelFileError(f"{path}: no such model file") from None
    except IsADirectoryError:
        raise ModelFileError(f"{path}: is a folder, not a model file") from None
    except OSError as exc:
        raise ModelFileError(f"{path}: cannot read it ({exc.strerror})") from None
    if len(raw) > MAX_MODEL_BYTES:
        raise ModelFileError(f"{path}: larger than {MAX_MODEL_BYTES >> 20} MB: not a model file")
    if raw[:2] == b"\x1f\x8b":
        raw = _inflate(raw, path)
    try:
        doc = json.loads(raw.decode("utf-8"), parse_constant=_reject_constant,
                         parse_float=_finite_float, parse_int=_bounded_int)
    except RecursionError:
        raise ModelFileError(f"{path}: not a poseapp model file (JSON nested too deeply)") \
            from None
    except (UnicodeDecodeError, ValueError) as exc:
        raise ModelFileError(
            f"{path}: not a poseapp model file (truncated or not JSON: {safe(exc)[:120]})"
        ) from None
    if _json_depth(doc) > MAX_JSON_DEPTH:
        raise ModelFileError(f"{path}: not a poseapp model file (JSON nested more than "
                             f"{MAX_JSON_DEPTH} deep)")
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ModelFileError(f"{path}: not a poseapp model file (no \"format\": \"{FORMAT}\")")
    version = doc.get("version")
    if not isinstance(version, int) or isinstance(version, bool):
        raise ModelFileError(f"{path}: the model file has no version number")
    if version > VERSION:
        raise ModelFileError(
            f"{path}: model file version {version} is newer than this poseapp understands "
            f"(up to {VERSION}); update poseapp")
    if version < 1:
        raise ModelFileError(f"{path}: unknown model file version {version}")
    payload = doc.get("payload")
    if not isinstance(payload, dict):
        raise ModelFileError(f"{path}: the model file has no payload")
    if doc.get("sha256") != canonical_digest(payload):
        raise ModelFileError(
            f"{path}: checksum mismatch: the model file was edited or damaged after it was saved")
    classes = payload.get("classes")
    if isinstance(classes, list):
        for name in classes:
            problem = label_problem(name)
            if problem is not None:
                raise ModelFileError(f"{path}: class {problem}")
    return payload


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not allowed")


def finite_or_none(x: float) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)
