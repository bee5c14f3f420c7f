"""Weka-style evaluation: the thesis's printed figures from its confusion matrices, and the
probability-based errors on a hand-checked example."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import REFERENCE_DIR

from poseapp.learning.evaluation import evaluate, report_from_confusion

REFERENCE = REFERENCE_DIR / "thesis-results.json"


def _reference() -> dict:
    if not REFERENCE.exists():
        pytest.fail(f"thesis-results.json not found at {REFERENCE}")
    return json.loads(REFERENCE.read_text())


@pytest.mark.parametrize("model", ["M1_M2", "M3", "M4"])
def test_thesis_tables_are_reproduced_from_the_confusion_matrices(model):
    ref = _reference()
    data = ref["models"][model]
    report = report_from_confusion(data["confusion"], ref["classes"])
    assert report.total == 4791
    keys = ("tp_rate", "fp_rate", "precision", "recall", "f_measure")
    for row in report.per_class():
        expected = data["per_class"][row["class"]]
        for key in keys:
            assert round(row[key], 3) == pytest.approx(expected[key], abs=1e-9), (row["class"], key)
    weighted = report.weighted_avg()
    for key in keys:
        assert round(weighted[key], 3) == pytest.approx(data["weighted_avg"][key], abs=1e-9), key
    # without probabilities Weka's ROC area and errors cannot be computed
    assert weighted["roc_area"] is None and report.mae is None
    text = report.to_text()
    assert "<-- classified as" in text and "Weighted Avg." in text
    assert f"{round(100 * data['weighted_avg']['tp_rate'], 1):.1f}" in f"{100 * report.accuracy:.1f}"


def test_probability_errors_follow_weka():
    classes = ["A", "B"]
    actual = ["A", "A", "B", "B"]
    proba = np.array([[1.0, 0.0], [0.6, 0.4], [0.2, 0.8], [0.7, 0.3]])
    report = evaluate(actual, proba, classes, train_counts=[3, 1])
    # per instance: sum_k |p - onehot| / k
    assert report.mae == pytest.approx((0.0 + 0.4 + 0.2 + 0.7) / 4)
    assert report.rmse == pytest.approx(np.sqrt((0 + 0.16 + 0.04 + 0.49) / 4))
    prior = np.array([4, 2]) / 6  # Laplace: counts + 1
    prior_mae = (abs(prior[0] - 1) * 2 + abs(prior[0]) * 2) / 4
    assert report.rae == pytest.approx(100 * report.mae / prior_mae)
    assert report.confusion.tolist() == [[2, 0], [1, 1]]
    assert report.kappa == pytest.approx(0.5)
    # ROC area of A: scores of A for positives (1.0, 0.6) vs negatives (0.2, 0.7): 3 of 4 pairs
    assert report.per_class()[0]["roc_area"] == pytest.approx(0.75)
    d = report.to_dict()
    assert d["correct"] == 3 and d["incorrect"] == 1 and d["total"] == 4
    json.dumps(d)


def test_unknown_labels_are_left_out_not_miscounted():
    report = evaluate(["A", "C", "B"], np.array([[1, 0], [1, 0], [0, 1]]), ["A", "B"])
    assert report.total == 2 and report.left_out == {"C": 1}
    assert "Left out: 1 frames" in report.to_text()
