"""`poseapp train` reads the columnar archives every other command reads (.npz, .parquet):
the tree learnt from the JSON Lines file (thresholds may differ in their last digits: the
archive keeps float32 joints, the JSON its rounded decimals), and a damaged archive refused in one line."""

from __future__ import annotations

import numpy as np
import pytest

from poseapp.cli import main
from poseapp.formats.columnar import write_archive
from poseapp.formats.jsonl import write_frames
from poseapp.learning.tree import PoseModel
from poseapp.sim.people import random_people
from poseapp.sim.recordings import simulate_batch


@pytest.fixture(scope="module")
def labelled():
    labels = ["STAND_TURNED_LEFT", "STAND_TURNED_FORWARD", "SIT_LOOKING_RIGHT"]
    batch = simulate_batch(random_people(1, seed=3), labels, seconds_per_pose=4.0, seed=2)
    return batch.select(batch.tracked & np.array([v is not None for v in batch.labels]))


@pytest.mark.parametrize("suffix", [".npz", ".parquet"])
def test_train_from_an_archive_gives_the_tree_of_the_jsonl(tmp_path, labelled, suffix):
    if suffix == ".parquet":
        pytest.importorskip("pyarrow", reason="Parquet needs poseapp[parquet] (pyarrow)")
    write_frames(tmp_path / "frames.jsonl", labelled)
    write_archive(tmp_path / f"frames{suffix}", labelled)
    assert main(["train", str(tmp_path / "frames.jsonl"), "-o", str(tmp_path / "a.json")]) == 0
    assert main(["train", str(tmp_path / f"frames{suffix}"), "-o", str(tmp_path / "b.json")]) == 0
    a, b = PoseModel.load(tmp_path / "a.json"), PoseModel.load(tmp_path / "b.json")
    assert sorted(b.classes_) == sorted(set(labelled.labels))
    agree = np.mean(a.predict(labelled) == b.predict(labelled))
    assert agree >= 0.99 and np.mean(b.predict(labelled) == np.array(labelled.labels)) >= 0.95


def test_train_refuses_a_damaged_archive_in_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"PK\x03\x04 not really a zip")
    assert main(["train", str(bad), "-o", str(tmp_path / "m.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.npz" in err and "Traceback" not in err
