"""Untaught poses: the pose-parts novelty model, the model file, evaluate's report, the
live hook (on by default) and recognize's command line."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from poseapp.cli import main
from poseapp.events import ALL_LABELS, UNKNOWN
from poseapp.formats.jsonl import write_frames
from poseapp.learning.features import feature_names
from poseapp.learning.modelfile import canonical_digest
from poseapp.learning.novelty import (
    FAR,
    ClassSpreadModel,
    PosePartsModel,
    has_parts,
    novelty_from_json,
)
from poseapp.learning.tree import ModelFileError, PoseModel
from poseapp.live.teller import sentence
from poseapp.live.tracker import PoseTracker, TrackerSettings
from poseapp.sim.people import random_people
from poseapp.sim.recordings import simulate_batch

TAUGHT = ("STAND_TURNED_LEFT", "STAND_LOOKING_FORWARD", "STAND_POINTING_RIGHT",
          "SIT_LOOKING_LEFT")
#: Untaught poses that differ from every taught one in one body part at least.
UNTAUGHT = ("STAND_TURNED_RIGHT", "STAND_LOOKING_RIGHT", "STAND_POINTING_LEFT",
            "SIT_POINTING_FORWARD", "SIT_TURNED_RIGHT")
NAMES = feature_names("body")


def labelled(batch):
    return batch.select(batch.tracked & np.array([v is not None for v in batch.labels]))


@pytest.fixture(scope="module")
def teacher():
    return labelled(simulate_batch(random_people(1, seed=31), TAUGHT, 6.0, wander=True, seed=31))


@pytest.fixture(scope="module")
def others():
    """Two other people doing the taught and the untaught poses."""
    return labelled(simulate_batch(random_people(2, seed=77), TAUGHT + UNTAUGHT, 3.0,
                                   wander=True, seed=77))


@pytest.fixture(scope="module")
def model(teacher) -> PoseModel:
    return PoseModel().fit(teacher)


def _taught_mask(batch):
    return np.isin(batch.labels.astype(str), TAUGHT)


# ---------------------------------------------------------------- the novelty model itself
def test_a_body_model_gets_the_pose_parts_model(model):
    assert has_parts(NAMES)
    assert isinstance(model.novelty_, PosePartsModel)


def test_other_people_taught_poses_pass_and_untaught_poses_are_rejected(model, others):
    x = model.features(others)
    rejected = model.untaught(x)
    taught = _taught_mask(others)
    assert rejected[taught].mean() <= 0.03
    for label in UNTAUGHT:
        share = rejected[others.labels.astype(str) == label].mean()
        assert share >= 0.8, f"{label}: only {share:.0%} rejected"


def test_the_nearest_class_decides_not_the_one_the_tree_chose(model, teacher):
    x = model.features(teacher)
    novelty = model.novelty_
    taught = novelty.score(x) == 0.0
    assert taught.mean() > 0.97  # the teacher's own frames are inside their classes
    wrong = (np.argmax(model.predict_proba_features(x), axis=1) + 1) % len(model.classes_)
    np.testing.assert_array_equal(novelty.untaught(x, wrong), novelty.untaught(x))


def test_a_raised_arm_where_no_taught_pose_has_one_is_far(teacher):
    use = np.isin(teacher.labels.astype(str), ["STAND_TURNED_LEFT", "STAND_LOOKING_FORWARD"])
    sub = teacher.select(use)
    x = PoseModel().features(sub)
    y = np.unique(sub.labels.astype(str), return_inverse=True)[1]
    novelty = PosePartsModel.fit(x, y, 2, NAMES)
    arm = x.copy()
    col = NAMES.index("raised_arm_elevation")
    arm[:, col] = 10.0  # every frame now holds an arm out
    assert (novelty.class_scores(arm) >= FAR).all()
    assert novelty.untaught(arm).all()


def test_the_head_is_not_compared_while_the_arm_points(model, teacher):
    """People follow a pointing arm with the head by very different amounts."""
    labels = teacher.labels.astype(str)
    x = model.features(teacher.select(labels == "STAND_POINTING_RIGHT"))
    head = NAMES.index("head_turn")
    turned = x.copy()
    turned[:, head] = 1.0  # head turned far left while pointing right
    assert model.novelty_.score(turned).max() == model.novelty_.score(x).max()
    # ... but it is while the arms rest: looking far the other way is not looking forward
    y = model.features(teacher.select(labels == "STAND_LOOKING_FORWARD"))
    y[:, head] = -1.0
    assert model.novelty_.untaught(y).mean() > 0.9


def test_missing_parts_are_not_compared(model, others):
    """A position-only stream has no head yaw: the other parts still decide."""
    x = model.features(others)
    x[:, NAMES.index("head_turn")] = np.nan
    rejected = model.untaught(x)
    labels = others.labels.astype(str)
    assert rejected[_taught_mask(others)].mean() <= 0.03
    assert rejected[labels == "SIT_POINTING_FORWARD"].mean() >= 0.8
    assert np.isfinite(model.novelty_.score(np.full((3, len(NAMES)), np.nan))).all()


def test_feature_sets_without_body_parts_keep_the_class_spread_model(teacher):
    model = PoseModel(feature_set="orientation").fit(teacher)
    assert isinstance(model.novelty_, ClassSpreadModel)
    assert model.untaught(model.features(teacher)).mean() < 0.02


# ---------------------------------------------------------------- the model file
def _rewrite(path, change):
    doc = json.loads(path.read_text())
    change(doc["payload"])
    doc["sha256"] = canonical_digest(doc["payload"])
    path.write_text(json.dumps(doc))


def test_the_novelty_model_survives_the_model_file(model, others, tmp_path):
    path = tmp_path / "m.json"
    model.save(path)
    loaded = PoseModel.load(path)
    x = model.features(others)
    np.testing.assert_array_equal(loaded.untaught(x), model.untaught(x))
    assert json.loads(path.read_text())["payload"]["novelty"]["kind"] == "pose-parts"


@pytest.mark.parametrize("change, reason", [
    (lambda p: p["novelty"]["tol_lo"][0].__setitem__(0, -1.0), "out of range"),
    (lambda p: p["novelty"].__setitem__("lo", [[1.0]]), "shape"),
    (lambda p: p["novelty"].__setitem__("kind", "hyperspheres"), "unknown novelty model kind"),
    (lambda p: p["novelty"].__setitem__("version", 9), "version 9 is not supported"),
    (lambda p: p["novelty"].__setitem__("threshold", "high"), "threshold"),
])
def test_a_damaged_novelty_model_is_refused_with_the_reason(model, tmp_path, change, reason):
    path = tmp_path / "m.json"
    model.save(path)
    _rewrite(path, change)
    with pytest.raises(ModelFileError, match=reason):
        PoseModel.load(path)


def test_old_model_files_still_load(model, teacher, tmp_path):
    """Files from before pose parts hold the class-spread model (no "kind") or none."""
    path = tmp_path / "old.json"
    model.save(path)
    x = model.features(teacher)
    y = np.unique(teacher.labels.astype(str), return_inverse=True)[1]
    predicted = np.argmax(model.predict_proba_features(x), axis=1)
    old = ClassSpreadModel.fit(x, y, len(model.classes_), predicted).to_json()
    del old["kind"]
    _rewrite(path, lambda p: p.__setitem__("novelty", old))
    loaded = PoseModel.load(path)
    assert isinstance(loaded.novelty_, ClassSpreadModel)
    assert loaded.untaught(x).mean() < 0.02
    _rewrite(path, lambda p: p.pop("novelty"))
    assert not PoseModel.load(path).untaught(x).any()  # nothing to tell: nothing rejected


def test_novelty_from_json_refuses_parts_for_features_without_them(model):
    with pytest.raises(ValueError, match="has none|have none"):
        novelty_from_json(model.novelty_.to_json(), len(model.classes_),
                          feature_names("orientation"))


# ---------------------------------------------------------------- live: on by default
def test_rejection_is_on_by_default_and_gives_unknown_not_a_pose(model, others):
    assert TrackerSettings().reject_untaught
    labels = others.labels.astype(str)
    shown = others.select((labels == "SIT_POINTING_FORWARD") & (others.user == others.user[0]))
    cfg = TrackerSettings()
    batch_events = [e.label for e in PoseTracker(model, cfg).update_batch(shown)]
    live = PoseTracker(model, cfg)
    frame_events = [e.label for i in range(len(shown)) for e in live.update(shown.frame(i))]
    assert frame_events == batch_events == [UNKNOWN]
    off = PoseTracker(model, TrackerSettings(reject_untaught=False)).update_batch(shown)
    assert off and all(e.label in TAUGHT for e in off)  # the tree alone names a taught pose


def test_taught_poses_of_another_person_are_still_announced(model, others):
    user = others.user[0]
    labels = others.labels.astype(str)
    shown = others.select(_taught_mask(others) & (others.user == user))
    said = [e.label for e in PoseTracker(model).update_batch(shown)]
    assert UNKNOWN not in said
    assert set(said) == set(labels[_taught_mask(others) & (others.user == user)])


# ---------------------------------------------------------------- the command line
@pytest.fixture(scope="module")
def files(tmp_path_factory, teacher, others):
    folder = tmp_path_factory.mktemp("untaught")
    write_frames(folder / "teacher.jsonl", teacher)
    write_frames(folder / "others.jsonl", others)
    labels = others.labels.astype(str)
    pose = others.select(labels == "STAND_POINTING_LEFT")
    pose.labels[:] = None  # a recording as a user has it: nobody labelled it
    write_frames(folder / "untaught.jsonl", pose)
    assert main(["train", str(folder / "teacher.jsonl"), "-o", str(folder / "m.json")]) == 0
    return folder


def test_evaluate_json_reports_rejected_taught_and_untaught_frames(files, others, capsys):
    capsys.readouterr()
    assert main(["evaluate", "--model", str(files / "m.json"), str(files / "others.jsonl"),
                 "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    untaught = ~_taught_mask(others)
    assert report["untaught"]["frames"] == int(untaught.sum())
    assert report["untaught"]["rejected"] >= 0.85
    assert 0.0 <= report["rejected"] <= 0.03


def test_recognize_says_none_of_the_taught_poses_for_an_untaught_pose(files, capsys):
    capsys.readouterr()
    assert main(["recognize", "--headless", "--no-voice", "--model", str(files / "m.json"),
                 "--frames", str(files / "untaught.jsonl")]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines() if line]
    poses = [r for r in lines if r.get("event") == "pose"]
    assert poses and all(r["label"] == UNKNOWN for r in poses), poses
    assert {r["sentence"] for r in poses} == {sentence(UNKNOWN, "es")}  # not a pose's sentence
    assert main(["recognize", "--headless", "--no-voice", "--no-reject-untaught", "--model",
                 str(files / "m.json"), "--frames", str(files / "untaught.jsonl")]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines() if line]
    assert {r["label"] for r in lines if r.get("event") == "pose"} & set(ALL_LABELS)


def test_the_strict_threshold_rejects_everything(model, teacher):
    strict = copy.deepcopy(model)
    strict.novelty_.threshold = -1.0
    assert strict.untaught(model.features(teacher)).all()


def test_the_one_frame_path_decides_as_the_table_path(model, others):
    """The live path (plain Python, nearest class searched from the tree's answer) gives the
    batch path's answer on every frame, taught or not, with parts missing or not."""
    x = model.features(others).astype(np.float64)
    rng = np.random.default_rng(0)
    x[rng.random(len(x)) < 0.2, NAMES.index("head_turn")] = np.nan
    x[rng.random(len(x)) < 0.1, NAMES.index("left_thigh_dir_up")] = np.nan
    x[rng.random(len(x)) < 0.05, NAMES.index("raised_arm_elevation")] = np.nan
    novelty = model.novelty_
    table = novelty.untaught(x)
    first = np.argmax(model.predict_proba_features(x), axis=1)
    one = np.array([novelty.untaught_one(row, int(c)) for row, c in zip(x, first, strict=True)])
    np.testing.assert_array_equal(one, table)
    assert 0.1 < table.mean() < 0.9  # both kinds of frame were there


def test_a_class_taught_with_the_arm_both_raised_and_resting_accepts_both(teacher):
    """One label from several recordings (CAD-60's standing: on the phone, at a whiteboard,
    still): frames of either arm state are taught; a state the class never held is not."""
    labels = teacher.labels.astype(str)
    mixed = teacher.select(np.isin(labels, ["STAND_LOOKING_FORWARD", "STAND_POINTING_RIGHT",
                                            "SIT_LOOKING_LEFT"]))
    y_names = mixed.labels.astype(str)
    merged = np.where(y_names == "SIT_LOOKING_LEFT", 1, 0)  # standing = forward + pointing
    x = PoseModel().features(mixed)
    novelty = PosePartsModel.fit(x, merged, 2, NAMES)
    assert 0.3 < novelty.raised[0] < 0.7 and novelty.raised[1] == 0.0
    assert novelty.untaught(x).mean() < 0.02
    sitting = x[merged == 1].copy()
    sitting[:, NAMES.index("raised_arm_elevation")] = 10.0  # seated, but with an arm out
    scores = novelty.class_scores(sitting)
    assert (scores[:, 1] >= FAR).all()


def test_more_of_a_pose_s_own_movement_is_still_that_pose(teacher):
    """A teacher who turns right by 20 degrees and a person who turns by 57 take the same pose
    (the demo's teacher did): the movement that makes a class goes up to three times the
    teacher's amount further; further still it is not that pose."""
    labels = teacher.labels.astype(str)
    sub = teacher.select(np.isin(labels, ["STAND_TURNED_RIGHT", "STAND_LOOKING_FORWARD"]))
    y = (sub.labels.astype(str) == "STAND_TURNED_RIGHT").astype(int)
    x = PoseModel().features(sub)
    yaw = NAMES.index("torso_yaw")
    x[y == 1, yaw] = np.random.default_rng(3).normal(-20.0, 1.5, int(y.sum()))
    novelty = PosePartsModel.fit(x, y, 2, NAMES)
    probe = x[y == 1].copy()
    probe[:, yaw] = -57.0
    assert not novelty.untaught(probe).any()
    probe[:, yaw] = -100.0
    assert novelty.untaught(probe).all()


# ---------------------------------------------------------------- what one teacher cannot tell
def _two_classes(teacher, first, second):
    labels = teacher.labels.astype(str)
    sub = teacher.select(np.isin(labels, [first, second]))
    y = (sub.labels.astype(str) == second).astype(int)
    return PoseModel().features(sub), y


def test_a_class_with_a_free_arm_does_not_judge_its_direction(teacher):
    """Taught with the arm both raised and resting, a class does not care where the arm
    points; a class that holds it raised only still does."""
    x, y = _two_classes(teacher, "STAND_LOOKING_FORWARD", "STAND_POINTING_RIGHT")
    mixed = PosePartsModel.fit(x, np.zeros_like(y), 1, NAMES)  # one class, both arm states
    only_up = PosePartsModel.fit(x[y == 1], np.zeros(int(y.sum()), int), 1, NAMES)
    probe = x[y == 1].copy()
    probe[:, NAMES.index("raised_arm_yaw_rel_torso")] = 80.0  # pointing left instead
    assert not mixed.untaught(probe).any()
    assert only_up.untaught(probe).all()


def test_a_yaw_range_across_neutral_and_far_to_one_side_is_mirrored(teacher):
    """A class whose teacher faced forward and turned 100 degrees one way (standing at a
    whiteboard) takes a turn the other way too; a turned class does not (its facing differs
    from the other standing class's: a direction, judged)."""
    x, y = _two_classes(teacher, "STAND_LOOKING_FORWARD", "STAND_TURNED_LEFT")
    yaw = NAMES.index("torso_yaw")
    rng = np.random.default_rng(5)
    wide = x.copy()
    wide[y == 0, yaw] = rng.uniform(-5.0, 100.0, int((y == 0).sum()))
    wide[y == 1, yaw] = rng.uniform(65.0, 85.0, int(y.sum()))
    novelty = PosePartsModel.fit(wide, y, 2, NAMES)
    probe = wide.copy()
    probe[:, yaw] = -80.0
    assert not novelty.untaught(probe).any()
    scores = novelty.class_scores(probe)
    assert (scores[:, 0] <= 0).all() and (scores[:, 1] > 1).all()


def test_a_forward_pose_reaches_a_set_distance_from_neutral_not_from_the_teacher(teacher):
    """A teacher whose 'forward' leans 8-14 degrees to one side: away from neutral the class
    reaches twice his amount (or 22 degrees), not his end plus a margin, so 38 degrees to
    his side is a turn (it was accepted: 14 + 20 + a quarter of 20)."""
    x, y = _two_classes(teacher, "STAND_LOOKING_FORWARD", "SIT_LOOKING_LEFT")
    yaw = NAMES.index("torso_yaw")
    x[y == 0, yaw] = np.random.default_rng(6).uniform(8.0, 14.0, int((y == 0).sum()))
    novelty = PosePartsModel.fit(x, y, 2, NAMES)
    probe = x[y == 0].copy()
    assert 0 < y.sum() < len(y)
    for value, far in ((-15.0, False), (25.0, False), (38.0, True), (-35.0, True)):
        probe[:, yaw] = value
        assert (novelty.untaught(probe) == far).all(), value


def test_an_arm_between_resting_and_raised_is_not_compared(teacher):
    """A hand on the knee (-30 to -40 degrees) is neither a pointing arm nor a hanging one."""
    x, y = _two_classes(teacher, "STAND_LOOKING_FORWARD", "SIT_LOOKING_LEFT")
    novelty = PosePartsModel.fit(x, y, 2, NAMES)
    assert (novelty.raised == 0.0).all()
    probe = x.copy()
    col = NAMES.index("raised_arm_elevation")
    probe[:, col] = -35.0
    assert not novelty.untaught(probe).any()
    probe[:, col] = -25.0
    assert novelty.untaught(probe).all()
    assert all(novelty.untaught_one(row, 0) for row in probe[:20].astype(float))


def test_a_model_file_with_the_one_gate_of_before_keeps_it(model, tmp_path):
    """Files made before the band hold ``arm_raised_deg`` -40 only: -35 is raised there."""
    path = tmp_path / "m.json"
    model.save(path)

    def one_gate(payload):
        payload["novelty"]["arm_raised_deg"] = -40.0
        del payload["novelty"]["arm_resting_deg"]

    _rewrite(path, one_gate)
    loaded = PoseModel.load(path)
    assert loaded.novelty_.arm_raised_deg == loaded.novelty_.arm_resting_deg == -40.0
    _rewrite(path, lambda p: p["novelty"].__setitem__("arm_resting_deg", 10.0))
    with pytest.raises(ModelFileError, match="other part settings"):
        PoseModel.load(path)


def test_facing_is_judged_only_when_some_taught_pose_is_a_direction(teacher):
    """Sitting / standing taught facing the sensor: a person sitting at 45 degrees to it is
    sitting (the torso's yaw is against the line of sight: it says where the robot stands).
    So is it when the teacher sat turned 40-60 degrees and stood facing the sensor (where
    the chair was: a narrow real teacher, tests/unit/test_untaught_real.py). Once two taught
    poses of one position face differently (standing forward, standing turned), facing is a
    direction: a person standing at 45 degrees is far from the standing class."""
    labels = teacher.labels.astype(str)
    yaw = NAMES.index("torso_yaw")
    plain = teacher.select(np.isin(labels, ["STAND_LOOKING_FORWARD", "SIT_LOOKING_LEFT"]))
    x = PoseModel().features(plain)
    x[:, NAMES.index("head_turn")] = np.nan  # a position-only sensor: no look to see
    y = (plain.labels.astype(str) == "SIT_LOOKING_LEFT").astype(int)
    probe = x.copy()
    probe[:, yaw] = 45.0
    assert not PosePartsModel.fit(x, y, 2, NAMES).untaught(probe).any()
    rng = np.random.default_rng(7)
    sat_turned = x.copy()
    sat_turned[y == 1, yaw] = rng.uniform(-60.0, -40.0, int(y.sum()))
    novelty = PosePartsModel.fit(sat_turned, y, 2, NAMES)
    assert np.isnan(novelty.lo[:, 0]).all()
    assert not novelty.untaught(probe).any()
    # ... unless the teacher named the turn: a label with a side in it
    named = PosePartsModel.fit(sat_turned, y, 2, NAMES, labels=["STAND", "SIT_TURNED_RIGHT"])
    assert named.untaught(probe[y == 1]).all()
    assert np.isnan(PosePartsModel.fit(sat_turned, y, 2, NAMES,
                                       labels=["STAND", "SIT"]).lo[:, 0]).all()
    standing = x[y == 0]
    turned = standing.copy()
    turned[:, yaw] = rng.uniform(-60.0, -40.0, len(turned))
    two = np.concatenate([standing, turned])
    novelty = PosePartsModel.fit(two, np.repeat([0, 1], len(standing)), 2, NAMES)
    assert novelty.untaught(probe[y == 0]).all()
    # the same turn with a sitting class facing forward (another position): not a direction
    sat = x[y == 1]
    mixed = PosePartsModel.fit(np.concatenate([sat, turned]),
                               np.repeat([0, 1], [len(sat), len(turned)]), 2, NAMES)
    assert np.isnan(mixed.lo[:, 0]).all()


def test_a_model_taught_a_named_turn_judges_facing():
    """``PoseModel.fit`` passes the labels on: sitting forward and standing turned left (no
    two classes of one position) still judge facing, so standing turned right and sitting
    turned are none of the taught poses."""
    taught = ("SIT_TURNED_FORWARD", "STAND_TURNED_LEFT")
    teacher = labelled(simulate_batch(random_people(1, seed=41), taught, 6.0, wander=True,
                                      seed=41))
    model = PoseModel().fit(teacher)
    assert not np.isnan(model.novelty_.lo[:, 0]).any()
    shown = labelled(simulate_batch(random_people(1, seed=43), ("STAND_TURNED_RIGHT",
                                                                "SIT_TURNED_LEFT"), 3.0,
                                    wander=True, seed=43))
    assert model.untaught(model.features(shown)).mean() > 0.9
