"""PoseModel: training, prediction paths, pruning choice, warnings, the safe model file."""

from __future__ import annotations

import gzip
import json

import numpy as np
import pytest
from builders import TURNED, synthetic_batch

from poseapp.events import ALL_LABELS
from poseapp.learning.features import compute_features
from poseapp.learning.model_selection import confusion_warnings, default_groups
from poseapp.learning.modelfile import TreeArrays
from poseapp.learning.tree import ModelFileError, PoseModel


@pytest.fixture(scope="module")
def trained() -> PoseModel:
    return PoseModel().fit(synthetic_batch(TURNED, 400, seed=1, wander=False))


def test_fit_predict_generalises_to_other_people_and_places(trained):
    test = synthetic_batch(TURNED, 300, seed=7, size=1.15)
    assert list(trained.classes_) == sorted(TURNED)
    assert (trained.predict(test) == test.labels).mean() > 0.98
    proba = trained.predict_proba(test)
    assert proba.shape == (len(test), 3)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    summary = trained.training_summary
    assert summary["frames"] == 1200 and summary["feature_set"] == "body"
    assert summary["cross_validation"]["accuracy"] > 0.95
    assert summary["frames_per_label"] == {label: 400 for label in sorted(TURNED)}


def test_unlabelled_and_lost_frames_are_skipped():
    batch = synthetic_batch(TURNED, 100, seed=2)
    batch.labels[:50] = None
    batch.conf[100:130] = 0.0
    model = PoseModel(ccp_alpha=0.0).fit(batch)
    assert model.training_summary["frames"] == 300 - 50 - 30
    assert model.training_summary["skipped_frames"] == {"unlabelled": 50, "tracking_lost": 30}
    with pytest.raises(ValueError, match="only one label"):
        PoseModel().fit(synthetic_batch(TURNED[:1], 50))


def test_frame_path_equals_batch_path(trained):
    test = synthetic_batch(ALL_LABELS, 20, seed=3)
    test.conf[::7, 5] = 0.0  # lost left hand: NaN features go the way sklearn sends them
    test.pos[::7, 5] = 0.0  # lost: no position
    batch = trained.predict_proba(test)
    frames = [test.frame(i) for i in range(len(test))]
    single = [trained.predict_proba_frame(f) for f in frames]
    np.testing.assert_allclose(np.array(single), batch)  # speed: bench/live_latency.py


def test_own_tree_walk_matches_sklearn_with_missing_values():
    from sklearn.tree import DecisionTreeClassifier

    train = synthetic_batch(ALL_LABELS, 60, seed=4)
    train.conf[::5, [5, 8]] = 0.0
    train.pos[::5, [5, 8]] = 0.0  # lost: no position
    x = compute_features("body", train)
    y = train.labels.astype(str)
    tree = DecisionTreeClassifier(criterion="entropy", min_samples_leaf=2).fit(x, y)
    arrays = TreeArrays.from_sklearn(tree.tree_)
    test = synthetic_batch(ALL_LABELS, 30, seed=5)
    test.conf[::3, [5, 8, 13]] = 0.0
    test.pos[::3, [5, 8, 13]] = 0.0  # lost: no position
    xt = compute_features("body", test)
    assert np.isnan(xt).any()
    np.testing.assert_allclose(arrays.predict_proba(xt), tree.predict_proba(xt))
    for row in xt[:50]:
        np.testing.assert_allclose(arrays.predict_proba_one(row), tree.predict_proba(row[None])[0])


def test_pruning_picks_a_simpler_tree_on_noisy_labels():
    batch = synthetic_batch(TURNED, 300, seed=6, noise=0.03)
    rng = np.random.default_rng(0)
    flip = rng.random(len(batch)) < 0.15
    batch.labels[flip] = rng.choice(TURNED, flip.sum())
    full = PoseModel(ccp_alpha=0.0).fit(batch)
    pruned = PoseModel().fit(batch)
    assert pruned.training_summary["ccp_alpha"] > 0
    assert pruned.tree_.n_leaves < full.tree_.n_leaves / 3


def test_groups_are_never_shuffled_frames():
    labels = np.array(["A"] * 10 + ["B"] * 10, dtype=object)
    groups, how = default_groups(labels, np.ones(20, dtype=int), n_folds=5)
    assert how == "by contiguous block of each segment"
    assert groups.tolist() == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4] * 2
    labels2 = np.array(["A"] * 5 + ["B"] * 5 + ["A"] * 5 + ["B"] * 5, dtype=object)
    groups2, how2 = default_groups(labels2, None)
    assert how2 == "by recording segment" and groups2.tolist() == [0] * 5 + [1] * 5 + [2] * 5 + [3] * 5
    _, how3 = default_groups(labels, np.repeat([1, 2, 3, 4], 5))
    assert how3 == "by user"


