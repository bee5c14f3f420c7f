"""Against the real reference: Weka 3.6's J48 (Debian package weka) reads the ARFF that
``poseapp dataset export`` writes, trains on it, and its own evaluation figures equal the ones
poseapp's evaluation computes from J48's predicted class distributions."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from builders import synthetic_batch
from conftest import require, require_program

from poseapp.cli import main
from poseapp.events import ALL_LABELS
from poseapp.formats.jsonl import write_frames
from poseapp.learning.arff import read_arff
from poseapp.learning.evaluation import evaluate

WEKA_JAR = Path("/usr/share/java/weka.jar")


def _j48(java: str, *args: str) -> str:
    done = subprocess.run([java, "-Xmx512m", "-cp", str(WEKA_JAR), "weka.classifiers.trees.J48",
                           *args], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return done.stdout


@pytest.fixture(scope="module")
def arffs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("weka")
    train = synthetic_batch(ALL_LABELS, 40, seed=11, noise=0.03)
    test = synthetic_batch(ALL_LABELS, 25, seed=12, size=1.1, noise=0.03)
    write_frames(tmp / "train.jsonl", train)
    write_frames(tmp / "test.jsonl", test)
    for name in ("train", "test"):
        assert main(["dataset", "export", str(tmp / f"{name}.jsonl"), "-o",
                     str(tmp / f"{name}.arff"), "--features", "body"]) == 0
    return tmp / "train.arff", tmp / "test.arff"


def _figure(text: str, name: str) -> float:
    m = re.search(rf"^{name}\s+(-?[\d.]+)", text, re.M)
    assert m, f"{name} not in Weka's output"
    return float(m.group(1))


def test_j48_trains_on_our_arff_and_agrees_with_our_evaluation(arffs):
    java = require_program("java")
    require(WEKA_JAR.exists(), f"{WEKA_JAR} missing (Debian package: weka)")
    train, test = arffs
    out = _j48(java, "-t", str(train), "-T", str(test), "-i")
    assert "J48 pruned tree" in out and "Number of Leaves" in out
    test_part = out[out.index("=== Error on test data ==="):]
    assert _figure(test_part, "Total Number of Instances") == 18 * 25

    # J48's own predictions, as class distributions
    preds = _j48(java, "-t", str(train), "-T", str(test), "-p", "0", "-distribution")
    rows = [line.split() for line in preds.splitlines() if re.match(r"\s+\d+\s+\d+:", line)]
    assert len(rows) == 18 * 25
    data = read_arff(train)
    classes = list(data.attributes[-1].values)
    actual = [classes[int(r[1].split(":")[0]) - 1] for r in rows]
    proba = np.array([[float(v.lstrip("*")) for v in r[-1].split(",")] for r in rows])
    train_labels = data.columns[-1].tolist()
    report = evaluate(actual, proba, classes,
                      train_counts=[train_labels.count(c) for c in classes])

    assert _figure(test_part, "Correctly Classified Instances") == report.correct
    assert _figure(test_part, "Kappa statistic") == pytest.approx(report.kappa, abs=6e-5)
    # J48 prints its distributions rounded to 3 decimals, so allow for that
    assert _figure(test_part, "Mean absolute error") == pytest.approx(report.mae, abs=2e-4)
    assert _figure(test_part, "Root mean squared error") == pytest.approx(report.rmse, abs=2e-4)
    assert _figure(test_part, "Relative absolute error") == pytest.approx(report.rae, abs=0.05)
    assert _figure(test_part, "Root relative squared error") == pytest.approx(report.rrse,
                                                                              abs=0.05)
    detail = test_part[test_part.index("=== Detailed Accuracy By Class ==="):]
    ours = {r["class"]: r for r in report.per_class()}
    seen = 0
    for line in detail.splitlines():
        parts = line.split()
        if len(parts) == 7 and parts[-1] in ours:
            r = ours[parts[-1]]
            numbers = [float(v) if v != "?" else None for v in parts[:6]]
            for value, key in zip(numbers, ("tp_rate", "fp_rate", "precision", "recall",
                                            "f_measure", "roc_area"), strict=True):
                if value is None:
                    assert r[key] is None
                else:
                    assert value == pytest.approx(r[key], abs=6e-4), (parts[-1], key)
            seen += 1
    assert seen == len(classes)


def test_weka_reads_and_writes_back_our_quoting_of_awkward_names(tmp_path):
    """Names and nominal values with spaces, quotes, %, commas, braces, a newline, ESC, a
    tab, a backslash and a lone '?' survive poseapp -> Weka (AllFilter) -> poseapp."""
    from poseapp.learning.arff import write_arff

    java = require_program("java")
    require(WEKA_JAR.exists(), f"{WEKA_JAR} (Debian package weka) is not installed")
    labels = ["A B", "it's", 'say "hi"', "50%", "a,b", "{x}", "line\nbreak", "esc\x1b[2J",
              "tab\there", "back\\slash", "?", "plain"]
    x = np.arange(len(labels) * 2, dtype=np.float32).reshape(-1, 2)
    ours, theirs = tmp_path / "q.arff", tmp_path / "q_weka.arff"
    write_arff(ours, "rel name", ["f 1", "f'2"], x, labels, classes=labels)
    done = subprocess.run([java, "-Xmx256m", "-cp", str(WEKA_JAR), "weka.filters.AllFilter",
                           "-i", str(ours), "-o", str(theirs)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    for path in (ours, theirs):
        data = read_arff(path)
        assert data.names == ["f 1", "f'2", "class"]
        assert data.columns[-1].tolist() == labels
        assert data.attributes[-1].values == tuple(labels)
