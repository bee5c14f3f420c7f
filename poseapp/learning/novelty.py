"""Untaught poses: is a frame far from everything that was taught?

A decision tree always answers with one of its classes, even for a pose it never saw. The
novelty model keeps, per taught class, a robust centre (median) and spread (interquartile
range / 1.349, at least a tenth of the feature's overall spread) of every feature; a
frame's score is its largest distance from the centre of the class the tree gives it, in
those spreads, over the features it has (NaN features do not count). Frames scoring above
``threshold`` (a multiple of the 99.5th percentile of the training frames' own scores) are
"none of the taught poses" (UNKNOWN). It is plain arrays, stored as JSON in the model file.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np

#: The threshold is this multiple of the training frames' 99.5th-percentile score.
THRESHOLD_FACTOR = 2.0
_QUANTILE = 99.5


@contextmanager
def _quiet_nan_statistics() -> Iterator[None]:
    """All-missing feature columns are expected (position-only sources): no warnings."""
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


@dataclass
class NoveltyModel:
    center: np.ndarray  # (k, d)
    scale: np.ndarray  # (k, d), > 0
    threshold: float

    @classmethod
    def fit(cls, x: np.ndarray, y: np.ndarray, k: int, predicted: np.ndarray,
            factor: float = THRESHOLD_FACTOR) -> NoveltyModel:
        """From training features ``x``, class indices ``y`` and the tree's own answers."""
        x = np.asarray(x, dtype=np.float64)
        d = x.shape[1]
        with _quiet_nan_statistics():
            overall = np.nan_to_num(np.nanstd(x, axis=0), nan=1.0)
        floor = np.maximum(0.1 * overall, 1e-6)
        center = np.zeros((k, d))
        scale = np.tile(floor, (k, 1))
        for c in range(k):
            rows = x[y == c]
            if len(rows) == 0:
                continue
            with _quiet_nan_statistics():
                q1, med, q3 = np.nanpercentile(rows, [25, 50, 75], axis=0)
            center[c] = np.nan_to_num(med)
            scale[c] = np.maximum(np.nan_to_num((q3 - q1) / 1.349), floor)
        model = cls(center, scale, 1.0)
        own = model.score(x, predicted)
        own = own[np.isfinite(own)]
        base = float(np.percentile(own, _QUANTILE)) if len(own) else 1.0
        model.threshold = max(base, 1.0) * factor
        return model

    def score(self, x: np.ndarray, predicted: np.ndarray) -> np.ndarray:
        """Largest distance (in class spreads) of each row from its predicted class."""
        x = np.asarray(x, dtype=np.float64)
        z = np.abs(x - self.center[predicted]) / self.scale[predicted]
        z = np.where(np.isnan(z), 0.0, z)
        return z.max(axis=1) if z.shape[1] else np.zeros(len(x))

    def untaught(self, x: np.ndarray, predicted: np.ndarray) -> np.ndarray:
        return self.score(x, predicted) > self.threshold

    def to_json(self) -> dict[str, Any]:
        return {"center": self.center.tolist(), "scale": self.scale.tolist(),
                "threshold": float(self.threshold)}

    @classmethod
    def from_json(cls, data: Any, k: int, d: int) -> NoveltyModel:
        """Validate and rebuild; ValueError saying what is wrong."""
        if not isinstance(data, dict):
            raise ValueError("the novelty model is not an object")
        try:
            center = np.array(data.get("center"), dtype=np.float64)
            scale = np.array(data.get("scale"), dtype=np.float64)
            threshold = float(data.get("threshold"))
        except (TypeError, ValueError, OverflowError):
            raise ValueError("the novelty model holds a value of the wrong type") from None
        if center.shape != (k, d) or scale.shape != (k, d):
            raise ValueError(f"the novelty model's arrays are not ({k}, {d})")
        if (not np.isfinite(center).all() or not np.isfinite(scale).all() or (scale <= 0).any()
                or not np.isfinite(threshold) or threshold <= 0):
            raise ValueError("the novelty model's numbers must be finite (spreads positive)")
        return cls(center, scale, threshold)
