"""Growing the C4.5-like tree: C4.5's split search per feature, our margin rule between features.

This is the builder (as ``sklearn/tree/_tree.pyx``'s ``DepthFirstTreeBuilder``): frames and
integer class indices in, :class:`~poseapp.learning.modelfile.TreeArrays` plus each node's
pruning risk out. No labels, no feature names, no pruning choice (see ``pruning`` and
``poseapp.learning.model_selection``).
"""

from __future__ import annotations

import numpy as np

from poseapp.learning.modelfile import TreeArrays

__all__ = ["J48_CHOICE", "MIN_SAMPLES_LEAF", "SPLIT_CHOICES", "SPLIT_GAIN_TOLERANCE", "MARGIN_QUANTILE", "grow_tree", "presort",
           "presort_values", "split_tolerance", "subset_order", "subset_sorted"]

#: C4.5's ``-M 2``: at least two frames on each side of a split.
MIN_SAMPLES_LEAF = 2
#: Splits whose information gain is within this fraction of the node's best are equally good;
#: among them the one with the widest margin is taken.
SPLIT_GAIN_TOLERANCE = 0.2
#: The margin ignores this fraction of outlying frames on each side of the threshold.
MARGIN_QUANTILE = 0.02
_BLOCK_CELLS = 1 << 18  # frames x features evaluated at once (bounds a node's memory)
_MIN_BLOCK = 1
#: Fast gains (running sums) differ from C4.5's exact sums by far less than this (bits);
#: every split within it of a decision boundary is recomputed exactly.
_SLACK = 1e-7
#: Features whose fast gain is this far (bits) below the candidates' bound keep no near-best
#: cuts (they cannot be chosen; far more room than the fast gains' error).
_NEAR_ROOM = 1e-6


#: The ``tolerance`` that asks :func:`grow_tree` for J48's split choice (C4.5 release 8 as
#: Weka's ``C45Split`` / ``C45ModelSelection``) instead of ours.
J48_CHOICE = -1.0
#: How a tree chooses its splits: "auto" (ours, by feature set) or "j48" (Weka J48's).
SPLIT_CHOICES = ("auto", "j48")


def split_tolerance(feature_set: str, split: str = "auto") -> float:
    """The split choice for a feature set. ``auto``: our margin rule for ``body``, the plain
    best information gain for the thesis's raw sets (their confidences and quaternion parts
    would win on margin by encoding occlusion, not pose). ``j48``: Weka J48's choice
    (:data:`J48_CHOICE`) for any set.

    Measured (BENCHMARKS.md): on the 18-pose ARFF of bench/vs_weka.py J48's choice grows
    `all` trees 10 points more accurate on other people than the plain gain (80.2 against
    70.5 % unpruned; Weka's own unpruned J48 75.2 %); on the thesis's pilot protocol it
    fails with a trainer who stays in one place as J48 did in the thesis (D2: 56.9 %, the
    thesis 56.3 %), where the plain gain reaches 99.8 %. Neither is better everywhere, so
    ``auto`` keeps the plain gain and ``j48`` is a choice.
    """
    if split not in SPLIT_CHOICES:
        raise ValueError(f"unknown split choice {split!r}: choose one of {', '.join(SPLIT_CHOICES)}")
    if split == "j48":
        return J48_CHOICE
    return SPLIT_GAIN_TOLERANCE if feature_set == "body" else 0.0


def presort(x: np.ndarray) -> np.ndarray:
    """Each feature's stable sort order (d, n), NaN last: give it to :func:`grow_tree` (or
    :func:`subset_order` of it for a subset of the rows) to sort once for several trees.

    Each column is sorted by numpy's default (unstable, vectorised) argsort, 2-3x faster than
    its stable one, and only the runs of equal values (NaN included) are then put back in
    row order: exactly ``np.argsort(x.T, axis=1, kind="stable")``. A column with many ties
    (or constant) takes the stable sort directly."""
    return presort_values(x)[0]


