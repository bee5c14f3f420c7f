"""The learning commands end to end on real files: dataset export, train, evaluate, model show."""

from __future__ import annotations

import json

import pytest
from builders import TURNED, synthetic_batch

from poseapp.cli import main
from poseapp.formats.jsonl import write_frames
from poseapp.learning.arff import read_arff
from poseapp.learning.tree import PoseModel


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cli")
    train = synthetic_batch(TURNED, 200, seed=21, wander=False)
    train.labels[:20] = None
    write_frames(tmp / "train.jsonl", train)
    write_frames(tmp / "test.jsonl.gz", synthetic_batch(TURNED, 100, seed=22, size=0.9))
    return tmp


def test_train_evaluate_show(files, capsys):
    model = files / "m.json"
    assert main(["train", str(files / "train.jsonl"), "-o", str(model), "--language", "en"]) == 0
    out = capsys.readouterr().out
    assert "Trained on 580 frames with the 'body' features." in out
    assert "Cross-validated accuracy" in out and f"Model saved to {model}" in out
    assert PoseModel.load(model).language == "en"

    assert main(["evaluate", "--model", str(model), str(files / "test.jsonl.gz")]) == 0
    out = capsys.readouterr().out
    assert "Correctly Classified Instances" in out and "<-- classified as" in out
    assert main(["evaluate", "--model", str(model), str(files / "test.jsonl.gz"), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["total"] == 300 and report["accuracy"] > 0.95

    dot = files / "tree.dot"
    assert main(["model", "show", str(model), "--dot", str(dot)]) == 0
    out = capsys.readouterr().out
    assert "Number of Leaves" in out and " <= " in out
    assert dot.read_text().startswith("digraph")


def test_export_then_train_on_the_arff(files, capsys):
    arff = files / "train.arff"
    assert main(["dataset", "export", str(files / "train.jsonl"), "-o", str(arff)]) == 0
    assert "Wrote 580 frames x 120 features (all)" in capsys.readouterr().out
    data = read_arff(arff)
    assert len(data) == 580 and data.names[-1] == "class"
    # an `all` table holds whole skeletons: any feature set can be trained from it
    model = files / "from_arff.json.gz"
    assert main(["train", str(arff), "--features", "body", "-o", str(model)]) == 0
    assert PoseModel.load(model).feature_set == "body"
    body = files / "body.csv"
    assert main(["dataset", "export", str(files / "train.jsonl"), "-o", str(body),
                 "--features", "body"]) == 0
    capsys.readouterr()
    assert main(["train", str(body), "--features", "all", "-o", str(model), "--force"]) == 2
    assert "holds the 'body' features only" in capsys.readouterr().err


def test_bad_input_is_one_clear_line(files, tmp_path, capsys):
    assert main(["train", str(tmp_path / "nope.jsonl"), "-o", str(tmp_path / "m.json")]) == 2
    assert "no such file" in capsys.readouterr().err
    broken = tmp_path / "broken.json"
    broken.write_text('{"format": "poseapp-model", "version": 1')
    assert main(["model", "show", str(broken)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("poseapp: ") and "truncated" in err and "Traceback" not in err
    assert main(["dataset", "export", str(files / "train.jsonl"), "-o",
                 str(tmp_path / "x.txt")]) == 2
    assert "must end in .arff or .csv" in capsys.readouterr().err
    weird = tmp_path / "weird.arff"
    weird.write_text("@relation r\n@attribute shoe numeric\n@attribute class {A,B}\n@data\n1,A\n")
    assert main(["train", str(weird), "-o", str(tmp_path / "m.json")]) == 2
    assert "not a poseapp feature set" in capsys.readouterr().err
