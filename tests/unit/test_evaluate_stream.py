"""`poseapp evaluate` streams frame files chunk by chunk: the report must be the very same
(text and --json, to the last bit of every float) as scoring all frames at once."""

from __future__ import annotations

import json

import numpy as np
import pytest

from poseapp.cli import main
from poseapp.cli.evaluate import _evaluate_loaded, evaluate_stream
from poseapp.learning.evaluation import StreamingEvaluation, evaluate


def _random_case(seed: int, n: int, k: int):
    rng = np.random.default_rng(seed)
    classes = [f"C{i}" for i in range(k)]
    # few distinct probability rows, as a tree's leaves give: many ties
    leaves = rng.dirichlet(np.ones(k), size=7)
    proba = leaves[rng.integers(0, 7, n)]
    actual = np.array([classes[i] for i in rng.integers(0, k, n)], dtype=object)
    actual[rng.random(n) < 0.05] = "NOT_TAUGHT"
    return classes, actual, proba


@pytest.mark.parametrize("chunk", [1, 13, 500, 10_000])
@pytest.mark.parametrize("train_counts", [None, [5, 0, 40, 7]])
def test_streaming_equals_all_at_once(chunk, train_counts):
    classes, actual, proba = _random_case(3, 2_000, 4)
    whole = evaluate(actual, proba, classes, train_counts=train_counts)
    scores = StreamingEvaluation(classes, train_counts=train_counts)
    for start in range(0, len(actual), chunk):
        scores.add(actual[start:start + chunk], proba[start:start + chunk])
    streamed = scores.report()
    assert streamed.to_dict() == whole.to_dict()  # exact, floats included
    assert streamed.to_text() == whole.to_text()
    assert all(r is not None for r in streamed.roc_area)


def test_continuous_scores_and_a_class_never_seen():
    rng = np.random.default_rng(8)
    classes = ["A", "B", "C"]
    proba = rng.dirichlet(np.ones(3), size=900)  # all distinct: the tables grow to n
    actual = np.array(["A", "B"] * 450, dtype=object)  # C never occurs: ROC "?"
    whole = evaluate(actual, proba, classes)
    scores = StreamingEvaluation(classes)
    for part in np.array_split(np.arange(900), 7):
        scores.add(actual[part], proba[part])
    assert scores.report().to_dict() == whole.to_dict()
    assert whole.roc_area[2] is None


def test_nothing_added_gives_an_empty_report():
    scores = StreamingEvaluation(["A", "B"])
    scores.add(np.array(["Z"], dtype=object), np.array([[0.5, 0.5]]))
    report = scores.report()
    assert report.total == 0 and report.left_out == {"Z": 1} and report.mae is None


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("evalstream")
    taught = "STAND_TURNED_LEFT,STAND_TURNED_FORWARD,SIT_POINTING_RIGHT"
    assert main(["simulate", "-o", str(tmp / "train.jsonl.gz"), "--labels", taught,
                 "--users", "2", "--seconds-per-pose", "3", "--seed", "1"]) == 0
    assert main(["train", str(tmp / "train.jsonl.gz"), "-o", str(tmp / "m.json")]) == 0
    assert main(["simulate", "-o", str(tmp / "a.jsonl"), "--all-labels", "--users", "2",
                 "--seconds-per-pose", "2", "--seed", "5", "--wander", "--glitches", "6"]) == 0
    assert main(["simulate", "-o", str(tmp / "b.jsonl.gz"), "--labels", taught, "--users", "1",
                 "--seconds-per-pose", "4", "--seed", "9", "--shuffle"]) == 0
    return tmp


@pytest.mark.parametrize("names", [["a.jsonl"], ["b.jsonl.gz"], ["a.jsonl", "b.jsonl.gz"]])
def test_cli_stream_matches_whole_file_report(sim, names, capsys):
    from poseapp.cli._common import load_model

    paths = [str(sim / n) for n in names]
    model = load_model(str(sim / "m.json"))
    counts = model.training_summary.get("frames_per_label") or {}
    train_counts = [counts.get(c, 0) for c in model.classes_]
    whole, whole_novelty = _evaluate_loaded(model, paths, train_counts)
    for chunk in (257, 50_000):
        report, novelty = evaluate_stream(model, paths, train_counts, chunk=chunk)
        assert report.to_dict() == whole.to_dict()
        assert report.to_text() == whole.to_text()
        assert novelty == whole_novelty
    if "a.jsonl" in names:  # poses the model was not taught are counted, not scored
        assert whole_novelty["untaught"]["frames"] > 0 and whole.left_out
    capsys.readouterr()
    assert main(["evaluate", "--model", str(sim / "m.json"), *paths, "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads(json.dumps({**whole.to_dict(), **whole_novelty}))


def test_columnar_archives_stream_to_the_same_report(sim, capsys):
    assert main(["frames", "convert", str(sim / "a.jsonl"), "-o", str(sim / "a.npz")]) == 0
    capsys.readouterr()
    reports = []
    for name in ("a.jsonl", "a.npz"):
        assert main(["evaluate", "--model", str(sim / "m.json"), str(sim / name), "--json"]) == 0
        reports.append(json.loads(capsys.readouterr().out))
    assert reports[0] == reports[1] and reports[0]["total"] > 0
