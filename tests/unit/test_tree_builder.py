"""The tree builder, pruning, export and grouped folds, checked against references."""

from __future__ import annotations

import numpy as np
import pytest
import reference_tree
from builders import TURNED, synthetic_batch

from poseapp.events import ALL_LABELS
from poseapp.learning.features import compute_features
from poseapp.learning.model_selection import group_k_fold, same_pose_groups
from poseapp.learning.modelfile import TreeArrays
from poseapp.learning.tree.builder import grow_tree, split_tolerance
from poseapp.learning.tree.export import export_text


def _datasets():
    rng = np.random.default_rng(5)
    missing = synthetic_batch(ALL_LABELS, 40, seed=11)
    missing.conf[::3, [5, 8, 11, 13]] = 0.0
    missing.pos[::3, [5, 8, 11, 13]] = 0.0  # lost: no position
    noisy = synthetic_batch(TURNED, 200, seed=6, noise=0.03)
    flip = rng.random(len(noisy)) < 0.15
    noisy.labels[flip] = rng.choice(TURNED, flip.sum())
    ties = rng.integers(0, 4, size=(600, 5)).astype(np.float32)  # many equal values
    ties[rng.random(ties.shape) < 0.1] = np.nan
    yield "ties", ties, rng.integers(0, 3, 600), None, 0.2
    yield "ties64", ties.astype(np.float64) * 0.1, rng.integers(0, 5, 600), None, 0.0
    from poseapp.sim.simulator import random_people, simulate_batch

    people = simulate_batch(random_people(3, seed=2), ALL_LABELS, 1.0, wander=True, seed=2)
    people = people.select(people.tracked & np.array([v is not None for v in people.labels]))
    classes, y = np.unique(people.labels.astype(str), return_inverse=True)
    yield "people/body", compute_features("body", people), y, same_pose_groups(classes), 0.2
    for name, batch in (("missing", missing), ("noisy", noisy),
                        ("all18", synthetic_batch(ALL_LABELS, 60, seed=3))):
        classes, y = np.unique(batch.labels.astype(str), return_inverse=True)
        for fs in ("body", "all"):
            yield f"{name}/{fs}", compute_features(fs, batch), y, same_pose_groups(classes), \
                split_tolerance(fs)


def _same_tree(a: TreeArrays, b: TreeArrays) -> None:
    np.testing.assert_array_equal(a.children_left, b.children_left)
    np.testing.assert_array_equal(a.children_right, b.children_right)
    np.testing.assert_array_equal(a.feature, b.feature)
    np.testing.assert_array_equal(a.threshold, b.threshold)
    np.testing.assert_array_equal(a.missing_go_to_left, b.missing_go_to_left)
    np.testing.assert_array_equal(a.value, b.value)


@pytest.mark.parametrize("case", list(_datasets()), ids=lambda c: c[0])
def test_builder_grows_the_reference_trees(case):
    _, x, y, group, tolerance = case
    k = int(y.max()) + 1
    tree, risk = grow_tree(x, y, k, group, tolerance)
    ref, ref_risk = reference_tree.grow_tree(x, y, k, group, tolerance)
    assert tree.n_nodes > 3
    _same_tree(tree, ref)
    np.testing.assert_allclose(risk, ref_risk, rtol=1e-12, atol=1e-15)


def test_own_group_folds_are_scikit_learns():
    from sklearn.model_selection import GroupKFold

    rng = np.random.default_rng(0)
    for n_groups, n_splits in ((3, 3), (7, 3), (20, 5), (4, 2)):
        groups = rng.integers(0, n_groups, 500)
        groups[:n_groups] = np.arange(n_groups)
        ours = list(group_k_fold(groups, n_splits))
        theirs = list(GroupKFold(n_splits=n_splits).split(groups, groups, groups))
        assert len(ours) == len(theirs)
        for (a_train, a_test), (b_train, b_test) in zip(ours, theirs, strict=True):
            np.testing.assert_array_equal(a_train, b_train)
            np.testing.assert_array_equal(a_test, b_test)
    with pytest.raises(ValueError, match="3 folds of 2 groups"):
        list(group_k_fold(np.array([1, 1, 2]), 3))


def test_training_does_not_import_scikit_learn():
    import subprocess
    import sys

    code = ("import sys; sys.path.insert(0, 'tests'); from builders import synthetic_batch, TURNED;"
            "from poseapp.learning.tree import PoseModel;"
            "PoseModel().fit(synthetic_batch(TURNED, 50, seed=1));"
            "print('sklearn' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"


def test_text_export_of_a_very_deep_tree_does_not_recurse():
    m = 6001  # a chain: each internal node has a leaf on the left
    left = np.full(m, -1)
    right = np.full(m, -1)
    internal = np.arange(0, m - 1, 2)
    left[internal], right[internal] = internal + 1, internal + 2
    feature = np.where(left >= 0, 0, -2)
    threshold = np.where(left >= 0, 1.0, -2.0)
    value = np.ones((m, 2))
    tree = TreeArrays(left, right, feature, threshold, np.zeros(m, bool), value)
    text = export_text(tree, ["f"], ["A", "B"])
    assert text.count("f <= 1") == len(internal)
    assert f"Number of Leaves  : \t{tree.n_leaves}" in text
