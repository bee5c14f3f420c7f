"""Evaluation reports as Weka prints them (weka.classifiers.Evaluation, 3.6).

Definitions follow Weka's Evaluation.java:

* error measures over class probabilities: per instance the sum over the k classes of
  ``|p_i - actual_i|`` (or its square) divided by k, averaged over instances (RMSE is the
  square root of that mean); the relative errors divide by the same errors of the prior
  (the training class frequencies with one added to every count, Weka's Laplace prior);
* Kappa from the confusion matrix; TP rate = recall = correct / actual; FP rate = frames
  of other classes predicted as this one / frames of other classes; precision = correct /
  predicted; F-measure = 2PR / (P + R); a zero denominator gives 0, as in Weka;
* ROC area per class from the probability of that class (Mann-Whitney with ties counted
  half, which is the area under Weka's threshold curve); None without probabilities, or
  when a class has no positive or no negative instances (Weka prints "?");
* weighted averages weight each class by its number of actual instances.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class EvaluationReport:
    """All the figures of one evaluation; ``to_text()`` is Weka's layout, ``to_dict()`` JSON."""

    classes: list[str]
    confusion: np.ndarray  # (k, k) rows actual, columns predicted
    mae: float | None = None
    rmse: float | None = None
    rae: float | None = None  # percent
    rrse: float | None = None  # percent
    roc_area: list[float | None] = field(default_factory=list)
    left_out: dict[str, int] = field(default_factory=dict)  # actual labels the model lacks

    def __post_init__(self) -> None:
        self.confusion = np.asarray(self.confusion, dtype=np.float64)
        k = len(self.classes)
        if self.confusion.shape != (k, k):
            raise ValueError(f"confusion matrix has shape {self.confusion.shape}, expected ({k}, {k})")
        if not self.roc_area:
            self.roc_area = [None] * k

    # ------------------------------------------------------------ totals
    @property
    def total(self) -> int:
        return int(round(self.confusion.sum()))

    @property
    def correct(self) -> int:
        return int(round(np.trace(self.confusion)))

    @property
    def accuracy(self) -> float:
        return self.correct / self.total if self.total else 0.0

    @property
    def kappa(self) -> float:
        cm = self.confusion
        total = cm.sum()
        if total == 0:
            return 0.0
        observed = np.trace(cm) / total
        expected = (cm.sum(axis=0) * cm.sum(axis=1)).sum() / total**2
        return 1.0 if expected == 1 else float((observed - expected) / (1 - expected))

    # ------------------------------------------------------------ per class
    def per_class(self) -> list[dict[str, Any]]:
        cm = self.confusion
        actual = cm.sum(axis=1)
        predicted = cm.sum(axis=0)
        total = cm.sum()
        rows = []
        for i, name in enumerate(self.classes):
            tp = cm[i, i]
            fp = predicted[i] - tp
            negatives = total - actual[i]
            recall = tp / actual[i] if actual[i] else 0.0
            precision = tp / predicted[i] if predicted[i] else 0.0
            fp_rate = fp / negatives if negatives else 0.0
            f = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
            rows.append({"class": name, "tp_rate": float(recall), "fp_rate": float(fp_rate),
                         "precision": float(precision), "recall": float(recall),
                         "f_measure": float(f), "roc_area": self.roc_area[i],
                         "instances": int(round(actual[i]))})
        return rows

    def weighted_avg(self) -> dict[str, float | None]:
        rows = self.per_class()
        weights = self.confusion.sum(axis=1)
        total = weights.sum()
        out: dict[str, float | None] = {}
        for key in ("tp_rate", "fp_rate", "precision", "recall", "f_measure"):
            out[key] = float(sum(r[key] * w for r, w in zip(rows, weights, strict=True)) / total) if total else 0.0
        if all(r["roc_area"] is None for r in rows):
            out["roc_area"] = None
        else:
            out["roc_area"] = float(sum((r["roc_area"] or 0.0) * w for r, w in zip(rows, weights, strict=True))
                                    / total) if total else None
        return out

    # ------------------------------------------------------------ output
    def to_dict(self) -> dict[str, Any]:
        return {
            "classes": list(self.classes),
            "correct": self.correct,
            "incorrect": self.total - self.correct,
            "accuracy": self.accuracy,
            "kappa": self.kappa,
            "mean_absolute_error": self.mae,
            "root_mean_squared_error": self.rmse,
            "relative_absolute_error_percent": self.rae,
            "root_relative_squared_error_percent": self.rrse,
            "total": self.total,
            "per_class": self.per_class(),
            "weighted_avg": self.weighted_avg(),
            "confusion": self.confusion.astype(int).tolist(),
            "left_out": dict(self.left_out),
        }

    def to_text(self, title: str = "Error on test data") -> str:
        t = self.total
        wrong = t - self.correct
        pct = (lambda c: 100.0 * c / t) if t else (lambda c: 0.0)
        lines = [f"=== {title} ===", ""]
        lines.append(f"Correctly Classified Instances      {self.correct:8d}           "
                     f"{pct(self.correct):9.4f} %")
        lines.append(f"Incorrectly Classified Instances    {wrong:8d}           {pct(wrong):9.4f} %")
        lines.append(f"Kappa statistic                     {self.kappa:12.4f}")
        for name, value, unit in (("Mean absolute error", self.mae, ""),
                                  ("Root mean squared error", self.rmse, ""),
                                  ("Relative absolute error", self.rae, " %"),
                                  ("Root relative squared error", self.rrse, " %")):
            text = "?" if value is None else f"{value:.4f}"
            lines.append(f"{name:<36}{text:>12}{unit}")
        lines.append(f"Total Number of Instances           {t:8d}")
        if self.left_out:
            n = sum(self.left_out.values())
            names = ", ".join(f"{k} ({v})" for k, v in sorted(self.left_out.items()))
            lines.append(f"Left out: {n} frames with labels the model does not know: {names}")
        lines += ["", "=== Detailed Accuracy By Class ===", "",
                  "               TP Rate   FP Rate   Precision   Recall  F-Measure   ROC Area  Class"]

        def row(head: str, r: dict[str, Any], name: str) -> str:
            roc = "?" if r["roc_area"] is None else f"{r['roc_area']:.3f}"
            return (f"{head:<15}{r['tp_rate']:7.3f}   {r['fp_rate']:7.3f}   {r['precision']:9.3f}"
                    f"   {r['recall']:6.3f}  {r['f_measure']:9.3f}   {roc:>8}  {name}")

        for r in self.per_class():
            lines.append(row("", r, r["class"]))
        lines.append(row("Weighted Avg.", self.weighted_avg(), ""))
        lines += ["", "=== Confusion Matrix ===", ""]
        letters = [_short_id(i) for i in range(len(self.classes))]
        width = max([len(str(int(v))) for v in self.confusion.ravel()] + [len(x) for x in letters]
                    + [3]) + 1
        lines.append("".join(f"{x:>{width}}" for x in letters) + "   <-- classified as")
        for i, name in enumerate(self.classes):
            cells = "".join(f"{int(v):>{width}}" for v in self.confusion[i])
            lines.append(f"{cells} | {letters[i]:>{width - 1}} = {name}")
        return "\n".join(lines) + "\n"


