"""Reference: the tree grower as it was before the sort-once builder (commit fd94ed3).

It re-sorts every feature at every node. Kept only so that tests can prove the optimised
:mod:`poseapp.learning.tree.builder` grows exactly the same trees with the same risks.
"""

from __future__ import annotations

import numpy as np

from poseapp.learning.modelfile import TreeArrays

__all__ = ["MIN_SAMPLES_LEAF", "SPLIT_GAIN_TOLERANCE", "MARGIN_QUANTILE", "grow_tree",
           "split_tolerance"]

#: C4.5's ``-M 2``: at least two frames on each side of a split.
MIN_SAMPLES_LEAF = 2
#: Splits whose information gain is within this fraction of the node's best are equally good;
#: among them the one with the widest margin is taken.
SPLIT_GAIN_TOLERANCE = 0.2
#: The margin ignores this fraction of outlying frames on each side of the threshold.
MARGIN_QUANTILE = 0.02
_COLUMN_BLOCK = 16  # features evaluated at once (bounds the memory of a node's sort)


def split_tolerance(feature_set: str) -> float:
    """The gain tolerance for a feature set: the margin choice is made for ``body``; the
    thesis's raw sets keep C4.5's plain best gain (their confidences and quaternion parts
    would win on margin by encoding occlusion, not pose)."""
    return SPLIT_GAIN_TOLERANCE if feature_set == "body" else 0.0


