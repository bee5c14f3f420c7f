"""Model selection for the pose tree: grouped cross-validation folds and the pruning choice.

As ``sklearn.model_selection`` stands apart from ``sklearn.tree``: folds hold out whole
users, whole recording segments, or contiguous blocks of every segment (never shuffled
frames, which would leak neighbouring, nearly identical frames), and ``ccp_alpha`` is picked
from a fixed grid: the simplest tree whose accuracy is within half a standard error of the
best. The folds are our own (:func:`group_k_fold`, the same assignment as scikit-learn's
``GroupKFold``): importing scikit-learn for them cost 0.7-0.8 s in every training process.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

from poseapp.learning.tree.builder import grow_tree, presort_values, subset_sorted
from poseapp.learning.tree.pruning import pruned_leaf, pruned_nodes

__all__ = ["SAME_BODY_POSE", "ALPHA_GRID", "ESTIMATES", "SE_FRACTION", "assign_folds", "choose_alpha", "confusion_warnings",
           "default_groups", "group_k_fold", "same_pose_groups"]

#: Pairs of labels that are one and the same body pose (looking forward = turned forward).
SAME_BODY_POSE = {
    frozenset((f"{p}_TURNED_FORWARD", f"{p}_LOOKING_FORWARD")) for p in ("SIT", "STAND")
}
CONFUSION_WARNING_FRACTION = 0.30
CV_MAX_TRAIN = 30000  # frames per fold fit when choosing the pruning (keeps training linear)
CV_MAX_TEST = 30000
#: The pruning takes the simplest tree within this many standard errors of the best accuracy.
SE_FRACTION = 0.5
#: A fixed geometric grid; alpha is impurity per leaf, relative to the whole training set.
ALPHA_GRID = np.concatenate(([0.0], np.logspace(-5, -1, 17)))


def default_groups(labels: np.ndarray, users: np.ndarray | None = None,
                   n_folds: int = 3) -> tuple[np.ndarray, str]:
    """Cross-validation groups for labelled frames (in recording order) and how they were made.

    Three or more users: one group per user. Else, when every label was recorded in two or
    more separate segments (contiguous runs of one label): one group per segment. Else (one
    segment per label, the usual teaching session): every segment is cut into ``n_folds``
    contiguous blocks and block i of every segment forms group i.
    """
    labels = np.asarray(labels, dtype=object)
    n = len(labels)
    if users is not None and len(np.unique(users)) >= 3:
        return np.unique(users, return_inverse=True)[1], "by user"
    change = np.ones(n, dtype=bool)
    change[1:] = labels[1:] != labels[:-1]
    if users is not None:
        change[1:] |= users[1:] != users[:-1]
    segment = np.cumsum(change) - 1
    seg_labels = labels[change]
    _, per_label = np.unique(seg_labels.astype(str), return_counts=True)
    if n and per_label.min() >= 2:
        return segment, "by recording segment"
    starts = np.flatnonzero(change)
    lengths = np.diff(np.append(starts, n))
    pos_in_seg = np.arange(n) - np.repeat(starts, lengths)
    block = (pos_in_seg * n_folds) // np.repeat(lengths, lengths)
    return block.astype(np.int64), "by contiguous block of each segment"


def group_k_fold(groups: np.ndarray, n_splits: int) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """(train, test) row indices of ``n_splits`` folds that never split a group.

    scikit-learn's ``GroupKFold`` (not shuffled): the largest groups first, each into the
    fold with the fewest rows so far; the same folds, without importing scikit-learn.
    """
    unique, group_idx = np.unique(np.asarray(groups), return_inverse=True)
    if n_splits > len(unique):
        raise ValueError(f"cannot make {n_splits} folds of {len(unique)} groups")
    sizes = np.bincount(group_idx)
    order = np.argsort(sizes, kind="stable")[::-1]
    per_fold = np.zeros(n_splits)
    group_to_fold = np.zeros(len(unique), dtype=np.intp)
    for g in order:
        lightest = int(np.argmin(per_fold))
        per_fold[lightest] += sizes[g]
        group_to_fold[g] = lightest
    fold = group_to_fold[group_idx]
    for f in range(n_splits):
        yield np.flatnonzero(fold != f), np.flatnonzero(fold == f)


def assign_folds(groups: np.ndarray, y: np.ndarray, strategy: str,
                 n_folds: int = 3) -> np.ndarray:
    """Fold index of every frame, from its group, so that every fold still trains every
    label it can.

    Recording segments (several per label) are dealt out label by label, each to the fold
    holding the fewest frames of that label: a fold never holds out every segment of a
    label (scikit-learn's GroupKFold on segments did: with 18 labels recorded in turn by each
    person it held out all the segments of 6 labels per fold, and the estimate read 4 %).
    Users, given groups and blocks are folded as GroupKFold does.
    """
    groups = np.asarray(groups)
    unique, group_idx = np.unique(groups, return_inverse=True)
    n_splits = min(n_folds, len(unique))
    if n_splits < 2:
        return np.zeros(len(groups), dtype=np.intp)
    if strategy != "by recording segment":
        fold = np.zeros(len(groups), dtype=np.intp)
        for f, (_, test) in enumerate(group_k_fold(groups, n_splits)):
            fold[test] = f
        return fold
    y = np.asarray(y)
    sizes = np.bincount(group_idx)
    label_of = np.zeros(len(unique), dtype=np.intp)
    label_of[group_idx] = y  # a segment holds one label
    per_label = np.zeros((n_splits, int(y.max()) + 1 if len(y) else 1))
    per_fold = np.zeros(n_splits)
    group_to_fold = np.zeros(len(unique), dtype=np.intp)
    for g in np.lexsort((-sizes, label_of)):
        lab = label_of[g]
        f = int(np.lexsort((per_fold, per_label[:, lab]))[0])
        group_to_fold[g] = f
        per_label[f, lab] += sizes[g]
        per_fold[f] += sizes[g]
    return group_to_fold[group_idx]


#: What a cross-validated accuracy estimates, by how its folds were made.
ESTIMATES = {"by user": "other people",
             "by recording segment": "other recordings of the same people",
             "by contiguous block of each segment": "the same recording (not other people)",
             "by given groups": "the given groups"}


def same_pose_groups(classes: np.ndarray) -> np.ndarray:
    """Class index -> group index, one group for the labels of one body pose."""
    group = np.arange(len(classes))
    index = {str(c): i for i, c in enumerate(classes)}
    for pair in SAME_BODY_POSE:
        a, b = sorted(pair)
        if a in index and b in index:
            group[index[b]] = group[index[a]]
    return group


def confusion_warnings(confusion: np.ndarray, classes: Sequence[str],
                       fraction: float = CONFUSION_WARNING_FRACTION) -> list[dict[str, Any]]:
    """Pairs of labels the model cannot tell apart, as data with a sentence for the user."""
    confusion = np.asarray(confusion, dtype=float)
    rows = confusion.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(rows[:, None] > 0, confusion / rows[:, None], 0.0)
    out = []
    for a in range(len(classes)):
        for b in range(a + 1, len(classes)):
            if max(share[a, b], share[b, a]) <= fraction:
                continue
            # name first the label whose frames were mistaken more often
            if share[b, a] > share[a, b]:
                first, second, worst = b, a, share[b, a]
            else:
                first, second, worst = a, b, share[a, b]
            la, lb = classes[first], classes[second]
            if frozenset((la, lb)) in SAME_BODY_POSE:
                advice = ("they are the same body pose; teach one of them or make them look "
                          "different")
            else:
                advice = ("teach them again, holding each pose more clearly, or make them look "
                          "more different")
            message = (f"{la} and {lb} look the same to the model ({worst:.0%} of the {la} "
                       f"frames were mistaken for {lb} in cross-validation): {advice}")
            out.append({"kind": "confused_labels", "labels": [la, lb],
                        "fraction": round(float(worst), 4), "message": message})
    return out


def choose_alpha(x: np.ndarray, y: np.ndarray, k: int, groups: np.ndarray,
                 rng: np.random.Generator, group: np.ndarray, tolerance: float,
                 ccp_alpha: float | None = None, cv_folds: int = 3,
                 order: np.ndarray | None = None,
                 sorted_values: np.ndarray | None = None,
                 columns: np.ndarray | None = None) -> dict[str, Any]:
    """Pruning strength by grouped CV over a fixed grid of alphas: the largest alpha (the
    simplest tree) whose accuracy is within :data:`SE_FRACTION` (half) of a standard error of
    the best.

    Measured on the 18-pose ARFF of bench/vs_weka.py, 100k frames, 5 seeds of training and
    test people, folds by recording segment and by user (BENCHMARKS.md, j48fast section):
    one SE (the rule before) is 1.2-8 points with three folds and pruned `all` to 16 leaves,
    69.5-69.7 % on other people; the best accuracy alone gives `all` 70.6-72.8 % but grows
    `body` trees of up to 813 leaves when the folds are people; half an SE gives 71.5-72.9 %
    for `all`, the best `body` figures, and no tree above 38 leaves.
    ``ccp_alpha`` fixes it (the CV then only estimates the accuracy). Returns ``{"alpha",
    "cv"}`` where ``cv`` is None when fewer than two groups exist. ``order`` is
    ``presort(x)`` if the caller has it (each fold's order is then a subset of it), and
    ``sorted_values`` its sorted values (``presort_values``); ``columns`` is ``x`` transposed
    and contiguous, if the caller has it (the fold trees read their columns from it).
    """
    n_groups = len(np.unique(groups))
    if ccp_alpha is not None and n_groups < 2:
        return {"alpha": float(ccp_alpha), "cv": None}
    if n_groups < 2:
        return {"alpha": 0.0, "cv": None}
    alphas = ALPHA_GRID if ccp_alpha is None else np.array([float(ccp_alpha)])
    n_alpha = len(alphas)
    fold_acc = []
    predictions = np.full((n_alpha, len(y)), -1, dtype=np.intp)
    for train, test in group_k_fold(groups, min(cv_folds, n_groups)):
        train = train[_subsample(len(train), CV_MAX_TRAIN, rng)]
        test = test[_subsample(len(test), CV_MAX_TEST, rng)]
        # a label this fold's tree never saw cannot be scored (and must not read as confused)
        test = test[np.isin(y[test], np.unique(y[train]))]
        if len(test) == 0:
            continue
        if order is None:
            order, sorted_values = presort_values(x)
        fold_order, fold_values = subset_sorted(order, sorted_values, train)
        x_train = x[train] if columns is None else np.take(columns, train, axis=1).T
        arrays, risk = grow_tree(x_train, y[train], k, group, tolerance,
                                 order=fold_order, sorted_values=fold_values)
        leaf = arrays.apply(x[test])  # the full tree's leaves; each alpha cuts above them
        best_class = np.argmax(arrays.value, axis=1)
        accs = []
        for a, alpha in enumerate(alphas):
            prune = pruned_nodes(arrays, risk, alpha)
            pred = best_class[pruned_leaf(arrays, prune)[leaf]]
            predictions[a, test] = pred
            accs.append(float((pred == y[test]).mean()))
        fold_acc.append(accs)
    if not fold_acc:
        return {"alpha": 0.0 if ccp_alpha is None else float(ccp_alpha), "cv": None}
    fold_acc = np.array(fold_acc)  # (folds, alphas)
    scored = predictions[0] >= 0
    acc = np.array([(predictions[a, scored] == y[scored]).mean() for a in range(n_alpha)])
    best = int(np.argmax(acc))
    se = fold_acc[:, best].std(ddof=1) / np.sqrt(len(fold_acc)) if len(fold_acc) > 1 else 0.0
    ok = np.flatnonzero(acc >= acc[best] - SE_FRACTION * se)
    choice = int(ok.max())  # largest alpha = simplest tree within half an SE
    confusion = np.zeros((k, k), dtype=np.int64)
    np.add.at(confusion, (y[scored], predictions[choice, scored]), 1)
    return {"alpha": float(alphas[choice]), "cv": {
        "folds": len(fold_acc), "frames": int(scored.sum()),
        "accuracy": round(float(acc[choice]), 6),
        "accuracy_se": round(float(fold_acc[:, choice].std(ddof=1) / np.sqrt(len(fold_acc)))
                             if len(fold_acc) > 1 else 0.0, 6),
        "best_accuracy": round(float(acc[best]), 6),
        "labels_not_estimated": [int(c) for c in np.setdiff1d(np.unique(y), y[scored])],
        "confusion": confusion}}


def _subsample(n: int, limit: int, rng: np.random.Generator) -> np.ndarray:
    if n <= limit:
        return np.arange(n)
    return np.sort(rng.choice(n, size=limit, replace=False))
