"""The batch path computes only the feature columns a model reads; they must be the columns of
the whole matrix bit for bit, and the predictions the same as from the whole matrix."""

from __future__ import annotations

import numpy as np
import pytest
from builders import synthetic_batch
from conftest import CAD60_DIR, DATA, require

import poseapp.learning.features as features
from poseapp.events import ALL_LABELS
from poseapp.formats.cad60 import read_cad60
from poseapp.formats.utkinect import read_utkinect
from poseapp.learning.features import compute_features, compute_frame_features, feature_names
from poseapp.skeleton import FrameBatch

BODY = feature_names("body")
STAND = ("0512172825", "0512171649", "0512175502")
SIT = ("0512174513", "0512174643", "0512170134")


def _cad60() -> FrameBatch:
    require(CAD60_DIR.is_dir(), f"CAD-60 excerpts not present at {CAD60_DIR}")
    return FrameBatch.concat([read_cad60(CAD60_DIR / f"{r}.txt",
                                         label="STAND" if r in STAND else "SIT")
                              for r in STAND + SIT])


def _utkinect() -> FrameBatch:
    root = DATA / "utkinect"
    require(root.is_dir(), f"UTKinect excerpts not present at {root}")
    return FrameBatch.concat([read_utkinect(p) for p in sorted(root.glob("*.txt"))])


def _unsure() -> FrameBatch:
    """Simulated people with unsure joints (confidence 0), some at the sensor's origin."""
    batch = synthetic_batch(ALL_LABELS, 20)
    rng = np.random.default_rng(7)
    conf, pos = batch.conf.copy(), batch.pos.copy()
    unsure = rng.random(conf.shape) < 0.1
    conf[unsure] = 0.0
    pos[unsure & (rng.random(conf.shape) < 0.3)] = 0.0
    return FrameBatch(t=batch.t, user=batch.user, pos=pos, orient=batch.orient, conf=conf)


@pytest.fixture(scope="module", params=["cad60", "utkinect", "unsure"])
def batch(request) -> FrameBatch:
    return {"cad60": _cad60, "utkinect": _utkinect, "unsure": _unsure}[request.param]()


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal values, NaN where NaN, and the same sign of every zero."""
    return (np.array_equal(a, b, equal_nan=True)
            and np.array_equal(np.signbit(a), np.signbit(b)))


GROUPS = [
    [i] for i in range(len(BODY))
] + [
    [BODY.index(n) for n in ("torso_yaw", "head_turn", "raised_arm_yaw_rel_torso",
                             "raised_arm_elevation")],
    [i for i, n in enumerate(BODY) if "thigh" in n],
    [i for i, n in enumerate(BODY) if n.startswith("raised_")],
    [],
]


@pytest.mark.parametrize("columns", GROUPS, ids=lambda c: ",".join(map(str, c)) or "none")
def test_a_column_computed_alone_is_the_whole_matrix_column(batch, columns):
    whole = compute_features("body", batch)
    part = compute_features("body", batch, columns)
    assert part.shape == whole.shape and part.dtype == np.float32
    assert _same_bits(part[:, columns], whole[:, columns])
    assert np.isnan(np.delete(part, columns, axis=1)).all()


def test_the_whole_matrix_does_not_depend_on_the_block_size(monkeypatch):
    batch = FrameBatch.concat([_unsure(), _cad60()])
    whole = compute_features("body", batch)
    monkeypatch.setattr(features, "_CHUNK", 37)
    assert _same_bits(compute_features("body", batch), whole)
    assert _same_bits(compute_features("body", batch, [0, 5, 9])[:, [0, 5, 9]],
                      whole[:, [0, 5, 9]])


def test_columns_out_of_range_are_refused():
    with pytest.raises(ValueError, match="body feature columns"):
        compute_features("body", _unsure(), [len(BODY)])


@pytest.fixture(scope="module")
def cad60_model():
    """A real model (tree + pose-parts novelty) taught sitting and standing on real CAD-60."""
    from poseapp.learning.tree import PoseModel

    return PoseModel().fit(_cad60())


def _full_path(model, batch: FrameBatch, live: bool) -> np.ndarray:
    """Predictions from the whole feature matrix (what the used-columns path replaces)."""
    x = compute_features(model.feature_set, batch)
    proba = model.tree_.predict_proba(x)
    if live and model.novelty_ is not None:
        proba[model.novelty_.untaught(x, np.argmax(proba, axis=1))] = 0.0
    return proba


@pytest.mark.parametrize("live", [False, True])
@pytest.mark.parametrize("which", ["cad60", "simulated"])
def test_used_columns_give_the_predictions_of_the_whole_matrix(which, live, cad60_model,
                                                                pose_model):
    """On real CAD-60 and UTKinect frames (and simulated people): the model's batch
    prediction, which computes only the tree's (and the novelty model's) columns, equals
    the prediction from the whole matrix exactly, untaught rejection on and off."""
    model = cad60_model if which == "cad60" else pose_model
    used = model.used_columns(novelty=live)
    assert used is not None and 0 < len(used) < len(BODY)
    batch = FrameBatch.concat([_cad60(), _utkinect(), _unsure()])
    batch = batch.select(batch.tracked)
    got = model.predict_proba_live(batch) if live else model.predict_proba(batch)
    want = _full_path(model, batch, live)
    np.testing.assert_array_equal(got, want)
    assert len(np.unique(np.argmax(want, axis=1))) > 1  # the data exercises the tree
    if live:
        rejected = ~want.any(axis=1)
        assert rejected.any() and not rejected.all()  # and the novelty model


def test_the_frame_path_decides_as_the_batch_on_real_frames(cad60_model):
    """Per frame (features in plain Python, the tree walked node by node) the real CAD-60
    frames get the batch path's answers."""
    batch = _cad60()
    batch = batch.select(batch.tracked)
    want = cad60_model.predict_proba_live(batch)
    got = np.array([cad60_model.predict_proba_frame(batch.frame(i), reject_untaught=True)
                    for i in range(len(batch))])
    np.testing.assert_array_equal(got, want)
    x = compute_features("body", batch)
    frame_x = np.array([compute_frame_features("body", batch.frame(i))
                        for i in range(len(batch))])
    np.testing.assert_allclose(frame_x, x, rtol=1e-5, atol=1e-4)


