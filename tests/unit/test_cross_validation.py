"""Cross-validation that tracks the accuracy on other people, and says when it cannot."""

from __future__ import annotations

import numpy as np
import pytest

from poseapp.events import ALL_LABELS
from poseapp.learning.features import compute_features
from poseapp.learning.model_selection import assign_folds, default_groups
from poseapp.learning.tree import PoseModel
from poseapp.sim.people import random_people
from poseapp.sim.recordings import simulate_batch


def _labelled(batch):
    return batch.select(batch.tracked & np.array([v is not None for v in batch.labels]))


@pytest.fixture(scope="module")
def people():
    """Four people recording the 18 poses in turn (the order that fooled GroupKFold), and
    six other people to test on."""
    train = _labelled(simulate_batch(random_people(4, seed=30), ALL_LABELS, 2.0, wander=True,
                                     seed=30))
    test = _labelled(simulate_batch(random_people(6, seed=40), ALL_LABELS, 1.0, wander=True,
                                    seed=40))
    return train, test


def test_segment_folds_never_hold_out_a_whole_label():
    labels = np.tile(np.repeat(np.arange(18), 10), 4)  # 4 people x 18 poses in turn
    groups, how = default_groups(labels.astype(str).astype(object), None)
    assert how == "by recording segment"
    folds = assign_folds(groups, labels, how, 3)
    assert len(np.unique(folds)) == 3
    for f in range(3):
        assert set(labels[folds != f]) == set(range(18))  # every fold trains every label


def test_cv_tracks_the_accuracy_on_other_people(people):
    train, test = people
    x = compute_features("body", train)
    model = PoseModel().fit_features(x, train.labels, "body")  # no users: by segment
    cv = model.training_summary["cross_validation"]
    assert cv["grouping"] == "by recording segment"
    assert cv["estimates"] == "other recordings of the same people"
    other = float((model.predict(test) == test.labels).mean())
    assert abs(cv["accuracy"] - other) < 0.10, (cv["accuracy"], other)
    assert cv["labels_not_estimated"] == []
    confused = [w for w in model.training_summary["warnings"] if w["kind"] == "confused_labels"]
    assert all("same body pose" in w["message"] for w in confused)  # no false warnings


def test_a_label_taught_by_one_person_only_is_not_scored_nor_warned(people):
    train, _ = people
    lonely = "SIT_POINTING_LEFT"
    keep = (train.labels != lonely) | (train.user == train.user.min())
    sub = train.select(keep)
    model = PoseModel().fit(sub)  # 4 users: folds by user
    cv = model.training_summary["cross_validation"]
    assert cv["grouping"] == "by user" and cv["estimates"] == "other people"
    assert cv["labels_not_estimated"] == [lonely]
    kinds = {w["kind"]: w for w in model.training_summary["warnings"]}
    assert lonely in kinds["labels_not_estimated"]["message"]
    assert not any(lonely in w["labels"] for w in model.training_summary["warnings"]
                   if w["kind"] == "confused_labels")


def test_one_segment_per_label_says_the_estimate_is_for_the_same_recording():
    batch = _labelled(simulate_batch(random_people(1, seed=5), ALL_LABELS[:4], 3.0, seed=5))
    model = PoseModel().fit(batch)
    cv = model.training_summary["cross_validation"]
    assert cv["grouping"] == "by contiguous block of each segment"
    assert "not other people" in cv["estimates"]


def test_quick_tree_without_cross_validation_is_the_unpruned_tree():
    batch = _labelled(simulate_batch(random_people(1, seed=6), ALL_LABELS[:6], 2.0, seed=6))
    quick = PoseModel(cross_validate=False).fit(batch)
    assert quick.training_summary["cross_validation"] is None
    assert [w["kind"] for w in quick.training_summary["warnings"]] == ["not_cross_validated"]
    full = PoseModel(ccp_alpha=0.0).fit(batch)
    assert quick.describe(heading=False) == full.describe(heading=False)
    assert quick.describe().splitlines()[0] == (
        "poseapp decision tree (C4.5-like, unpruned first tree, not cross-validated yet)")
    assert full.describe().splitlines()[0] == "poseapp decision tree (C4.5-like, unpruned, cross-validated)"