def test_same_body_pose_is_warned_in_plain_words():
    labels = ("STAND_TURNED_FORWARD", "STAND_LOOKING_FORWARD", "STAND_TURNED_LEFT")
    model = PoseModel().fit(synthetic_batch(labels, 300, seed=8))
    warnings = [w for w in model.training_summary["warnings"] if w["kind"] == "confused_labels"]
    assert len(warnings) == 1
    assert set(warnings[0]["labels"]) == {"STAND_TURNED_FORWARD", "STAND_LOOKING_FORWARD"}
    assert "same body pose" in warnings[0]["message"]
    assert warnings[0]["fraction"] > 0.3
    assert confusion_warnings(np.eye(3) * 10, ["A", "B", "C"]) == []


def test_auto_chooses_by_cross_validation():
    model = PoseModel(feature_set="auto").fit(synthetic_batch(TURNED, 200, seed=9))
    assert model.feature_set in ("all", "orientation", "body")
    scores = model.training_summary["feature_set_cv_accuracy"]
    assert set(scores) == {"all", "orientation", "body"}
    assert scores[model.feature_set] == max(scores.values())


@pytest.mark.parametrize("name", ["model.json", "model.json.gz"])
def test_save_load_roundtrip(trained, tmp_path, name):
    path = tmp_path / name
    trained.save(path)
    loaded = PoseModel.load(path)
    test = synthetic_batch(TURNED, 50, seed=10)
    np.testing.assert_array_equal(loaded.predict_proba(test), trained.predict_proba(test))
    assert loaded.language == "es" and loaded.feature_set == "body"
    assert loaded.training_summary["frames"] == 1200
    assert loaded.describe() == trained.describe()
    raw = path.read_bytes()
    assert b"pickle" not in raw and (name.endswith(".gz") == (raw[:2] == b"\x1f\x8b"))


def _doc(trained, tmp_path):
    path = tmp_path / "m.json"
    trained.save(path)
    return path, json.loads(path.read_text())


def _resign(doc):
    from poseapp.learning.modelfile import canonical_digest

    doc["sha256"] = canonical_digest(doc["payload"])
    return doc