@pytest.mark.parametrize("which", ["cad60", "simulated"])
def test_untaught_scored_against_the_predicted_class_first_is_unchanged(which, cad60_model,
                                                                         pose_model):
    """``untaught(x, predicted)`` scores a frame against its predicted class first and
    against every class only when it is not clearly inside that one: the same answers as
    scoring every frame against every class, whatever the predicted classes are."""
    model = cad60_model if which == "cad60" else pose_model
    novelty = model.novelty_
    batch = FrameBatch.concat([_cad60(), _utkinect(), _unsure()])
    x = compute_features("body", batch.select(batch.tracked))
    want = novelty.score(x) > novelty.threshold
    assert want.any() and not want.all()
    k = len(model.classes_)
    tree = np.argmax(model.tree_.predict_proba(x), axis=1)
    shuffled = np.random.default_rng(3).integers(0, k, len(x))
    for predicted in (tree, shuffled, np.zeros(len(x), dtype=int)):
        np.testing.assert_array_equal(novelty.untaught(x, predicted), want)
    np.testing.assert_array_equal(novelty.untaught(x), want)


def test_the_float32_tree_walk_decides_as_float64_at_every_threshold(cad60_model, pose_model):
    """float32 rows are compared with the largest float32 at or below each threshold: at,
    just above and just below every threshold (and missing), the nodes reached are those of
    the same rows walked in float64."""
    for model in (cad60_model, pose_model):
        tree = model.tree_
        x = compute_features("body", _cad60())[:40]
        inner = np.flatnonzero(~tree.is_leaf)
        rows = []
        for node in inner.tolist():
            t32 = np.float32(tree.threshold[node])
            for v in (t32, np.nextafter(t32, np.float32(np.inf)),
                      np.nextafter(t32, np.float32(-np.inf)), np.float32(np.nan)):
                block = x.copy()
                block[:, tree.feature[node]] = v
                rows.append(block)
        table = np.concatenate(rows)
        assert table.dtype == np.float32
        np.testing.assert_array_equal(tree.apply(table), tree.apply(table.astype(np.float64)))
        np.testing.assert_array_equal(tree.predict_proba(table),
                                      [tree.predict_proba_one(row) for row in table])


@pytest.mark.parametrize("columns", [None, GROUPS[-4], GROUPS[-2], []],
                         ids=["all", "parts", "raised", "none"])
def test_the_column_major_table_holds_the_same_values(batch, columns):
    """``order="F"`` (the batch prediction's table) is the row-major matrix bit for bit."""
    want = compute_features("body", batch, columns)
    got = compute_features("body", batch, columns, order="F")
    assert got.flags.f_contiguous and got.shape == want.shape and got.dtype == np.float32
    assert _same_bits(got, want)


def test_the_tree_walks_a_column_major_table_as_a_row_major_one(cad60_model, pose_model):
    for model in (cad60_model, pose_model):
        x = compute_features("body", FrameBatch.concat([_cad60(), _unsure()]))
        x[::7, 3] = np.nan
        nodes = model.tree_.apply(x)
        np.testing.assert_array_equal(model.tree_.apply(np.asfortranarray(x)), nodes)
        np.testing.assert_array_equal(model.tree_.apply(np.asfortranarray(x[::3])), nodes[::3])