def presort_values(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`presort` and the sorted values themselves (d, n): ``np.take_along_axis(x.T,
    order, axis=1)``, which the sort computes anyway and :func:`grow_tree` needs at its root
    (``sorted_values=``; 0.17 s on 100,000 x 120 when gathered again)."""
    xt = np.ascontiguousarray(np.asarray(x).T)
    d, n = xt.shape
    out = np.empty((d, n), dtype=_index_type(n))
    values = np.empty((d, n), dtype=xt.dtype)
    for j in range(d):
        column = xt[j]
        o = np.argsort(column)
        v = column[o]
        same = v[1:] == v[:-1]
        if n and np.isnan(v[-1]):  # NaN sorts last; the NaNs are one run of ties
            nan = np.isnan(v)
            same |= nan[1:] & nan[:-1]
        ties = int(np.count_nonzero(same))
        if ties > n // 16:
            o = np.argsort(column, kind="stable")
        elif ties:
            start = np.flatnonzero(same)
            in_run = np.zeros(n, dtype=bool)
            in_run[start] = True
            in_run[start + 1] = True
            pos = np.flatnonzero(in_run)
            run = np.cumsum(np.concatenate(([True], ~same[pos[1:] - 1])))
            o[pos] = o[pos][np.lexsort((o[pos], run))]
        out[j] = o
        if ties:  # put back in row order: equal values, but -0.0 and 0.0 may have moved
            np.take(column, o, out=values[j])
        else:
            values[j] = v
    return out, values


def subset_order(order: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The presorted order of ``x[rows]`` (``rows`` ascending) from that of ``x``."""
    return subset_sorted(order, None, rows)[0]


def subset_sorted(order: np.ndarray, values: np.ndarray | None,
                  rows: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """:func:`subset_order` and, when ``values`` (the sorted values of :func:`presort_values`)
    are given, the sorted values of ``x[rows]`` (the same selection of them)."""
    inside = np.zeros(order.shape[1], dtype=bool)
    inside[rows] = True
    local = np.full(order.shape[1], -1, dtype=order.dtype)
    local[rows] = np.arange(len(rows), dtype=order.dtype)
    at = np.flatnonzero(np.take(inside, order))  # np.take: faster than indexing by int32
    shape = (order.shape[0], len(rows))
    sub = np.take(local, np.take(order.ravel(), at)).reshape(shape)
    return sub, (None if values is None else np.take(values.ravel(), at).reshape(shape))


def _index_type(n: int) -> type:
    return np.int32 if n < 2**31 else np.intp


def grow_tree(x: np.ndarray, y: np.ndarray, k: int, group: np.ndarray | None = None,
              tolerance: float = SPLIT_GAIN_TOLERANCE,
              order: np.ndarray | None = None,
              alpha: float = 0.0,
              sorted_values: np.ndarray | None = None) -> tuple[TreeArrays, np.ndarray]:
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

    ``tolerance`` :data:`J48_CHOICE` (negative) takes Weka J48's choice instead, for the
    thesis's raw feature sets: per feature the cut of largest gain among those leaving at
    least min(25, max(2, 10 % of the known frames / classes)) frames on each side, and
    between values more than 1e-5 apart; that gain less log2(cuts tried) / frames; among the
    features whose gain is positive and at least the average, the largest gain ratio.
    (Not J48's: missing values still go to the larger child, and the threshold stays the
    midpoint, where J48 moves it down to a training value.)

    ``order`` is :func:`presort` of ``x`` when the caller has it already, and
    ``sorted_values`` (with ``order`` only) its sorted values (:func:`presort_values`).

    ``alpha``: the cost-complexity pruning the tree is for. A node whose risk is at most
    ``alpha`` is cut back to a leaf by that pruning whatever grows below it (its subtree
    costs at least two leaves, 2 alpha, against its own risk + alpha), so it is not split;
    nor is a node whose best split's children cannot cost less than its own risk + alpha
    (each costs at least min(its risk + alpha, 2 alpha): :func:`_pruned_anyway`):
    ``compact(tree, pruned_nodes(tree, risk, alpha))`` is the same tree as with ``alpha=0``,
    grown for a fraction of the time when the pruning is strong. 0 grows the full tree.

    Node indices are in creation order (children after their parent). The risk of a node
    is its entropy times its share of the frames (sklearn's cost-complexity measure).

    Speed: every feature is sorted once (stable, NaN last); a split partitions each sorted
    order stably, so a child's order is exactly the stable sort of its own frames (no
    re-sorting per node). The gains of all thresholds come from running sums of per-class
    entropy steps in a few vectorised passes (not one pass per class); the few splits whose
    choice could depend on the last bits are recomputed with C4.5's exact per-class sums, so
    the trees are bit for bit those of the straightforward grower (``tests/unit/
    reference_tree.py``; a test compares them).
    """
    x = np.asarray(x)
    n_all, d = x.shape
    y = np.asarray(y, dtype=np.intp)
    group = np.arange(k) if group is None else np.asarray(group)
    small = np.int8 if k < 128 else (np.int16 if k < 32768 else np.intp)  # radix-sortable
    y_small = y.astype(small)
    y_group = group[y].astype(small)
    count = np.arange(n_all + 2, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        clog = np.where(count > 0, count * np.log2(count), 0.0)  # c * log2(c), by count
    step = np.diff(clog)  # step[c] = clog[c + 1] - clog[c]
    xt = np.ascontiguousarray(x.T)  # (d, n): one feature per row
    index_type = _index_type(n_all)
    is_left = np.zeros(n_all, dtype=bool)
    left_of: list[int] = []
    right_of: list[int] = []
    feature: list[int] = []
    threshold: list[float] = []
    nan_left: list[bool] = []
    values: list[np.ndarray] = []
    entropy: list[float] = []

    def new_node(rows: np.ndarray) -> int:
        counts = np.bincount(np.take(y, rows), minlength=k)
        n = len(rows)
        left_of.append(-1)
        right_of.append(-1)
        feature.append(-2)
        threshold.append(-2.0)
        nan_left.append(False)
        values.append(counts.astype(np.float64))
        entropy.append(max(float((clog[n] - clog[counts].sum()) / n), 0.0) if n else 0.0)
        return len(left_of) - 1

    root_rows = np.arange(n_all, dtype=index_type)
    if order is None:
        root_order, sorted_values = presort_values(x)
    else:
        root_order = order.astype(index_type, copy=False)
    # features with one known value cannot split anything: left out before gathering
    root_active = np.arange(d)
    if n_all:
        known = n_all - np.isnan(xt).sum(axis=1)
        first = xt[root_active, root_order[:, 0]]
        last = xt[root_active, root_order[root_active, np.maximum(known - 1, 0)]]
        varies = first != last  # False also where the first value is NaN
        if not varies.all():
            root_active = root_active[varies]
            root_order = root_order[varies]
    if sorted_values is None:
        root_sorted = np.take_along_axis(xt[root_active], root_order, axis=1)
    else:
        root_sorted = sorted_values if len(root_active) == d else sorted_values[root_active]
    del sorted_values

    def searched(node: int) -> bool:
        """Whether a node's split is looked for (else it is a leaf, known from its counts:
        its sorted orders are then never made)."""
        n = len_of[node]
        if entropy[node] <= 1e-12 or n < 2 * MIN_SAMPLES_LEAF:
            return False
        return not (alpha > 0 and entropy[node] * float(n) / float(n_all) <= alpha)  # risk

    len_of: list[int] = []
    stack = [(new_node(root_rows), root_rows, root_order, root_sorted, root_active)]
    len_of.append(n_all)
    if not searched(0):
        stack = []
    while stack:
        node, rows, order, sorted_x, active = stack.pop()
        n = len(rows)
        # A feature with one known value here (NaN sorts last) cannot split this node or
        # any below it: it is dropped from the sorted orders the children inherit.
        last = sorted_x[:, -1]
        if np.isnan(last).any():
            known = n - np.isnan(sorted_x).sum(axis=1)
            last = sorted_x[np.arange(len(active)), np.maximum(known - 1, 0)]
        varies = sorted_x[:, 0] != last  # False also where the first value is NaN
        if not varies.all():
            if not varies.any():
                continue
            order, sorted_x, active = order[varies], sorted_x[varies], active[varies]
        present = np.flatnonzero(values[node])
        labels = y_small
        if len(np.unique(group[present])) > 1:
            labels, present = y_group, np.unique(group[present])
        split = _best_split(xt, rows, order, sorted_x, active, labels, present, k, clog, step,
                            tolerance, c45=tolerance < 0, n_classes=k)
        if split is None:
            continue
        j, thr, left_larger = split
        j = int(active[j])
        column = np.take(xt[j], rows)
        go_left = (column <= thr) | (np.isnan(column) & left_larger)
        rows_left, rows_right = rows[go_left], rows[~go_left]
        if alpha > 0 and _pruned_anyway(entropy[node] * float(n) / float(n_all),
                                        [_risk(y, side, k, clog, n_all)
                                         for side in (rows_left, rows_right)], alpha):
            continue  # the pruning at alpha cuts this node back to a leaf anyway
        feature[node], threshold[node], nan_left[node] = j, thr, left_larger
        sides = []
        for side_rows in (rows_left, rows_right):
            child = new_node(side_rows)
            len_of.append(len(side_rows))
            sides.append((child, side_rows, searched(child)))
        left_of[node], right_of[node] = sides[0][0], sides[1][0]
        if not (sides[0][2] or sides[1][2]):
            continue  # two leaves: no sorted orders to split
        is_left[rows_left] = True
        mask = np.take(is_left, order).ravel()
        is_left[rows_left] = False
        # the positions of each side once, then np.take of both flat arrays: 1.3x faster
        # than np.compress of each (which finds the positions again), 3x faster than
        # boolean indexing in 2-D
        flat_order, flat_sorted = order.ravel(), sorted_x.ravel()
        children = []
        for (child, side_rows, search), side in zip(sides, (mask, None), strict=True):
            if not search:
                continue
            at = np.flatnonzero(~mask if side is None else side)
            shape = (len(active), len(side_rows))
            children.append((child, side_rows, np.take(flat_order, at).reshape(shape),
                             np.take(flat_sorted, at).reshape(shape), active))
            del at
        del order, sorted_x, mask, flat_order, flat_sorted
        stack += children[::-1]
    tree = TreeArrays(np.array(left_of), np.array(right_of), np.array(feature),
                      np.array(threshold), np.array(nan_left, dtype=bool), np.array(values))
    frames = tree.value.sum(axis=1)
    return tree, np.array(entropy) * frames / frames[0]


def _risk(y: np.ndarray, rows: np.ndarray, k: int, clog: np.ndarray, n_all: int) -> float:
    """A node's pruning risk, computed as :func:`grow_tree` computes it for its nodes."""
    counts = np.bincount(y[rows], minlength=k)
    n = len(rows)
    entropy = max(float((clog[n] - clog[counts].sum()) / n), 0.0) if n else 0.0
    return entropy * float(n) / float(n_all)


def _pruned_anyway(risk: float, children: list[float], alpha: float) -> bool:
    """Whether pruning at ``alpha`` cuts a node back to a leaf whatever grows below its
    split into children of these risks: a child costs at least min(its risk + alpha,
    2 alpha) (as a leaf, or as two leaves or more), so the node is cut when its own risk +
    alpha is at most their sum (``pruning.pruned_nodes`` cuts at <=). True also for any
    larger alpha (each child's bound grows at least as fast)."""
    return risk + alpha <= sum(min(r + alpha, 2 * alpha) for r in children)


def _best_split(xt: np.ndarray, rows: np.ndarray, order: np.ndarray, sorted_x: np.ndarray,
                active: np.ndarray, labels: np.ndarray, present: np.ndarray, k: int, clog: np.ndarray,
                step: np.ndarray, tolerance: float, c45: bool = False,
                n_classes: int = 0) -> tuple[int, float, bool] | None:
    """(feature, threshold, NaN goes left) of a node's chosen split, None if none helps.

    ``c45``: J48's choice instead of ours (:func:`_c45_choice`).

    ``order[j]`` holds the node's rows sorted by feature ``active[j]`` and ``sorted_x[j]``
    their values; the returned feature is j (a row of ``order``); ``labels`` (small ints) are
    indexed by row.
    """
    d, n = order.shape
    fast = np.full(d, -np.inf)  # best fast gain per feature
    # per feature that can still matter (its fast gain near the candidates'): its cut
    # positions within _SLACK of its best; the first of them and how many, per feature
    near: dict[int, np.ndarray] = {}
    near_first = np.zeros(d, dtype=np.intp)
    near_count = np.zeros(d, dtype=np.intp)
    running_top = -np.inf
    known = np.zeros(d, dtype=np.intp)
    block = int(np.clip(_BLOCK_CELLS // max(n, 1), _MIN_BLOCK, d))
    node_counts = np.bincount(labels[rows], minlength=k)
    n_left = np.arange(1, n)
    # in class order (classes ascending, stable): each frame's class and rank within it
    class_of = np.repeat(np.arange(k), node_counts)
    rank = np.arange(n) - np.repeat(np.cumsum(node_counts) - node_counts, node_counts)
    moved = step[rank] - step[np.maximum(node_counts[class_of] - rank - 1, 0)]
    c45_gain = np.full(d, -np.inf)  # with c45: J48's penalised gain and best cut per feature
    c45_cut = np.zeros(d, dtype=np.intp)
    for start in range(0, d, block):
        stop = min(start + block, d)
        o = order[start:stop]
        b = stop - start
        vs = sorted_x[start:stop]  # (b, n) sorted values
        ys = np.take(labels, o)  # (b, n) class of each sorted frame
        m = np.full(b, n, dtype=np.intp)  # known values per feature (NaN sorted last)
        for jj in np.flatnonzero(np.isnan(vs[:, -1])):
            m[jj] = n - int(np.isnan(vs[jj]).sum())
        known[start:stop] = m
        # counts per class, of all frames and of the known ones (NaN sorted last)
        counts = np.broadcast_to(node_counts, (b, k))
        total = counts.copy()
        partial = np.flatnonzero(m < n)
        for jj in partial:
            total[jj] -= np.bincount(ys[jj, m[jj]:], minlength=k)
        # Moving frame i (class c, rank r among the earlier frames of c) from right to left
        # changes sum_c clog(left_c) + sum_c clog(right_c) by step[r] - step[total_c - r - 1];
        # the ranks come from one stable (radix) sort of the classes of each column. In that
        # class order the steps are the same for every feature without missing values
        # (``moved``, once per node); a feature with some has its own known totals.
        # row by row: 2.6 instead of 3.0 ns a frame for the sort, 2.1 instead of 2.9 for
        # the scatter (a row view indexed in 1-D)
        by_class = np.empty((b, n), dtype=np.intp)
        delta = np.empty((b, n))
        for jj in range(b):
            by_class[jj] = np.argsort(ys[jj], kind="stable")
            delta[jj][by_class[jj]] = moved
        for jj in partial:
            after = total[jj][class_of] - rank - 1
            delta[jj][by_class[jj]] = step[rank] - step[np.maximum(after, 0)]
        # n * gain = clog(m) - clog(n_left) - clog(n_right) + the running sum of the steps
        score = np.cumsum(delta, axis=1, out=delta)[:, :-1]  # in place: one pass less
        if len(partial):
            score += clog[m][:, None] - clog[n_left][None, :]
            score -= clog[np.maximum(m[:, None] - n_left[None, :], 0)]
        else:
            score += (clog[n] - clog[n_left] - clog[n - n_left])[None, :]
        if c45:
            c45_gain[start:stop], c45_cut[start:stop] = _c45_gains(score, vs, m, n, n_classes)
            continue
        # equal neighbours cannot be cut apart (NaN neighbours are past m - 2, cut below)
        np.copyto(score, -np.inf, where=vs[:, 1:] <= vs[:, :-1])
        score[:, : MIN_SAMPLES_LEAF - 1] = -np.inf
        if len(partial):
            for jj in range(b):
                score[jj, max(int(m[jj]) - MIN_SAMPLES_LEAF, 0):] = -np.inf
        else:
            score[:, max(n - MIN_SAMPLES_LEAF, 0):] = -np.inf
        best = score.max(axis=1) if n > 1 else np.full(b, -np.inf)
        fast[start:stop] = best / n
        # The near-best cuts are needed only for features that can be candidates or decide
        # the boundary: their gain is within a few _SLACK of (1 - tolerance) x the node's
        # best. The best so far only grows, so skipping below its bound (with room to spare)
        # skips no feature the choice below reads.
        running_top = max(running_top, float(fast[start:stop].max()))
        if np.isfinite(running_top):
            bound = min((1.0 - tolerance) * running_top, running_top) - 1e-12 - _NEAR_ROOM
            keep = np.flatnonzero(fast[start:stop] >= bound)
        else:
            keep = np.arange(0)
        if len(keep):
            floor = np.where(np.isfinite(best[keep]), best[keep] - _SLACK * n, np.inf)
            col, pos = np.nonzero(score[keep] >= floor[:, None])
            bounds = np.searchsorted(col, np.arange(len(keep) + 1))
            for i, jj in enumerate(keep.tolist()):
                p = pos[bounds[i]:bounds[i + 1]]
                near[start + jj] = p
                near_count[start + jj] = len(p)
                if len(p):
                    near_first[start + jj] = p[0]
    if c45:
        return _c45_choice(c45_gain, c45_cut, sorted_x, known, n)
    if not np.isfinite(fast).any() or fast.max() <= 1e-9 - _SLACK:
        return None
    top = fast.max()
    # Exact gains (C4.5's per-class sums, as the reference grower) only where the choice
    # could turn on the last bits: a feature near the candidate boundary (then also the top
    # ones, which set the boundary), near the no-split limit, or with several near-best cuts.
    boundary = (1.0 - tolerance) * top - 1e-12
    ambiguous = np.abs(fast - boundary) <= 3 * _SLACK
    exact = fast.copy()
    cut = near_first.copy()
    redo = ambiguous | ((near_count > 1) & (fast > boundary))
    if ambiguous.any() or top <= 1e-9 + 3 * _SLACK:
        redo |= fast >= top - 3 * _SLACK
    redo_at = np.flatnonzero(redo)
    for j, (gain, at) in zip(redo_at, _exact_gains(labels, order, redo_at, near, known, n,
                                                   present, k, clog), strict=True):
        exact[j], cut[j] = gain, at
    g = exact.max()
    if not np.isfinite(g) or g <= 1e-9:
        return None
    best_j, best_margin = -1, -np.inf
    candidates = np.flatnonzero(exact >= (1.0 - tolerance) * g - 1e-12)
    for j, margin in zip(candidates, _margins(sorted_x, cut, known, xt, active, rows, labels,
                                              candidates), strict=True):
        if margin > best_margin:
            best_j, best_margin = int(j), margin
    vs, i, m = sorted_x[best_j], int(cut[best_j]), int(known[best_j])
    thr = 0.5 * (float(vs[i]) + float(vs[i + 1]))
    if thr >= vs[i + 1]:  # float rounding between neighbours
        thr = float(vs[i])
    return best_j, thr, bool(i + 1 >= m - i - 1)


#: J48's largest minimum of frames on each side of a numeric split, and its tolerances.
C45_MAX_MIN_SPLIT = 25
_C45_EQUAL = 1e-5  # values closer than this are not cut apart
_C45_AVERAGE_SLACK = 1e-3  # "infoGain >= averageInfoGain - 1e-3"
_C45_SMALL = 1e-6  # Weka's Utils.gr / Utils.eq


def _c45_gains(score: np.ndarray, vs: np.ndarray, m: np.ndarray, n: int,
               n_classes: int) -> tuple[np.ndarray, np.ndarray]:
    """Per feature of a block, J48's information gain (penalised by log2 of the number of
    cut points tried, over the node's frames) and its cut; -inf where no cut is allowed.
    ``score`` (b, n - 1) is the unpenalised gain times n at each cut (modified here)."""
    # J48 cuts only between values more than 1e-5 apart, with at least 10 % of an even share
    # per class on each side (between 2 and 25 frames)
    np.copyto(score, -np.inf, where=np.subtract(vs[:, 1:], vs[:, :-1]) <= np.float32(_C45_EQUAL))
    min_split = 0.1 * m / n_classes
    min_split = np.where(min_split <= MIN_SAMPLES_LEAF, MIN_SAMPLES_LEAF,
                         np.minimum(min_split, C45_MAX_MIN_SPLIT))
    side = np.ceil(min_split - _C45_SMALL).astype(np.intp)
    lo, hi = side - 1, m - side  # allowed cut positions i (i + 1 frames on the left): lo..hi-1
    cut = np.arange(score.shape[1])
    np.copyto(score, -np.inf, where=(cut[None, :] < lo[:, None]) | (cut[None, :] >= hi[:, None]))
    tried = np.isfinite(score).sum(axis=1)
    cuts = np.argmax(score, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        gains = score[np.arange(len(m)), cuts] / n - np.log2(np.maximum(tried, 1)) / n
    gains[(tried == 0) | (m < 2 * min_split)] = -np.inf
    return gains, cuts


def _c45_choice(gain: np.ndarray, cut: np.ndarray, sorted_x: np.ndarray, known: np.ndarray,
                n: int) -> tuple[int, float, bool] | None:
    """J48's choice between features (Weka's ``C45ModelSelection``): among the features with
    a positive gain at least the average gain, the largest gain ratio (gain over the entropy
    of the split's left / right / missing shares)."""
    valid = np.flatnonzero(gain > 0)
    if len(valid) == 0:
        return None
    average = gain[valid].mean()
    best_j, best_ratio = -1, 0.0
    for j in valid.tolist():
        if gain[j] < average - _C45_AVERAGE_SLACK:
            continue
        n_left = int(cut[j]) + 1
        shares = np.array([n_left, int(known[j]) - n_left, n - int(known[j])], dtype=np.float64)
        shares = shares[shares > 0] / n
        split_info = float(-(shares * np.log2(shares)).sum())
        ratio = gain[j] / split_info if split_info > _C45_SMALL else 0.0
        if ratio - best_ratio > _C45_SMALL:
            best_j, best_ratio = j, ratio
    if best_j < 0:
        return None
    vs, i, m = sorted_x[best_j], int(cut[best_j]), int(known[best_j])
    thr = 0.5 * (float(vs[i]) + float(vs[i + 1]))
    if thr >= vs[i + 1]:
        thr = float(vs[i])
    return best_j, thr, bool(i + 1 >= m - i - 1)


def _exact_gain(ys: np.ndarray, positions: np.ndarray, m: int, n: int, present: np.ndarray,
                k: int, clog: np.ndarray) -> tuple[float, int]:
    """C4.5's gain, summed class by class as the reference grower does, at the given cut
    positions of one sorted feature (labels ``ys``); (best gain, first cut reaching it)."""
    total = np.bincount(ys[:m], minlength=k) if m > 0 else np.zeros(k, dtype=np.intp)
    if len(positions) > 8:
        left_counts = [np.cumsum(ys == c)[positions] for c in present]
    else:
        per = np.array([np.bincount(ys[: p + 1], minlength=k) for p in positions]).reshape(
            len(positions), k)
        left_counts = [per[:, c] for c in present]
    s_left = np.zeros(len(positions))
    s_right = np.zeros(len(positions))
    s_known = 0.0
    for c, cum in zip(present, left_counts, strict=True):
        s_left += clog[cum]
        s_right += clog[np.maximum(total[c] - cum, 0)]
        s_known += clog[total[c]]
    n_left = positions + 1
    n_right = m - n_left
    children = (clog[n_left] - s_left) + (clog[np.maximum(n_right, 0)] - s_right)
    gain = ((clog[m] - s_known) - children) / n
    i = int(np.argmax(gain))
    return float(gain[i]), int(positions[i])


#: Frames x features x classes up to which the exact gains of several features at a node
#: are computed at once (small nodes: there, many features tie and the loop's calls dominate).
_EXACT_CELLS = 1 << 21


def _exact_gains(labels: np.ndarray, order: np.ndarray, which: np.ndarray,
                 near: dict[int, np.ndarray], known: np.ndarray, n: int, present: np.ndarray,
                 k: int, clog: np.ndarray) -> list[tuple[float, int]]:
    """:func:`_exact_gain` of the features ``which`` (rows of ``order``), bit for bit: the
    features without missing values at once when small enough (the same operations in the
    same order on every element, at every cut, then read at the near-best ones)."""
    out: list[tuple[float, int] | None] = [None] * len(which)
    full = [i for i, j in enumerate(which.tolist()) if known[j] == n]
    if len(full) > 1 and len(full) * n * len(present) <= _EXACT_CELLS:
        ys = np.take(labels, order[which[full]])  # (r, n)
        total = np.bincount(ys[0], minlength=k)  # every frame known: the node's counts
        s_left = np.zeros((len(full), n - 1))
        s_right = np.zeros((len(full), n - 1))
        s_known = 0.0
        for c in present:
            cum = np.cumsum(ys[:, :-1] == c, axis=1)
            s_left += clog[cum]
            s_right += clog[np.maximum(total[c] - cum, 0)]
            s_known += clog[total[c]]
        n_left = np.arange(1, n)
        children = (clog[n_left] - s_left) + (clog[np.maximum(n - n_left, 0)] - s_right)
        gain = ((clog[n] - s_known) - children) / n
        for row, i in enumerate(full):
            positions = near[int(which[i])]
            at = gain[row, positions]
            best = int(np.argmax(at))
            out[i] = (float(at[best]), int(positions[best]))
    for i, j in enumerate(which.tolist()):
        if out[i] is None:
            out[i] = _exact_gain(np.take(labels, order[j]), near[int(j)], int(known[j]), n, present,
                                 k, clog)
    return out  # type: ignore[return-value]


def _margins(sorted_x: np.ndarray, cut: np.ndarray, known: np.ndarray, xt: np.ndarray,
             active: np.ndarray, rows: np.ndarray, labels: np.ndarray,
             which: np.ndarray) -> list[float]:
    """:func:`_margin` of the candidate features ``which``, bit for bit: their per-class sums
    from one ``np.bincount`` (the same additions in the same order as one call per
    feature) when no value is missing at this node."""
    node_labels = labels[rows]
    if len(which) < 2 or any(known[j] != len(rows) for j in which.tolist()):
        return [_margin(sorted_x[j, : known[j]], int(cut[j]) + 1, xt[active[j], rows],
                        node_labels) for j in which.tolist()]
    n = len(rows)
    c = node_labels.astype(np.intp)
    kk = int(c.max()) + 1
    counts = np.bincount(c)
    v = xt[active[which][:, None], rows[None, :]].astype(np.float64)  # (r, n)
    index = (np.arange(len(which))[:, None] * kk + c[None, :]).ravel()
    size = len(which) * kk
    sums = np.bincount(index, v.ravel(), minlength=size).reshape(len(which), kk)
    squares = np.bincount(index, (v * v).ravel(), minlength=size).reshape(len(which), kk)
    dof = max(n - int((counts > 0).sum()), 1)
    spread = squares - sums * sums / np.maximum(counts, 1)
    out = []
    for row, j in enumerate(which.tolist()):
        values, n_left = sorted_x[j], int(cut[j]) + 1
        below = values[int(np.floor((n_left - 1) * (1.0 - MARGIN_QUANTILE)))]
        above = values[n_left + int(np.ceil((n - n_left - 1) * MARGIN_QUANTILE))]
        within = spread[row].sum()
        out.append(float(above - below) / (np.sqrt(max(within / dof, 0.0)) + 1e-9))
    return out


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