def _short_id(i: int) -> str:
    """Weka's column letters: a..z, then ba, bb, ... (Utils's num2ShortID style)."""
    letters = "abcdefghijklmnopqrstuvwxyz"
    out = letters[i % 26]
    i //= 26
    while i:
        out = letters[i % 26] + out
        i //= 26
    return out


def report_from_confusion(confusion: Sequence[Sequence[float]] | np.ndarray,
                          classes: Sequence[str]) -> EvaluationReport:
    """A report from a confusion matrix alone (no probabilities: no errors, no ROC)."""
    return EvaluationReport(classes=list(classes), confusion=np.asarray(confusion, dtype=float))


def evaluate(actual: Sequence[str] | np.ndarray, proba: np.ndarray, classes: Sequence[str],
             train_counts: Sequence[float] | None = None) -> EvaluationReport:
    """Weka's report for predictions ``proba`` (n, k) of frames whose true labels are ``actual``.

    ``train_counts`` (frames per class in the training data) give the prior for the relative
    errors, as Weka's ``setPriors(train)``; without them the test set's own frequencies are
    used. Actual labels outside ``classes`` cannot be scored and are counted in ``left_out``.
    """
    classes = [str(c) for c in classes]
    index = {c: i for i, c in enumerate(classes)}
    actual = np.asarray(actual, dtype=object)
    proba = np.asarray(proba, dtype=np.float64)
    k = len(classes)
    if proba.shape != (len(actual), k):
        raise ValueError(f"probabilities have shape {proba.shape}, expected ({len(actual)}, {k})")
    known = np.array([a in index for a in actual], dtype=bool)
    left_out: dict[str, int] = {}
    for a in actual[~known]:
        left_out[str(a)] = left_out.get(str(a), 0) + 1
    y = np.array([index[a] for a in actual[known]], dtype=np.intp)
    p = proba[known]
    n = len(y)
    pred = np.argmax(p, axis=1) if n else np.zeros(0, dtype=np.intp)
    confusion = np.zeros((k, k))
    np.add.at(confusion, (y, pred), 1)
    if n == 0:
        return EvaluationReport(classes, confusion, left_out=left_out)
    onehot = np.zeros((n, k))
    onehot[np.arange(n), y] = 1.0
    prior = (np.asarray(train_counts, dtype=float) if train_counts is not None
             else onehot.sum(axis=0)) + 1.0
    prior = prior / prior.sum()
    mae = float(np.abs(p - onehot).sum(axis=1).mean() / k)
    rmse = float(np.sqrt(((p - onehot) ** 2).sum(axis=1).mean() / k))
    prior_mae = float(np.abs(prior[None] - onehot).sum(axis=1).mean() / k)
    prior_rmse = float(np.sqrt(((prior[None] - onehot) ** 2).sum(axis=1).mean() / k))
    roc = [_roc_area(p[:, i], y == i) for i in range(k)]
    return EvaluationReport(
        classes, confusion, mae=mae, rmse=rmse,
        rae=100.0 * mae / prior_mae if prior_mae else None,
        rrse=100.0 * rmse / prior_rmse if prior_rmse else None,
        roc_area=roc, left_out=left_out)