def _at_the_bounds(novelty, x: np.ndarray, predicted: np.ndarray) -> tuple[np.ndarray, list]:
    """Frames of ``x`` (taught ones) with one body part moved to where its score against
    a class is the threshold, a little inside and outside it, and the float32 values
    either side of those: every edge of the batch check's bounds (``_boxes``), with the
    class each frame is moved against."""
    from poseapp.learning.novelty import _HEAD_DEG_PER_DEG, THIGH_TOLERANCE_DEG

    thr = novelty.threshold
    steps = thr + np.array([-3e-4, -1.0001e-4, -1e-4, -0.9999e-4, -1e-6, 0.0, 1e-6, 1e-4, 0.1])
    index = novelty.index
    rows, classes = [], []

    def add(base: np.ndarray, cols: list[int], values: np.ndarray, c: int) -> None:
        for v in np.atleast_2d(values):
            v32 = v.astype(np.float32)
            for near in (v32, np.nextafter(v32, np.float32(np.inf)),
                         np.nextafter(v32, np.float32(-np.inf))):
                row = base.copy()
                row[cols] = near
                rows.append(row)
                classes.append(c)

    for c in range(len(novelty.lo)):
        mine = np.flatnonzero(predicted == c)
        if not len(mine):
            continue
        base = x[mine[len(mine) // 2]]
        for part in range(4):
            lo, hi = novelty.lo[c, part], novelty.hi[c, part]
            if np.isnan(lo):
                continue
            ends = np.concatenate((lo - (1 + steps) * novelty.tol_lo[c, part],
                                   hi + (1 + steps) * novelty.tol_hi[c, part]))
            if part == 1:  # the head: compared with the arm down, held as sin(asin-degrees)
                ends = np.sin(np.radians(np.clip(ends / _HEAD_DEG_PER_DEG, -90, 90)))
                ends = np.concatenate((ends, [3.0, -3.0]))  # (beyond sin's range)
                row = base.copy()
                row[index[3]] = -60.0
                add(row, [index[1]], ends[:, None], c)
            elif part >= 2:  # the arm: compared when raised
                row = base.copy()
                row[index[3]] = max(novelty.arm_raised_deg, min(novelty.hi[c, 3], 60.0))
                add(row, [index[part]], ends[:, None], c)
            else:
                add(base, [index[part]], ends[:, None], c)
        for side in range(2):
            ref = novelty.thigh[c, side]
            if np.isnan(ref).any():
                continue
            perp = np.cross(ref, [0.0, 0.0, 1.0] if abs(ref[2]) < 0.9 else [1.0, 0.0, 0.0])
            perp /= np.linalg.norm(perp)
            angles = np.radians(np.clip(
                novelty.thigh_allow[c, side] + THIGH_TOLERANCE_DEG * steps, 0.0, 180.0))
            vectors = np.cos(angles)[:, None] * ref + np.sin(angles)[:, None] * perp
            # (and sizes whose float32 squares underflow or overflow)
            vectors = np.concatenate((vectors, 1e-22 * vectors, 1e22 * vectors))
            add(base, list(index[4 + 3 * side : 7 + 3 * side]), vectors, c)
    return np.array(rows, dtype=np.float32), classes


@pytest.mark.parametrize("which", ["cad60", "simulated"])
def test_untaught_at_the_edges_of_the_batch_check(which, cad60_model, pose_model):
    """The batch check against the predicted class (bounds on the feature values, float32)
    only ever lets through frames the scores call taught: frames moved to every edge of
    every class's ranges, a hair either side, get the answers of scoring them against
    every class, whatever class they are said to be, in either memory order and as
    float64."""
    model = cad60_model if which == "cad60" else pose_model
    novelty = model.novelty_
    batch = FrameBatch.concat([_cad60(), _utkinect(), _unsure()])
    x = compute_features("body", batch.select(batch.tracked))
    predicted = np.argmax(model.tree_.predict_proba(x), axis=1)
    taught = ~novelty.untaught(x, predicted)
    edges, classes = _at_the_bounds(novelty, x[taught], predicted[taught])
    want = novelty.score(edges) > novelty.threshold
    assert want.any() and not want.all()
    # some frames sit between the check's bounds and the threshold: scored, and taught
    inside = novelty._inside_predicted(edges, np.array(classes), novelty._boxes())
    assert (~inside & ~want).any() and inside.any()
    for predicted in (np.array(classes), np.zeros(len(edges), dtype=int),
                      np.random.default_rng(5).integers(-1, len(novelty.lo) + 1, len(edges))):
        np.testing.assert_array_equal(novelty.untaught(edges, predicted), want)
        np.testing.assert_array_equal(novelty.untaught(np.asfortranarray(edges), predicted),
                                      want)
        np.testing.assert_array_equal(novelty.untaught(edges.astype(np.float64), predicted),
                                      want)
