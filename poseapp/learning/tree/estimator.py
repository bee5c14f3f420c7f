"""The pose model estimator: a feature set and a C4.5-like decision tree, fit on frames.

Training (``PoseModel.fit``) grows a C4.5-like tree (:mod:`.builder`: entropy gain, at
least two frames per leaf like J48's ``-M 2``, the choice among equally good splits made for
other people) and prunes it by cost complexity, ``ccp_alpha`` chosen by grouped
cross-validation (:mod:`poseapp.learning.model_selection`). Prediction never needs
scikit-learn: the tree is held as arrays (:class:`~poseapp.learning.modelfile.TreeArrays`)
and walked in numpy for batches or in plain Python for one frame; a saved model is JSON.
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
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
    needs_orientations,
    unseen_differences,
)
from poseapp.learning.model_selection import (
    ESTIMATES,
    assign_folds,
    choose_alpha,
    confusion_warnings,
    default_groups,
    same_pose_groups,
)
from poseapp.learning.modelfile import (
    ModelFileError,
    TreeArrays,
    read_model_file,
    write_model_file,
)
from poseapp.learning.novelty import (
    ClassSpreadModel,
    PosePartsModel,
    fit_novelty,
    novelty_from_json,
)
from poseapp.learning.tree.builder import grow_tree, presort_values, split_tolerance
from poseapp.learning.tree.export import export_dot, export_text, tree_heading
from poseapp.learning.tree.pruning import compact, pruned_nodes
from poseapp.skeleton import Frame, FrameBatch

__all__ = ["PoseModel", "ModelFileError"]


class PoseModel:
    """Feature set + decision tree. sklearn-like: fit / predict / predict_proba / classes_.

    ``ccp_alpha=None`` chooses the pruning by grouped cross-validation; a number fixes it.
    ``cross_validate=False`` grows one tree and nothing else (no folds; pruned at
    ``ccp_alpha`` or not at all): the fast path for showing a tree the moment teaching
    ends (about 0.1-0.4 s for an 18 x 20 s session), to be replaced by a cross-validated
    fit run in the background, e.g. ``PoseModel(cross_validate=False).fit(batch)`` then
    ``threading.Thread(target=lambda: PoseModel().fit(batch)).start()``. Pass the
    session's own FrameBatch (the trainer's frames and labels): no need to re-read and
    re-fuse the session folder. ``split="j48"`` chooses the splits as Weka's J48 does (gain
    ratio) instead of ours (``poseapp.learning.tree.builder.split_tolerance``).
    """

    def __init__(self, feature_set: str = "body", language: str = "es",
                 ccp_alpha: float | None = None, cv_folds: int = 3, random_state: int = 0,
                 cross_validate: bool = True, split: str = "auto"):
        if feature_set != "auto":
            check_feature_set(feature_set)
        split_tolerance("body", split)  # refuses an unknown choice now, not at fit time
        self.split = split
        self.feature_set = feature_set
        self.language = language
        self.ccp_alpha = ccp_alpha
        self.cv_folds = cv_folds
        self.random_state = random_state
        self.cross_validate = cross_validate
        self.classes_: np.ndarray = np.array([], dtype=object)
        self.tree_: TreeArrays | None = None
        self.novelty_: PosePartsModel | ClassSpreadModel | None = None
        self.training_summary: dict[str, Any] = {}

    # ---------------------------------------------------------------- training
    def fit(self, batch: FrameBatch, labels: Sequence[str | None] | np.ndarray | None = None,
            groups: np.ndarray | None = None, feature_set: str | None = None) -> PoseModel:
        """Train on the labelled, tracked frames (label None and lost tracking are skipped)."""
        fit, skipped = self._prepare_batch(batch, labels, groups, feature_set)
        result = self._quick(fit) if not self.cross_validate else self._validated(fit)
        result["skipped_frames"] = skipped
        return self

    def fit_stages(self, batch: FrameBatch,
                   labels: Sequence[str | None] | np.ndarray | None = None,
                   groups: np.ndarray | None = None) -> Iterator[PoseModel]:
        """Train in two steps: first yield this model fitted as ``cross_validate=False``
        (the one tree, at once), then a new model equal to ``fit`` with cross-validation.

        The features, their sorted orders and the full tree are computed once for both:
        the second step only adds the fold trees and prunes the same full tree at the
        chosen ``ccp_alpha``. The second model is exactly what ``PoseModel(same
        settings).fit(batch)`` gives (``poseapp train SESSION_DIR`` agrees with it).
        """
        fit, skipped = self._prepare_batch(batch, labels, groups, None)
        self._quick(fit)["skipped_frames"] = dict(skipped)
        yield self
        final = PoseModel(feature_set=fit.requested, language=self.language,
                          ccp_alpha=self.ccp_alpha, cv_folds=self.cv_folds,
                          random_state=self.random_state, cross_validate=True,
                          split=self.split)
        final._validated(fit)["skipped_frames"] = dict(skipped)
        yield final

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
        fit = self._prepare({feature_set: x}, y, np.asarray(groups), strategy)
        if self.cross_validate:
            self._validated(fit)
        else:
            self._quick(fit)
        return self

    def _prepare_batch(self, batch: FrameBatch, labels: Any, groups: np.ndarray | None,
                       feature_set: str | None) -> tuple[_Fit, dict[str, int]]:
        """The feature matrices of the labelled, tracked frames, and what was skipped."""
        labels = batch.labels if labels is None else np.asarray(labels, dtype=object)
        if len(labels) != len(batch):
            raise ValueError(f"{len(labels)} labels for {len(batch)} frames")
        labelled = np.array([lab is not None for lab in labels], dtype=bool)
        use = labelled & batch.tracked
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
        skipped = {"unlabelled": int((~labelled).sum()),
                   "tracking_lost": int((~batch.tracked & labelled).sum())}
        return self._prepare(matrices, y, groups, strategy), skipped

    def _prepare(self, matrices: dict[str, np.ndarray], y: np.ndarray, groups: np.ndarray,
                 strategy: str) -> _Fit:
        if len(y) < 2:
            raise ValueError("not enough labelled frames to train (need at least 2)")
        classes, y_idx = np.unique(y, return_inverse=True)
        if len(classes) < 2:
            raise ValueError(f"only one label ({classes[0]}) in the training data: need two or more")
        folds = assign_folds(groups, y_idx, strategy, self.cv_folds)
        # sorted once for the fold trees and the final tree
        # one feature per row, made once: the sort and every tree read columns (a transposed
        # view of it is what they are given, so none copies the matrix again)
        columns = {name: np.ascontiguousarray(x.T) for name, x in matrices.items()}
        sorted_ = {name: presort_values(xt.T) for name, xt in columns.items()}
        return _Fit(self.feature_set, matrices, classes, y_idx, same_pose_groups(classes),
                    folds, strategy, {name: o for name, (o, _) in sorted_.items()}, self.split,
                    sorted_values={name: v for name, (_, v) in sorted_.items()},
                    columns=columns)

    def _quick(self, fit: _Fit) -> dict[str, Any]:
        """The one tree: no folds, pruned at ``ccp_alpha`` or not at all."""
        chosen = {"alpha": float(self.ccp_alpha or 0.0), "cv": None, "skipped": True}
        candidates = {name: chosen for name in fit.matrices}
        return self._conclude(fit, _preferred(candidates), candidates)

    def _validated(self, fit: _Fit) -> dict[str, Any]:
        """Pruning chosen by grouped cross-validation (and the feature set, for ``auto``)."""
        rng = np.random.default_rng(self.random_state)
        candidates = {
            name: choose_alpha(x, fit.y_idx, len(fit.classes), fit.folds, rng, fit.group,
                               split_tolerance(name, fit.split), self.ccp_alpha, self.cv_folds,
                               order=fit.orders[name],
                               sorted_values=fit.sorted_values[name],
                               columns=fit.columns[name])
            for name, x in fit.matrices.items()}
        return self._conclude(fit, _preferred(candidates), candidates)

    def _conclude(self, fit: _Fit, best: str, candidates: dict[str, Any]) -> dict[str, Any]:
        """Prune the full tree of ``best`` at its alpha; the novelty model and the summary."""
        classes, y_idx, strategy = fit.classes, fit.y_idx, fit.strategy
        chosen = dict(candidates[best])
        x = fit.matrices[best]
        full, risk = fit.full_tree(best, chosen["alpha"])
        self.feature_set = best
        self.classes_ = classes.astype(object)
        self.tree_ = compact(full, pruned_nodes(full, risk, chosen["alpha"]))
        predicted = np.argmax(self.tree_.value[self.tree_.apply(x)], axis=1)
        self.novelty_ = fit_novelty(x, y_idx, len(classes), predicted, feature_names(best),
                                    labels=[str(c) for c in classes])
        # classes absent from a fold's training data still have their own column
        cv = None if chosen["cv"] is None else dict(chosen["cv"])
        warnings = []
        if cv is not None:
            cv["confusion"] = np.asarray(cv["confusion"]).tolist()
            cv["labels_not_estimated"] = [str(classes[i]) for i in cv["labels_not_estimated"]]
            cv["estimates"] = ESTIMATES.get(strategy, strategy)
            warnings = confusion_warnings(np.array(cv["confusion"]), list(classes))
            if cv["labels_not_estimated"]:
                names = ", ".join(cv["labels_not_estimated"])
                warnings.append({"kind": "labels_not_estimated",
                                 "labels": cv["labels_not_estimated"],
                                 "message": f"the accuracy on {names} is unknown: each was "
                                            "taught by one person or in one recording only"})
        elif chosen.get("skipped"):
            warnings.append({"kind": "not_cross_validated", "labels": [],
                             "message": "a quick tree, not cross-validated yet: its accuracy "
                                        "on new people is not estimated"})
        else:
            warnings.append({"kind": "no_cross_validation", "labels": [],
                             "message": "too little data for cross-validation: the tree is not "
                                        "pruned and its accuracy on new people is unknown"})
        unseen = unseen_differences(classes, x, best)  # position-only: what cannot be seen
        if unseen:  # (then "teach them again" would be false advice for those pairs)
            warnings = [w for w in warnings if not (w["kind"] == "confused_labels" and any(
                set(w["labels"]) <= set(u["labels"]) for u in unseen))] + unseen
        counts = {str(c): int((y_idx == i).sum()) for i, c in enumerate(classes)}
        for label, count in counts.items():
            if count < 30:
                warnings.append({"kind": "few_frames", "labels": [label],
                                 "message": f"{label} has only {count} frames (one second is 30): "
                                            "teach it for longer"})
        self.training_summary = {
            "frames": int(len(y_idx)),
            "frames_per_label": counts,
            "feature_set": best,
            **({} if fit.split == "auto" else {"split": fit.split}),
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

    # ---------------------------------------------------------------- prediction
    def _check_fitted(self) -> TreeArrays:
        if self.tree_ is None:
            raise RuntimeError("this PoseModel is not trained yet: call fit() or load()")
        return self.tree_

    @property
    def feature_names(self) -> list[str]:
        return feature_names(self.feature_set)

    @property
    def needs_orientations(self) -> bool:
        """Whether the tree splits on a feature computed from joint orientations (then a
        position-only stream cannot be read; saved in the model file for other readers)."""
        tree = self._check_fitted()
        splits = np.asarray(tree.feature)[~np.asarray(tree.is_leaf, dtype=bool)]
        names = self.feature_names
        return needs_orientations([names[i] for i in set(splits.tolist())])

    def features(self, batch: FrameBatch) -> np.ndarray:
        return compute_features(self.feature_set, batch)

    def used_columns(self, novelty: bool = False) -> list[int] | None:
        """Feature columns prediction reads: the tree's split features, and with
        ``novelty`` the novelty model's (None: every column, as for a class-spread novelty
        model, which compares them all)."""
        tree = self._check_fitted()
        used = set(tree.feature[~tree.is_leaf].tolist())
        if novelty and self.novelty_ is not None:
            index = getattr(self.novelty_, "index", None)
            if index is None:
                return None
            used |= set(np.asarray(index).tolist())
        return sorted(used)

    def _used_features(self, batch: FrameBatch, novelty: bool = False) -> np.ndarray:
        """The feature matrix with only the columns prediction reads computed (the others
        NaN; each computed one the same as in ``features``): the batch path's main cost.
        Column-major: the tree and the novelty model read it column by column."""
        return compute_features(self.feature_set, batch, self.used_columns(novelty), order="F")

    def predict_proba(self, batch: FrameBatch) -> np.ndarray:
        """Class probabilities ``(n, k)``, columns in the order of ``classes_``."""
        return self._check_fitted().predict_proba(self._used_features(batch))

    def predict_proba_features(self, x: np.ndarray) -> np.ndarray:
        return self._check_fitted().predict_proba(np.asarray(x, dtype=np.float32))

    def predict(self, batch: FrameBatch) -> np.ndarray:
        """Most probable label of every frame (object array of str)."""
        return self.classes_[np.argmax(self.predict_proba(batch), axis=1)]

    def predict_proba_frame(self, frame: Frame, reject_untaught: bool = False) -> np.ndarray:
        """Class probabilities of one frame (the live path); all zero when
        ``reject_untaught`` and the frame is none of the taught poses."""
        tree = self._check_fitted()
        x = compute_frame_features(self.feature_set, frame)
        proba = tree.predict_proba_one(x)
        novelty = self.novelty_
        if reject_untaught and novelty is not None:
            top = int(np.argmax(proba))
            one = getattr(novelty, "untaught_one", None)
            if one(x, top) if one is not None else novelty.untaught(x[None], np.array([top]))[0]:
                return np.zeros(len(proba))
        return proba

    def untaught(self, x: np.ndarray) -> np.ndarray:
        """Which rows of a feature table are none of the taught poses (False for all when
        the model has no novelty model: files from before it)."""
        x = np.asarray(x, dtype=np.float32)
        if self.novelty_ is None:
            return np.zeros(len(x), dtype=bool)
        predicted = np.argmax(self.predict_proba_features(x), axis=1)
        return self.novelty_.untaught(x, predicted)

    def predict_proba_live(self, batch: FrameBatch) -> np.ndarray:
        """``predict_proba`` with the rows of untaught frames all zero (recognition)."""
        table, rows = self.predict_rows(batch, reject_untaught=True)
        return table[rows]

    def predict_rows(self, batch: FrameBatch, reject_untaught: bool = False
                     ) -> tuple[np.ndarray, np.ndarray]:
        """``predict_proba`` (``predict_proba_live`` with ``reject_untaught``) as a small
        table and each frame's row of it: ``table[rows]`` is the (n, k) matrix. The table
        holds the tree's node probabilities and, last, a row of zeros (untaught frames);
        the tracker smooths from it without the (n, k) matrix ever being made."""
        tree = self._check_fitted()
        novelty = self.novelty_ if reject_untaught else None
        x = self._used_features(batch, novelty=novelty is not None)
        nodes = tree.apply(x)
        table = np.vstack((tree.proba, np.zeros((1, tree.proba.shape[1]))))
        if novelty is not None and len(nodes):
            predicted = np.argmax(tree.proba, axis=1)[nodes]  # = argmax of each frame's row
            nodes[novelty.untaught(x, predicted)] = len(tree.proba)
        return table, nodes

    # ---------------------------------------------------------------- files
    def to_payload(self) -> dict[str, Any]:
        tree = self._check_fitted()
        return {
            "feature_set": self.feature_set,
            "feature_names": self.feature_names,
            "needs_orientations": self.needs_orientations,
            "classes": [str(c) for c in self.classes_],
            "language": self.language,
            "tree": tree.to_json(),
            **({} if self.novelty_ is None else {"novelty": self.novelty_.to_json()}),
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
        if "novelty" in payload:
            try:
                model.novelty_ = novelty_from_json(payload["novelty"], len(classes), names)
            except ValueError as exc:
                raise ModelFileError(f"{where}: {exc}") from None
        return model

    # ---------------------------------------------------------------- reading the tree
    def describe(self, heading: bool = True) -> str:
        """The tree as J48 prints it: indented tests, leaves ``LABEL (frames/errors)``, under
        a heading that says whether it is pruned and cross-validated (``heading=False``:
        the tree alone, e.g. to compare two fits' trees)."""
        text = export_text(self._check_fitted(), self.feature_names, list(self.classes_),
                           tree_heading(self.training_summary))
        return text if heading else text.split("\n\n", 1)[1]

    def to_dot(self) -> str:
        """Graphviz dot of the tree (``dot -Tpng tree.dot -o tree.png``)."""
        return export_dot(self._check_fitted(), self.feature_names, list(self.classes_))


@dataclass
class _Fit:
    """What one training computes once and both of its steps share (see ``fit_stages``)."""

    requested: str  # the feature set asked for ("auto" included)
    matrices: dict[str, np.ndarray]
    classes: np.ndarray
    y_idx: np.ndarray
    group: np.ndarray
    folds: np.ndarray
    strategy: str
    orders: dict[str, np.ndarray]
    split: str = "auto"
    sorted_values: dict[str, np.ndarray] = field(default_factory=dict)  # as ``orders``
    columns: dict[str, np.ndarray] = field(default_factory=dict)  # each matrix transposed
    grown: dict[str, tuple[TreeArrays, np.ndarray, float]] = field(default_factory=dict)

    def full_tree(self, name: str, alpha: float = 0.0) -> tuple[TreeArrays, np.ndarray]:
        """The tree of feature set ``name`` to prune at ``alpha`` or more, and its nodes'
        risks: grown once, not split below nodes that pruning at ``alpha`` cuts anyway
        (``grow_tree(alpha=...)``: the same pruned trees, much less growing when the
        pruning is strong); grown again only for a smaller alpha."""
        if name not in self.grown or alpha < self.grown[name][2]:
            x = self.columns[name].T if name in self.columns else self.matrices[name]
            tree, risk = grow_tree(x, self.y_idx, len(self.classes),
                                   self.group, split_tolerance(name, self.split),
                                   order=self.orders[name], alpha=alpha,
                                   sorted_values=self.sorted_values.get(name))
            self.grown[name] = (tree, risk, alpha)
        return self.grown[name][:2]


def _preferred(candidates: dict[str, Any]) -> str:
    """Best cross-validated accuracy; ties go to the order of FEATURE_SETS preference."""
    preference = ("body", "orientation", "all")
    return max(candidates, key=lambda n: (
        -1 if candidates[n]["cv"] is None else candidates[n]["cv"]["accuracy"],
        -preference.index(n)))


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