def test_refuses_truncated_edited_invalid_and_future_files(trained, tmp_path):
    path, doc = _doc(trained, tmp_path)
    bad = tmp_path / "bad.json"

    def refused(text_or_doc, match):
        data = text_or_doc if isinstance(text_or_doc, (str, bytes)) else json.dumps(text_or_doc)
        if isinstance(data, str):
            data = data.encode()
        bad.write_bytes(data)
        with pytest.raises(ModelFileError, match=match):
            PoseModel.load(bad)

    text = path.read_text()
    refused(text[: len(text) // 2], "truncated or not JSON")
    refused(gzip.compress(text.encode())[:100], "truncated or damaged")
    edited = json.loads(text)
    edited["payload"]["tree"]["threshold"][0] += 1.0
    refused(edited, "checksum mismatch")
    future = json.loads(text)
    future["version"] = 99
    refused(future, "newer than this poseapp")
    refused({"hello": 1}, "not a poseapp model file")
    broken = _resign(json.loads(text))
    broken["payload"]["tree"]["children_left"][0] = 10_000
    refused(_resign(broken), "out of range")
    short = json.loads(text)
    short["payload"]["tree"]["feature"].pop()
    refused(_resign(short), "differ in length")
    names = json.loads(text)
    names["payload"]["feature_names"][0] = "shoe_size"
    refused(_resign(names), "feature names do not match")
    cyc = json.loads(text)
    cyc["payload"]["tree"]["children_right"][0] = cyc["payload"]["tree"]["children_left"][0]
    refused(_resign(cyc), "do not form a tree|out of range")
    with pytest.raises(ModelFileError, match="no such model file"):
        PoseModel.load(tmp_path / "missing.json")


def test_describe_reads_like_j48_and_dot_is_valid(trained):
    text = trained.describe()
    first = text.splitlines()[3]
    assert " <= " in first and first.split(" <= ")[0] in ("torso_yaw", "torso_orient_yaw",
                                                          "head_yaw")
    assert "Number of Leaves  : \t3" in text and "Size of the tree : \t5" in text
    assert "STAND_TURNED_RIGHT (400.0)" in text
    dot = trained.to_dot()
    assert dot.startswith("digraph") and dot.count("->") == 4


def test_real_kinect_recordings_sit_against_stand():
    """Real CAD-60 data: trained on four recordings, the other two are recognised."""

    from conftest import CAD60_DIR, require

    from poseapp.formats.cad60 import read_cad60
    from poseapp.skeleton import FrameBatch

    root = CAD60_DIR
    require(root.is_dir(), f"{root} (CAD-60 subject 1) is not available")
    stand, sit = ("0512172825", "0512171649", "0512175502"), ("0512174513", "0512174643",
                                                              "0512170134")
    data = {r: read_cad60(root / f"{r}.txt", label="STAND" if r in stand else "SIT")
            for r in stand + sit}
    held_out = ("0512172825", "0512174643")  # still; relaxing on couch (lying back)
    train = FrameBatch.concat([b for r, b in data.items() if r not in held_out])
    test = FrameBatch.concat([data[r] for r in held_out])
    test = test.select(test.tracked)
    model = PoseModel().fit(train)
    assert (model.predict(test) == test.labels).mean() > 0.95


def test_equally_good_splits_are_chosen_by_their_margin():
    """Two features separate the classes perfectly (equal gain): the one whose gap is wide
    compared with the classes' own spread wins, whatever its column."""
    from poseapp.learning.tree.builder import grow_tree

    rng = np.random.default_rng(0)
    y = np.repeat([0, 1], 200)
    narrow = np.where(y == 0, rng.uniform(0.0, 1.0, 400), rng.uniform(1.05, 2.0, 400))
    wide = np.where(y == 0, rng.normal(0.0, 0.1, 400), rng.normal(5.0, 0.1, 400))
    for columns, wide_index in (((narrow, wide), 1), ((wide, narrow), 0)):
        tree, risk = grow_tree(np.stack(columns, axis=1).astype(np.float32), y, 2)
        assert tree.feature[0] == wide_index and tree.n_leaves == 2
        assert 1.0 < tree.threshold[0] < 4.0
        assert risk[0] == pytest.approx(1.0) and risk[1] == risk[2] == 0.0
    # a clearly better gain still beats a wide margin that separates less
    z = np.repeat(np.arange(8), 50)
    good = z.astype(float) + rng.normal(0, 0.05, 400)  # halves the classes: 1 bit
    lonely = np.where(z == 7, 100.0, 0.0) + rng.normal(0, 0.05, 400)  # one class: 0.54 bit
    tree, _ = grow_tree(np.stack((lonely, good), axis=1), z, 8)
    assert tree.feature[0] == 1 and 3.0 < tree.threshold[0] < 4.0


def test_missing_values_go_to_the_larger_child():
    train = synthetic_batch(ALL_LABELS, 40, seed=11)
    train.conf[::3, [5, 8, 11, 13]] = 0.0
    train.pos[::3, [5, 8, 11, 13]] = 0.0  # lost: no position
    model = PoseModel(ccp_alpha=0.0).fit(train)
    tree = model.tree_
    internal = np.flatnonzero(~tree.is_leaf)
    sizes = tree.value.sum(axis=1)
    assert len(internal) > 5
    for node in internal:
        left, right = tree.children_left[node], tree.children_right[node]
        assert tree.missing_go_to_left[node] == (sizes[left] >= sizes[right])


def test_the_same_body_pose_is_split_last():
    """Labels of one body pose (a group) are one class for the split choice until a node
    holds nothing else: here splitting A from B would gain more, but A and B are a group."""
    from poseapp.learning.model_selection import same_pose_groups
    from poseapp.learning.tree.builder import grow_tree

    rng = np.random.default_rng(1)
    y = np.repeat([0, 1, 2], [100, 100, 50])  # A, B, C
    a_vs_bc = np.where(y == 0, 0.0, 1.0) + rng.normal(0, 0.05, 250)
    ab_vs_c = np.where(y == 2, 1.0, 0.0) + rng.normal(0, 0.05, 250)
    x = np.stack((a_vs_bc, ab_vs_c), axis=1)
    assert grow_tree(x, y, 3)[0].feature[0] == 0
    grouped, _ = grow_tree(x, y, 3, group=np.array([0, 0, 2]))
    assert grouped.feature[0] == 1 and grouped.n_leaves == 3  # then A | B below
    classes = np.array(["SIT_LOOKING_FORWARD", "SIT_TURNED_FORWARD", "STAND_LOOKING_FORWARD",
                        "STAND_TURNED_FORWARD", "STAND_TURNED_LEFT"])
    assert same_pose_groups(classes).tolist() == [0, 0, 2, 2, 4]


def test_one_teacher_is_recognised_in_other_people():
    """The demo's situation on the simulator: one teacher, six poses, two other people."""
    from poseapp.sim.people import Person
    from poseapp.sim.recordings import simulate_batch

    poses = ("STAND_TURNED_FORWARD", "STAND_TURNED_LEFT", "STAND_TURNED_RIGHT",
             "STAND_POINTING_RIGHT", "SIT_LOOKING_LEFT", "SIT_POINTING_FORWARD")
    teacher = Person(1.72, seed=11)
    others = [Person(1.60, pointing_arm="left", seed=23), Person(1.85, seed=24)]
    train = simulate_batch([teacher], poses, 6.0, wander=True, seed=1)
    test = simulate_batch(others, poses, 4.0, wander=True, seed=2)
    train = train.select(train.tracked & np.array([v is not None for v in train.labels]))
    test = test.select(test.tracked & np.array([v is not None for v in test.labels]))
    model = PoseModel().fit(train)
    assert (model.predict(test) == test.labels).mean() > 0.95