class StreamingEvaluation:
    """:func:`evaluate` over chunks of frames, in memory that does not grow with the scores.

    ``add(actual, proba)`` per chunk; ``report()`` gives the same report as ``evaluate`` on
    all the chunks at once. Kept: the confusion matrix, per frame the class index (int16)
    and the two per-frame error sums (float64, so the means are the very same numbers), and
    per class a table of distinct probability values with their positive and negative
    counts, from which the ROC area (Mann-Whitney with ties counted half) is exact: average
    ranks are half-integers, so their sums are exact in float64. A tree's probabilities
    take one value per leaf, so these tables stay small (at most the number of frames).
    """

    def __init__(self, classes: Sequence[str], train_counts: Sequence[float] | None = None,
                 ) -> None:
        self.classes = [str(c) for c in classes]
        self._index = {c: i for i, c in enumerate(self.classes)}
        self.train_counts = train_counts
        k = len(self.classes)
        self.confusion = np.zeros((k, k))
        self.left_out: dict[str, int] = {}
        self._y: list[np.ndarray] = []
        self._abs: list[np.ndarray] = []
        self._sq: list[np.ndarray] = []
        # per class: distinct scores (sorted), and their positive / negative counts
        self._roc: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = [
            (np.zeros(0), np.zeros(0, np.int64), np.zeros(0, np.int64)) for _ in range(k)]

    def add(self, actual: Sequence[str] | np.ndarray, proba: np.ndarray) -> None:
        """Score one chunk: true labels ``actual`` and probabilities ``proba`` (n, k)."""
        k = len(self.classes)
        actual = np.asarray(actual, dtype=object)
        proba = np.asarray(proba, dtype=np.float64)
        if proba.shape != (len(actual), k):
            raise ValueError(f"probabilities have shape {proba.shape}, expected ({len(actual)}, {k})")
        known = np.array([a in self._index for a in actual], dtype=bool)
        for a in actual[~known]:
            self.left_out[str(a)] = self.left_out.get(str(a), 0) + 1
        y = np.array([self._index[a] for a in actual[known]], dtype=np.intp)
        if not len(y):
            return
        p = proba[known]
        np.add.at(self.confusion, (y, np.argmax(p, axis=1)), 1)
        onehot = np.zeros((len(y), k))
        onehot[np.arange(len(y)), y] = 1.0
        self._y.append(y.astype(np.int16 if k < 2**15 else np.intp))
        self._abs.append(np.abs(p - onehot).sum(axis=1))
        self._sq.append(((p - onehot) ** 2).sum(axis=1))
        for i in range(k):
            values, inverse = np.unique(p[:, i], return_inverse=True)
            pos = np.bincount(inverse, weights=y == i, minlength=len(values)).astype(np.int64)
            neg = np.bincount(inverse, minlength=len(values)) - pos
            old_v, old_p, old_n = self._roc[i]
            merged, where = np.unique(np.concatenate([old_v, values]), return_inverse=True)
            mp = np.zeros(len(merged), np.int64)
            mn = np.zeros(len(merged), np.int64)
            np.add.at(mp, where, np.concatenate([old_p, pos]))
            np.add.at(mn, where, np.concatenate([old_n, neg]))
            self._roc[i] = (merged, mp, mn)

    def report(self) -> EvaluationReport:
        """The report of every chunk added so far (as :func:`evaluate` on all of them)."""
        classes, k = self.classes, len(self.classes)
        if not self._y:
            return EvaluationReport(classes, self.confusion.copy(), left_out=dict(self.left_out))
        y = np.concatenate(self._y).astype(np.intp)
        mae = float(np.concatenate(self._abs).mean() / k)
        rmse = float(np.sqrt(np.concatenate(self._sq).mean() / k))
        counts = np.bincount(y, minlength=k).astype(float)
        prior = (np.asarray(self.train_counts, dtype=float) if self.train_counts is not None
                 else counts) + 1.0
        prior = prior / prior.sum()
        eye = np.eye(k)  # each frame's prior error depends on its class only
        prior_mae = float(np.abs(prior[None] - eye).sum(axis=1)[y].mean() / k)
        prior_rmse = float(np.sqrt(((prior[None] - eye) ** 2).sum(axis=1)[y].mean() / k))
        roc = [_roc_area_counts(pos, neg) for _, pos, neg in self._roc]
        return EvaluationReport(
            classes, self.confusion.copy(), mae=mae, rmse=rmse,
            rae=100.0 * mae / prior_mae if prior_mae else None,
            rrse=100.0 * rmse / prior_rmse if prior_rmse else None,
            roc_area=roc, left_out=dict(self.left_out))


def _roc_area_counts(pos: np.ndarray, neg: np.ndarray) -> float | None:
    """``_roc_area`` from the positive and negative counts of each distinct score (sorted)."""
    n_pos, n_neg = int(pos.sum()), int(neg.sum())
    if n_pos == 0 or n_neg == 0:
        return None
    size = pos + neg
    start = np.cumsum(size) - size  # frames below each distinct score
    rank = start + (size + 1) / 2.0  # the average rank of its ties (a half-integer)
    return float(((rank * pos).sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


def _roc_area(score: np.ndarray, positive: np.ndarray) -> float | None:
    n_pos = int(positive.sum())
    n_neg = len(positive) - n_pos
    if n_pos == 0 or n_neg == 0:
        return None
    # average ranks (ties count half) from the distinct scores, as scipy.stats.rankdata
    # gives them: importing scipy.stats cost 0.5-1 s of CPU in every evaluate process
    _, where = np.unique(np.asarray(score), return_inverse=True)
    where = where.ravel()
    positive = np.asarray(positive, dtype=bool)
    pos = np.bincount(where[positive], minlength=where.max() + 1)
    neg = np.bincount(where[~positive], minlength=where.max() + 1)
    return _roc_area_counts(pos, neg)
