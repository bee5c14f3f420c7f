"""Untaught poses: the novelty model in the model file, evaluate's report, the live hook."""

from __future__ import annotations

import json

import numpy as np
import pytest
from builders import TURNED, synthetic_batch

from poseapp.cli import main
from poseapp.formats.jsonl import write_frames
from poseapp.learning.tree import ModelFileError, PoseModel
from poseapp.live.tracker import PoseTracker, TrackerSettings


@pytest.fixture(scope="module")
def model() -> PoseModel:
    return PoseModel().fit(synthetic_batch(TURNED[:2], 300, seed=1, wander=False))


def test_novelty_model_survives_the_model_file_and_is_validated(model, tmp_path):
    path = tmp_path / "m.json"
    model.save(path)
    loaded = PoseModel.load(path)
    x = model.features(synthetic_batch(TURNED, 50, seed=2))
    np.testing.assert_array_equal(loaded.untaught(x), model.untaught(x))
    doc = json.loads(path.read_text())
    doc["payload"]["novelty"]["scale"][0][0] = -1.0
    from poseapp.learning.modelfile import canonical_digest

    doc["sha256"] = canonical_digest(doc["payload"])
    path.write_text(json.dumps(doc))
    with pytest.raises(ModelFileError, match="novelty"):
        PoseModel.load(path)


def test_far_frames_are_untaught_and_taught_frames_are_not(model):
    taught = synthetic_batch(TURNED[:2], 100, seed=3, wander=False)
    x = model.features(taught)
    assert model.untaught(x).mean() < 0.02
    far = x.copy()
    far[:, :] = far[:, :] + 50.0 * model.novelty_.scale.max()
    assert model.untaught(far).all()


def test_evaluate_reports_untaught_frames(model, tmp_path, capsys):
    path = tmp_path / "m.json"
    model.save(path)
    frames = tmp_path / "all.jsonl"
    write_frames(frames, synthetic_batch(TURNED, 60, seed=4, wander=False))
    capsys.readouterr()
    assert main(["evaluate", "--model", str(path), str(frames), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["untaught"]["frames"] == 60  # the third label was never taught
    assert 0.0 <= report["untaught"]["rejected"] <= 1.0
    assert 0.0 <= report["rejected"] <= 0.05


def test_tracker_can_treat_untaught_frames_as_no_pose(model):
    import copy

    strict = copy.deepcopy(model)
    strict.novelty_.threshold = 1e-9  # every frame is far from what was taught
    batch = synthetic_batch(TURNED[:1], 60, seed=5, wander=False)
    cfg = TrackerSettings(reject_untaught=True, unknown_after=0.5)
    assert [e.label for e in PoseTracker(strict, cfg).update_batch(batch)] == ["UNKNOWN"]
    frames = [batch.frame(i) for i in range(len(batch))]
    live = PoseTracker(strict, cfg)
    assert [e.label for f in frames for e in live.update(f)] == ["UNKNOWN"]
    off = PoseTracker(strict, TrackerSettings(unknown_after=0.5)).update_batch(batch)
    assert [e.label for e in off] == [TURNED[0]]  # off by default: the tree's answer
