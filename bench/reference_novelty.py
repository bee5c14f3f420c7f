"""The batch untaught check as the previous round (batch2, issue 14) computed it: frames
grouped by predicted class (a radix sort), the part columns gathered in that order as
float64, each group scored against its class with ``PosePartsModel.class_scores`` (angles,
asin and acos included), and the frames not clearly inside it scored against every class.
Kept for bench/live_latency.py, which times it side by side with today's bounds check and
checks that both give the same answers. Not used by poseapp itself."""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np

from poseapp.learning.novelty import PosePartsModel

_SURE_MARGIN = 1e-4


def one_class(model: PosePartsModel, c: int) -> PosePartsModel:
    """The model of class ``c`` alone, reading a table of just the part columns."""
    k = len(model.lo)
    cut = {f.name: getattr(model, f.name)[c : c + 1] for f in fields(model)
           if f.init and f.name != "index" and isinstance(getattr(model, f.name), np.ndarray)
           and getattr(model, f.name).shape[:1] == (k,)}
    return replace(model, index=np.arange(len(model.index)), **cut)


def untaught(model: PosePartsModel, x: np.ndarray, predicted: np.ndarray) -> np.ndarray:
    """``model.score(x) > model.threshold``, the batch2 way."""
    x = np.asarray(x)
    k = len(model.lo)
    predicted = np.asarray(predicted, dtype=np.intp)
    valid = (predicted >= 0) & (predicted < k)
    predicted = np.where(valid, predicted, k)
    order = np.argsort(predicted.astype(np.int16 if k < 2**15 else np.intp), kind="stable")
    bounds = np.concatenate(([0], np.cumsum(np.bincount(predicted, minlength=k + 1))))
    parts = x[order[:, None], model.index[None, :]].astype(np.float64)
    sure_sorted = np.zeros(len(x), dtype=bool)
    for c in range(k):
        r0, r1 = int(bounds[c]), int(bounds[c + 1])
        if r0 == r1:
            continue
        one = one_class(model, c).class_scores(parts[r0:r1])[:, 0]
        sure_sorted[r0:r1] = np.maximum(one, 0.0) <= model.threshold - _SURE_MARGIN
    sure = np.empty(len(x), dtype=bool)
    sure[order] = sure_sorted
    out = np.zeros(len(x), dtype=bool)
    rest = np.flatnonzero(~sure)
    if len(rest):
        out[rest] = model.score(x[rest]) > model.threshold
    return out
