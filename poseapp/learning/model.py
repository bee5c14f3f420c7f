"""The pose model: a feature set and a C4.5-like decision tree, trained and used on frames.

Training (``PoseModel.fit``) grows a C4.5-like tree (:func:`grow_tree`: entropy gain,
at least two frames per leaf like J48's ``-M 2``) whose choice among equally good splits
is made for other people: the split with the widest gap in units of the classes' own
spread wins (one teacher's poses are separated by many features, most of them personal).
Where J48 prunes with its confidence factor, we prune by cost complexity: ``ccp_alpha`` is
picked from a fixed grid by grouped cross-validation (folds hold out whole users, whole
recording segments, or contiguous blocks of every segment: never shuffled frames, which
would leak neighbouring, nearly identical frames), taking the simplest tree whose accuracy
is within one standard error of the best.

Prediction never needs scikit-learn (training uses it for the folds only): the tree is
held as arrays (:class:`~poseapp.learning.modelfile.TreeArrays`) and walked in numpy for
batches or in plain Python for one frame; a saved model is JSON, rebuilt from the arrays.
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from poseapp import __version__
from poseapp.learning.features import (
    FEATURE_SETS,
    check_feature_set,
    compute_features,
    compute_frame_features,
    feature_names,
)
from poseapp.learning.modelfile import (
    ModelFileError,
    TreeArrays,
    read_model_file,
    write_model_file,
)
from poseapp.skeleton import Frame, FrameBatch

__all__ = ["PoseModel", "ModelFileError", "confusion_warnings", "default_groups"]

#: Pairs of labels that are one and the same body pose (looking forward = turned forward).
SAME_BODY_POSE = {
    frozenset((f"{p}_TURNED_FORWARD", f"{p}_LOOKING_FORWARD")) for p in ("SIT", "STAND")
}
CONFUSION_WARNING_FRACTION = 0.30
_CV_MAX_TRAIN = 30000  # frames per fold fit when choosing the pruning (keeps training linear)
_CV_MAX_TEST = 30000
_ALPHA_GRID = np.concatenate(([0.0], np.logspace(-5, -1, 17)))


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


class PoseModel:
    """Feature set + decision tree. sklearn-like: fit / predict / predict_proba / classes_.

    ``ccp_alpha=None`` chooses the pruning by grouped cross-validation; a number fixes it.
    """

    def __init__(self, feature_set: str = "body", language: str = "es",
                 ccp_alpha: float | None = None, cv_folds: int = 3, random_state: int = 0):
        if feature_set != "auto":
            check_feature_set(feature_set)
        self.feature_set = feature_set
        self.language = language
        self.ccp_alpha = ccp_alpha
        self.cv_folds = cv_folds
        self.random_state = random_state
        self.classes_: np.ndarray = np.array([], dtype=object)
        self.tree_: TreeArrays | None = None
        self.training_summary: dict[str, Any] = {}

    # ---------------------------------------------------------------- training
    def fit(self, batch: FrameBatch, labels: Sequence[str | None] | np.ndarray | None = None,
            groups: np.ndarray | None = None, feature_set: str | None = None) -> PoseModel:
        """Train on the labelled, tracked frames (label None and lost tracking are skipped)."""
        labels = batch.labels if labels is None else np.asarray(labels, dtype=object)
        if len(labels) != len(batch):
            raise ValueError(f"{len(labels)} labels for {len(batch)} frames")
        use = np.array([lab is not None for lab in labels], dtype=bool) & batch.tracked
        if groups is not None:
            groups, strategy = np.asarray(groups)[use], "by given groups"
        else:
            groups, strategy = default_groups(labels[use], batch.user[use], self.cv_folds)
        sub = batch.select(use)
        y = labels[use].astype(str)
        if feature_set is not None:
            self.feature_set = feature_set
        wanted = FEATURE_SETS if self.feature_set == "auto" else (self.feature_set,)
        matrices = {name: compute_features(name, sub) for name in wanted}
        result = self._fit_matrices(matrices, y, groups, strategy)
        result["skipped_frames"] = {
            "unlabelled": int(sum(lab is None for lab in labels)),
            "tracking_lost": int((~batch.tracked & np.array([lab is not None for lab in labels]))
                                 .sum()),
        }
        return self

    def fit_features(self, x: np.ndarray, labels: Sequence[str] | np.ndarray, feature_set: str,
                     groups: np.ndarray | None = None) -> PoseModel:
        """Train on a precomputed feature table (columns as ``feature_names(feature_set)``)."""
        check_feature_set(feature_set)
        x = np.asarray(x, dtype=np.float32)
        y = np.asarray(labels, dtype=object).astype(str)
        if x.shape != (len(y), len(feature_names(feature_set))):
            raise ValueError(f"feature table has shape {x.shape}, expected "
                             f"({len(y)}, {len(feature_names(feature_set))})")
        if groups is None:
            groups, strategy = default_groups(y, None, self.cv_folds)
        else:
            strategy = "by given groups"
        self.feature_set = feature_set
        self._fit_matrices({feature_set: x}, y, np.asarray(groups), strategy)
        return self

    def _fit_matrices(self, matrices: dict[str, np.ndarray], y: np.ndarray, groups: np.ndarray,
                      strategy: str) -> dict[str, Any]:

        if len(y) < 2:
            raise ValueError("not enough labelled frames to train (need at least 2)")
        classes, y_idx = np.unique(y, return_inverse=True)
        if len(classes) < 2:
            raise ValueError(f"only one label ({classes[0]}) in the training data: need two or more")
        rng = np.random.default_rng(self.random_state)
        group = _same_pose_groups(classes)
        candidates = {}
        for name, x in matrices.items():
            candidates[name] = self._choose_alpha(x, y_idx, len(classes), groups, rng, group,
                                                  split_tolerance(name))
        # best cross-validated accuracy; ties go to the order of FEATURE_SETS preference
        preference = ("body", "orientation", "all")
        best = max(candidates, key=lambda n: (
            -1 if candidates[n]["cv"] is None else candidates[n]["cv"]["accuracy"],
            -preference.index(n)))
        chosen = candidates[best]
        x = matrices[best]
        full, risk = grow_tree(x, y_idx, len(classes), group, split_tolerance(best))
        self.feature_set = best
        self.classes_ = classes.astype(object)
        self.tree_ = _compact(full, _pruned_nodes(full, risk, chosen["alpha"]))
        # classes absent from a fold's training data still have their own column
        cv = chosen["cv"]
        warnings = []
        if cv is not None:
            cv["confusion"] = cv["confusion"].tolist()
            warnings = confusion_warnings(np.array(cv["confusion"]), list(classes))
        else:
            warnings.append({"kind": "no_cross_validation", "labels": [],
                             "message": "too little data for cross-validation: the tree is not "
                                        "pruned and its accuracy on new people is unknown"})
        counts = {str(c): int((y_idx == i).sum()) for i, c in enumerate(classes)}
        for label, count in counts.items():
            if count < 30:
                warnings.append({"kind": "few_frames", "labels": [label],
                                 "message": f"{label} has only {count} frames (one second is 30): "
                                            "teach it for longer"})
        self.training_summary = {
            "frames": int(len(y)),
            "frames_per_label": counts,
            "feature_set": best,
            "feature_set_cv_accuracy": {n: (None if c["cv"] is None else c["cv"]["accuracy"])
                                        for n, c in candidates.items()},
            "ccp_alpha": chosen["alpha"],
            "cross_validation": None if cv is None else {
                "grouping": strategy, **cv, "classes": [str(c) for c in classes]},
            "tree": {"nodes": self.tree_.n_nodes, "leaves": self.tree_.n_leaves,
                     "depth": int(self.tree_.depth)},
            "warnings": warnings,
            "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "poseapp_version": __version__,
        }
        return self.training_summary

    def _choose_alpha(self, x: np.ndarray, y: np.ndarray, k: int, groups: np.ndarray,
                      rng: np.random.Generator, group: np.ndarray,
                      tolerance: float) -> dict[str, Any]:
        """Pruning strength by grouped CV over a fixed grid of alphas (1-SE rule)."""
        from sklearn.model_selection import GroupKFold

        n_groups = len(np.unique(groups))
        if self.ccp_alpha is not None and n_groups < 2:
            return {"alpha": float(self.ccp_alpha), "cv": None}
        if n_groups < 2:
            return {"alpha": 0.0, "cv": None}
        # a fixed geometric grid; alpha is impurity per leaf, relative to the whole training set
        alphas = _ALPHA_GRID if self.ccp_alpha is None else np.array([float(self.ccp_alpha)])
        folds = GroupKFold(n_splits=min(self.cv_folds, n_groups))
        n_alpha = len(alphas)
        fold_acc = []
        predictions = np.full((n_alpha, len(y)), -1, dtype=np.intp)
        for train, test in folds.split(x, y, groups):
            train = train[_subsample(len(train), _CV_MAX_TRAIN, rng)]
            test = test[_subsample(len(test), _CV_MAX_TEST, rng)]
            arrays, risk = grow_tree(x[train], y[train], k, group, tolerance)
            accs = []
            for a, alpha in enumerate(alphas):
                prune = _pruned_nodes(arrays, risk, alpha)
                node = arrays.apply(x[test], prune)
                pred = np.argmax(arrays.value[node], axis=1)
                predictions[a, test] = pred
                accs.append(float((pred == y[test]).mean()))
            fold_acc.append(accs)
        fold_acc = np.array(fold_acc)  # (folds, alphas)
        scored = predictions[0] >= 0
        acc = np.array([(predictions[a, scored] == y[scored]).mean() for a in range(n_alpha)])
        best = int(np.argmax(acc))
        se = fold_acc[:, best].std(ddof=1) / np.sqrt(len(fold_acc)) if len(fold_acc) > 1 else 0.0
        ok = np.flatnonzero(acc >= acc[best] - se)
        choice = int(ok.max())  # largest alpha = simplest tree within one SE
        confusion = np.zeros((k, k), dtype=np.int64)
        np.add.at(confusion, (y[scored], predictions[choice, scored]), 1)
        return {"alpha": float(alphas[choice]), "cv": {
            "folds": len(fold_acc), "frames": int(scored.sum()),
            "accuracy": round(float(acc[choice]), 6),
            "accuracy_se": round(float(fold_acc[:, choice].std(ddof=1) / np.sqrt(len(fold_acc)))
                                 if len(fold_acc) > 1 else 0.0, 6),
            "best_accuracy": round(float(acc[best]), 6),
            "confusion": confusion}}

    # ---------------------------------------------------------------- prediction
    def _check_fitted(self) -> TreeArrays:
        if self.tree_ is None:
            raise RuntimeError("this PoseModel is not trained yet: call fit() or load()")
        return self.tree_

    @property
    def feature_names(self) -> list[str]:
        return feature_names(self.feature_set)

    def features(self, batch: FrameBatch) -> np.ndarray:
        return compute_features(self.feature_set, batch)

    def predict_proba(self, batch: FrameBatch) -> np.ndarray:
        """Class probabilities ``(n, k)``, columns in the order of ``classes_``."""
        return self._check_fitted().predict_proba(self.features(batch))

    def predict_proba_features(self, x: np.ndarray) -> np.ndarray:
        return self._check_fitted().predict_proba(np.asarray(x, dtype=np.float32))

    def predict(self, batch: FrameBatch) -> np.ndarray:
        """Most probable label of every frame (object array of str)."""
        return self.classes_[np.argmax(self.predict_proba(batch), axis=1)]

    def predict_proba_frame(self, frame: Frame) -> np.ndarray:
        """Class probabilities of one frame (the live path)."""
        tree = self._check_fitted()
        return tree.predict_proba_one(compute_frame_features(self.feature_set, frame))

    # ---------------------------------------------------------------- files
    def to_payload(self) -> dict[str, Any]:
        tree = self._check_fitted()
        return {
            "feature_set": self.feature_set,
            "feature_names": self.feature_names,
            "classes": [str(c) for c in self.classes_],
            "language": self.language,
            "tree": tree.to_json(),
            "training": _jsonable(self.training_summary),
            "poseapp_version": __version__,
        }

    def save(self, path: str | Path) -> None:
        """Write the safe JSON model file (gzip when the name ends in .gz)."""
        write_model_file(path, self.to_payload())

    @classmethod
    def load(cls, path: str | Path) -> PoseModel:
        """Read and validate a model file; ``ModelFileError`` says why one is refused."""
        payload = read_model_file(path)
        return cls.from_payload(payload, str(path))

    @classmethod
    def from_payload(cls, payload: dict[str, Any], where: str = "model") -> PoseModel:
        feature_set = payload.get("feature_set")
        if feature_set not in FEATURE_SETS:
            raise ModelFileError(f"{where}: unknown feature set {feature_set!r}")
        names = payload.get("feature_names")
        if names != feature_names(feature_set):
            raise ModelFileError(
                f"{where}: its feature names do not match this poseapp's {feature_set!r} feature "
                "set (made by a different version?): retrain the model")
        classes = payload.get("classes")
        if (not isinstance(classes, list) or not classes
                or not all(isinstance(c, str) and c for c in classes)
                or len(set(classes)) != len(classes)):
            raise ModelFileError(f"{where}: the classes must be a list of distinct names")
        language = payload.get("language", "es")
        if not isinstance(language, str):
            raise ModelFileError(f"{where}: the language must be a string")
        try:
            tree = TreeArrays.from_json(payload.get("tree"), len(names), len(classes))
        except ModelFileError as exc:
            raise ModelFileError(f"{where}: {exc}") from None
        training = payload.get("training", {})
        model = cls(feature_set=feature_set, language=language)
        model.classes_ = np.array(classes, dtype=object)
        model.tree_ = tree
        model.training_summary = training if isinstance(training, dict) else {}
        return model

    # ---------------------------------------------------------------- reading the tree
    def describe(self) -> str:
        """The tree as J48 prints it: indented tests, leaves ``LABEL (frames/errors)``."""
        tree = self._check_fitted()
        names = self.feature_names
        lines: list[str] = []

        def leaf(node: int) -> str:
            counts = tree.value[node]
            best = int(np.argmax(counts))
            total, wrong = counts.sum(), counts.sum() - counts[best]
            tail = f"({total:.1f}/{wrong:.1f})" if wrong > 0 else f"({total:.1f})"
            return f"{self.classes_[best]} {tail}"

        def walk(node: int, depth: int) -> None:
            name = names[tree.feature[node]]
            thr = _fmt_threshold(tree.threshold[node])
            for child, op in ((tree.children_left[node], "<="), (tree.children_right[node], ">")):
                prefix = "|   " * depth + f"{name} {op} {thr}"
                if tree.is_leaf[child]:
                    lines.append(f"{prefix}: {leaf(child)}")
                else:
                    lines.append(prefix)
                    walk(child, depth + 1)

        if tree.is_leaf[0]:
            lines.append(f": {leaf(0)}")
        else:
            walk(0, 0)
        header = ["poseapp decision tree (C4.5-like, pruned)", "-" * 42, ""]
        footer = ["", f"Number of Leaves  : \t{tree.n_leaves}", "",
                  f"Size of the tree : \t{tree.n_nodes}"]
        return "\n".join(header + lines + footer)

    def to_dot(self) -> str:
        """Graphviz dot of the tree (``dot -Tpng tree.dot -o tree.png``)."""
        tree = self._check_fitted()
        names = self.feature_names
        out = ["digraph PoseTree {", '  node [fontname="Helvetica"];']
        for node in range(tree.n_nodes):
            if tree.is_leaf[node]:
                counts = tree.value[node]
                best = int(np.argmax(counts))
                label = f"{self.classes_[best]}\\n{counts.sum():.0f} frames"
                wrong = counts.sum() - counts[best]
                if wrong:
                    label += f" ({wrong:.0f} other)"
                out.append(f'  n{node} [shape=box, style=rounded, label="{label}"];')
            else:
                out.append(f'  n{node} [shape=ellipse, label="{names[tree.feature[node]]}"];')
                thr = _fmt_threshold(tree.threshold[node])
                out.append(f'  n{node} -> n{tree.children_left[node]} [label="<= {thr}"];')
                out.append(f'  n{node} -> n{tree.children_right[node]} [label="> {thr}"];')
        out.append("}")
        return "\n".join(out) + "\n"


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


def _compact(tree: TreeArrays, prune: np.ndarray) -> TreeArrays:
    """The tree with the subtrees below the ``prune`` nodes removed (they become leaves)."""
    keep, stack = [], [0]
    while stack:
        node = stack.pop()
        keep.append(node)
        if not tree.is_leaf[node] and not prune[node]:
            stack += [tree.children_right[node], tree.children_left[node]]
    keep_arr = np.array(keep)
    new = np.full(tree.n_nodes, -1)
    new[keep_arr] = np.arange(len(keep_arr))
    cut = tree.is_leaf[keep_arr] | prune[keep_arr]
    left = np.where(cut, -1, new[tree.children_left[keep_arr]])
    right = np.where(cut, -1, new[tree.children_right[keep_arr]])
    return TreeArrays(left, right, np.where(cut, -2, tree.feature[keep_arr]),
                      np.where(cut, -2.0, tree.threshold[keep_arr]),
                      tree.missing_go_to_left[keep_arr] & ~cut, tree.value[keep_arr])


def _same_pose_groups(classes: np.ndarray) -> np.ndarray:
    """Class index -> group index, one group for the labels of one body pose."""
    group = np.arange(len(classes))
    index = {str(c): i for i, c in enumerate(classes)}
    for pair in SAME_BODY_POSE:
        a, b = sorted(pair)
        if a in index and b in index:
            group[index[b]] = group[index[a]]
    return group


def _fmt_threshold(value: float) -> str:
    text = f"{value:.6f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _subsample(n: int, limit: int, rng: np.random.Generator) -> np.ndarray:
    if n <= limit:
        return np.arange(n)
    return np.sort(rng.choice(n, size=limit, replace=False))


def _pruned_nodes(tree: TreeArrays, risk: np.ndarray, alpha: float) -> np.ndarray:
    """Nodes where minimal cost-complexity pruning at ``alpha`` cuts the tree (as leaves)."""
    m = tree.n_nodes
    best = np.zeros(m)
    prune = np.zeros(m, dtype=bool)
    for node in range(m - 1, -1, -1):  # children have larger indices than their parent
        as_leaf = risk[node] + alpha
        if tree.is_leaf[node]:
            best[node] = as_leaf
            continue
        below = best[tree.children_left[node]] + best[tree.children_right[node]]
        if as_leaf <= below + 1e-12:
            prune[node] = True
            best[node] = as_leaf
        else:
            best[node] = below
    return prune


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value
