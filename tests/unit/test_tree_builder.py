"""The tree builder, pruning, export and grouped folds, checked against references."""

from __future__ import annotations

import numpy as np
import pytest
import reference_tree
from builders import TURNED, synthetic_batch

from poseapp.events import ALL_LABELS
from poseapp.learning.features import compute_features
from poseapp.learning.model_selection import ALPHA_GRID, group_k_fold, same_pose_groups
from poseapp.learning.modelfile import TreeArrays
from poseapp.learning.tree.builder import (
    J48_CHOICE,
    grow_tree,
    presort_values,
    split_tolerance,
    subset_sorted,
)
from poseapp.learning.tree.export import export_text
from poseapp.learning.tree.pruning import compact, pruned_nodes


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
    from poseapp.sim.people import random_people
    from poseapp.sim.recordings import simulate_batch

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


@pytest.mark.parametrize("case", list(_datasets()), ids=lambda c: c[0])
def test_growing_for_a_pruning_strength_gives_the_same_pruned_tree(case):
    """``grow_tree(alpha=a)`` stops where pruning at ``a`` would cut anyway: once pruned,
    bit for bit the tree grown in full and pruned at ``a``."""
    _, x, y, group, tolerance = case
    k = int(y.max()) + 1
    full, risk = grow_tree(x, y, k, group, tolerance)
    alphas = np.unique(np.concatenate((ALPHA_GRID, np.sort(risk)[:: max(len(risk) // 8, 1)])))
    cut_short = 0
    for alpha in alphas:
        want = compact(full, pruned_nodes(full, risk, alpha))
        short, short_risk = grow_tree(x, y, k, group, tolerance, alpha=alpha)
        _same_tree(compact(short, pruned_nodes(short, short_risk, alpha)), want)
        assert short.n_nodes <= full.n_nodes
        cut_short += short.n_nodes < full.n_nodes
    assert cut_short > 0  # the early stop happened, or this proves nothing


@pytest.mark.parametrize("case", list(_datasets()), ids=lambda c: c[0])
def test_sorted_once_for_every_tree_gives_the_same_trees(case):
    """The sorted orders and values made once (``presort_values``, ``subset_sorted`` for a
    fold's rows) are numpy's stable sort of each column, and the trees grown from them (and
    from a transposed view of the matrix) are those grown from the matrix alone."""
    _, x, y, group, tolerance = case
    k = int(y.max()) + 1
    order, values = presort_values(x)
    want = np.argsort(x.T, axis=1, kind="stable")
    np.testing.assert_array_equal(order, want)
    np.testing.assert_array_equal(values, np.take_along_axis(x.T, want, axis=1))
    rows = np.flatnonzero(np.random.default_rng(1).random(len(y)) < 0.6)
    sub_order, sub_values = subset_sorted(order, values, rows)
    np.testing.assert_array_equal(sub_order, np.argsort(x[rows].T, axis=1, kind="stable"))
    np.testing.assert_array_equal(sub_values, np.take_along_axis(x[rows].T, sub_order, axis=1))
    columns = np.ascontiguousarray(x.T)
    for alpha in (0.0, 0.01):
        plain, plain_risk = grow_tree(x, y, k, group, tolerance, alpha=alpha)
        given, given_risk = grow_tree(columns.T, y, k, group, tolerance, order=order,
                                      sorted_values=values, alpha=alpha)
        _same_tree(given, plain)
        np.testing.assert_array_equal(given_risk, plain_risk)
    fold, _ = grow_tree(x[rows], y[rows], k, group, tolerance)
    _same_tree(grow_tree(x[rows], y[rows], k, group, tolerance, order=sub_order,
                         sorted_values=sub_values)[0], fold)


def _clog(c):
    c = np.asarray(c, dtype=np.float64)
    return float((c[c > 0] * np.log2(c[c > 0])).sum())


def _j48_node(x: np.ndarray, y: np.ndarray, k: int):
    """Weka's C45Split + C45ModelSelection on one node, written plainly (class counts by
    bincount at every cut): (feature, threshold) or None."""
    n, d = x.shape
    old = _clog(len(y)) - _clog(np.bincount(y, minlength=k))
    models = []
    for j in range(d):
        order = np.argsort(x[:, j], kind="stable")
        v, ys = x[order, j], y[order]
        min_split = 0.1 * n / k
        min_split = 2 if min_split <= 2 else min(min_split, 25)
        best, best_i, tried = -np.inf, -1, 0
        for i in range(n - 1):
            left = i + 1
            if not v[i + 1] - v[i] > 1e-5 or left < min_split or n - left < min_split:
                continue
            tried += 1
            new = sum(_clog(len(part)) - _clog(np.bincount(part, minlength=k))
                      for part in (ys[:left], ys[left:]))
            if (old - new) / n > best:
                best, best_i = (old - new) / n, i
        if tried == 0 or best - np.log2(tried) / n <= 0:
            continue
        gain = best - np.log2(tried) / n
        p = np.array([best_i + 1, n - best_i - 1]) / n
        ratio = gain / float(-(p * np.log2(p)).sum())
        models.append((j, gain, ratio, 0.5 * (float(v[best_i]) + float(v[best_i + 1]))))
    if not models:
        return None
    average = np.mean([g for _, g, _, _ in models])
    chosen, best_ratio = None, 0.0
    for j, gain, ratio, thr in models:
        if gain >= average - 1e-3 and ratio - best_ratio > 1e-6:
            chosen, best_ratio = (j, thr), ratio
    return chosen


def _j48_tree(x, y, k):
    if len(y) < 4 or len(np.unique(y)) == 1:
        return None
    split = _j48_node(x, y, k)
    if split is None:
        return None
    j, thr = split
    left = x[:, j] <= thr
    return (j, thr, _j48_tree(x[left], y[left], k), _j48_tree(x[~left], y[~left], k))


def _nested(tree: TreeArrays, node: int = 0):
    if tree.is_leaf[node]:
        return None
    return (int(tree.feature[node]), float(tree.threshold[node]),
            _nested(tree, int(tree.children_left[node])),
            _nested(tree, int(tree.children_right[node])))


@pytest.mark.parametrize("seed", range(4))
def test_the_j48_choice_grows_j48s_splits(seed):
    """``split="j48"`` takes Weka J48's split choice (gain ratio among the features of at
    least average penalised gain, J48's minimum frames per side); the builder's vectorised
    version grows the same tree as the plain one above."""
    rng = np.random.default_rng(seed)
    k, n = 4, 300 + 100 * seed
    y = rng.integers(0, k, n)
    x = rng.normal(size=(n, 6)) + np.outer(y, [0.0, 0.4, 1.0, 0.2, 0.0, 2.0])
    x[:, 4] *= 10.0  # a wide feature: gain ratio, not gain, decides against it
    x = x.astype(np.float32)
    assert split_tolerance("all", "j48") == split_tolerance("body", "j48") == J48_CHOICE
    assert split_tolerance("all") == 0.0
    tree, _ = grow_tree(x, y, k, None, J48_CHOICE)
    want = _j48_tree(x, y, k)
    assert want is not None and _nested(tree) == want
    plain, _ = grow_tree(x, y, k, None, 0.0)
    assert _nested(plain) != want  # the choice differs from the plain best gain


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


def test_train_split_j48_records_and_uses_the_choice(tmp_path):
    from poseapp.cli import main
    from poseapp.learning.arff import write_arff
    from poseapp.learning.features import feature_names
    from poseapp.learning.tree import PoseModel
    from poseapp.sim.people import random_people
    from poseapp.sim.recordings import simulate_batch

    batch = simulate_batch(random_people(2, seed=4), ALL_LABELS[:6], 2.0, wander=True, seed=4)
    batch = batch.select(batch.tracked & np.array([v is not None for v in batch.labels]))
    arff = tmp_path / "d.arff"
    write_arff(arff, "poses", feature_names("all"), compute_features("all", batch),
               batch.labels, sorted(ALL_LABELS))
    for split in ("auto", "j48"):
        assert main(["train", str(arff), "--features", "all", "--split", split,
                     "-o", str(tmp_path / f"{split}.json")]) == 0
    auto, j48 = (PoseModel.load(tmp_path / f"{s}.json") for s in ("auto", "j48"))
    assert "split" not in auto.training_summary and j48.training_summary["split"] == "j48"
    assert auto.describe() != j48.describe()
    with pytest.raises(ValueError, match="unknown split choice"):
        PoseModel(split="gini")


@pytest.mark.parametrize("split", ["auto", "j48"])
def test_both_training_steps_share_one_tree_and_equal_a_plain_fit(split):
    """``fit_stages`` grows the tree once for the quick tree and prunes it again after the
    cross-validation; ``fit`` grows only what its pruning keeps: the same trees either way."""
    from poseapp.learning.tree import PoseModel
    from poseapp.sim.people import random_people
    from poseapp.sim.recordings import simulate_batch

    batch = simulate_batch(random_people(3, seed=8), ALL_LABELS[:6], 2.0, wander=True, seed=8)
    quick, staged = PoseModel(split=split).fit_stages(batch)
    plain = PoseModel(split=split).fit(batch)
    assert quick.tree_.n_nodes > staged.tree_.n_nodes > 3  # the pruning did something
    _same_tree(staged.tree_, plain.tree_)
    assert staged.training_summary["ccp_alpha"] == plain.training_summary["ccp_alpha"] > 0
    _same_tree(quick.tree_, PoseModel(split=split, cross_validate=False).fit(batch).tree_)