def grow_tree(x: np.ndarray, y: np.ndarray, k: int, group: np.ndarray | None = None,
              tolerance: float = SPLIT_GAIN_TOLERANCE) -> tuple[TreeArrays, np.ndarray]:
    """Grow the full C4.5-like tree; returns it and each node's pruning risk.

    Split search is C4.5's: per feature, the threshold with the largest information gain
    (entropy in bits; frames with a missing value do not count, and the gain is scaled by
    the fraction of frames that have the value). The choice *between* features is ours:
    one teacher's poses are usually separated perfectly by many features, most of them
    personal (how this teacher rests the arms, where the chair stood), so every split whose
    gain is within ``tolerance`` (a fraction) of the node's best is a candidate, and the
    candidate with the widest empty gap around its threshold, measured in units of the
    classes' own spread (pooled within-class standard deviation), wins. Such a split still
    holds when another person's values differ a little from the teacher's.

    ``group`` maps class index -> group index: labels of one body pose (TURNED_FORWARD and
    LOOKING_FORWARD) are one class for the split choice until a node holds nothing else, so
    the tree does not spend its top splits on telling apart what cannot be told apart.
    Missing values (NaN) go to the child with more frames, in training too, so that child's
    subtree learns to place such frames by the features they do have.

    Node indices are in creation order (children after their parent). The risk of a node
    is its entropy times its share of the frames (sklearn's cost-complexity measure).
    """
    n_all, d = x.shape
    group = np.arange(k) if group is None else np.asarray(group)
    count = np.arange(n_all + 1, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        clog = np.where(count > 0, count * np.log2(count), 0.0)  # c * log2(c), by count
    left_of: list[int] = []
    right_of: list[int] = []
    feature: list[int] = []
    threshold: list[float] = []
    nan_left: list[bool] = []
    values: list[np.ndarray] = []
    entropy: list[float] = []

    def new_node(rows: np.ndarray) -> int:
        counts = np.bincount(y[rows], minlength=k)
        n = len(rows)
        left_of.append(-1)
        right_of.append(-1)
        feature.append(-2)
        threshold.append(-2.0)
        nan_left.append(False)
        values.append(counts.astype(np.float64))
        entropy.append(max(float((clog[n] - clog[counts].sum()) / n), 0.0) if n else 0.0)
        return len(left_of) - 1

    stack = [(new_node(np.arange(n_all)), np.arange(n_all))]
    while stack:
        node, rows = stack.pop()
        n = len(rows)
        if entropy[node] <= 1e-12 or n < 2 * MIN_SAMPLES_LEAF:
            continue
        present = np.flatnonzero(values[node])
        labels = y[rows]
        if len(np.unique(group[present])) > 1:
            labels, present = group[labels], np.unique(group[present])
        split = _best_split(x[rows], labels, present, clog, tolerance)
        if split is None:
            continue
        j, thr, left_larger = split
        column = x[rows, j]
        go_left = (column <= thr) | (np.isnan(column) & left_larger)
        feature[node], threshold[node], nan_left[node] = j, thr, left_larger
        left, right = new_node(rows[go_left]), new_node(rows[~go_left])
        left_of[node], right_of[node] = left, right
        stack.append((right, rows[~go_left]))
        stack.append((left, rows[go_left]))
    tree = TreeArrays(np.array(left_of), np.array(right_of), np.array(feature),
                      np.array(threshold), np.array(nan_left, dtype=bool), np.array(values))
    frames = tree.value.sum(axis=1)
    return tree, np.array(entropy) * frames / frames[0]


def _best_split(xs: np.ndarray, labels: np.ndarray, present: np.ndarray, clog: np.ndarray,
                tolerance: float) -> tuple[int, float, bool] | None:
    """(feature, threshold, NaN goes left) of a node's chosen split, None if none helps."""
    n, d = xs.shape
    gains, cuts, sorted_cols, known = [], [], [], []
    for start in range(0, d, _COLUMN_BLOCK):
        block = xs[:, start : start + _COLUMN_BLOCK]
        cols = np.arange(block.shape[1])
        order = np.argsort(block, axis=0, kind="stable")  # NaN last
        vs = np.take_along_axis(block, order, 0)
        m = (~np.isnan(block)).sum(axis=0)
        ys = labels[order]
        last = np.maximum(m - 1, 0)
        s_left = np.zeros((n - 1, len(cols)))
        s_right = np.zeros((n - 1, len(cols)))
        s_known = np.zeros(len(cols))
        for cls in present:
            cum = np.cumsum(ys == cls, axis=0)
            total = cum[last, cols] * (m > 0)
            s_left += clog[cum[:-1]]
            s_right += clog[np.maximum(total - cum[:-1], 0)]
            s_known += clog[total]
        n_left = np.arange(1, n)[:, None]
        n_right = m[None, :] - n_left
        children = (clog[n_left] - s_left) + (clog[np.maximum(n_right, 0)] - s_right)
        gain = ((clog[m] - s_known) - children) / n  # C4.5: scaled by the known fraction
        with np.errstate(invalid="ignore"):
            ok = ((n_left >= MIN_SAMPLES_LEAF) & (n_right >= MIN_SAMPLES_LEAF)
                  & (vs[1:] > vs[:-1]))
        gain = np.where(ok, gain, -np.inf)
        pos = np.argmax(gain, axis=0)
        gains.append(gain[pos, cols])
        cuts.append(pos)
        sorted_cols += [vs[:, c] for c in cols]
        known += m.tolist()
    gain = np.concatenate(gains)
    cut = np.concatenate(cuts)
    if not np.isfinite(gain).any() or gain.max() <= 1e-9:
        return None
    best, best_margin = -1, -np.inf
    for j in np.flatnonzero(gain >= (1.0 - tolerance) * gain.max() - 1e-12):
        margin = _margin(sorted_cols[j][: known[j]], int(cut[j]) + 1, xs[:, j], labels)
        if margin > best_margin:
            best, best_margin = int(j), margin
    vs, i, m = sorted_cols[best], int(cut[best]), known[best]
    thr = 0.5 * (float(vs[i]) + float(vs[i + 1]))
    if thr >= vs[i + 1]:  # float rounding between neighbours
        thr = float(vs[i])
    return best, thr, bool(i + 1 >= m - i - 1)


def _margin(values: np.ndarray, n_left: int, column: np.ndarray, labels: np.ndarray) -> float:
    """Empty gap around a split (sorted known values, the first n_left go left), in units
    of the pooled within-class standard deviation of the feature at this node."""
    n_right = len(values) - n_left
    below = values[int(np.floor((n_left - 1) * (1.0 - MARGIN_QUANTILE)))]
    above = values[n_left + int(np.ceil((n_right - 1) * MARGIN_QUANTILE))]
    known = ~np.isnan(column)
    v, c = column[known].astype(np.float64), labels[known]
    counts = np.bincount(c)
    sums, squares = np.bincount(c, v), np.bincount(c, v * v)
    within = (squares - sums * sums / np.maximum(counts, 1)).sum()
    dof = max(len(v) - int((counts > 0).sum()), 1)
    return float(above - below) / (np.sqrt(max(within / dof, 0.0)) + 1e-9)
