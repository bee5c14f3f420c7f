"""Feature sets: names, order, invariances, robustness, speed of the per-frame path.

``synthetic_batch`` (also used by the other learning tests) builds labelled skeletons with
numpy: a rigid stick figure placed anywhere in the user area, turned, looking, pointing,
sitting or standing, with the OpenNI conventions (identity quaternion = facing the sensor,
hands and feet carry identity quaternions).
"""

from __future__ import annotations

import numpy as np
import pytest
from builders import TURNED, synthetic_batch

from poseapp.events import ALL_LABELS
from poseapp.learning.features import (
    FEATURE_SETS,
    compute_features,
    compute_frame_features,
    feature_names,
)
from poseapp.skeleton import JOINT_INDEX, TORSO


def test_names_and_sizes():
    assert FEATURE_SETS == ("all", "orientation", "body")
    names = feature_names("all")
    assert len(names) == 120
    assert names[:8] == ["head_pos_x", "head_pos_y", "head_pos_z", "head_orient_x",
                         "head_orient_y", "head_orient_z", "head_orient_w", "head_conf"]
    assert names[-1] == "right_foot_conf"
    assert len(feature_names("orientation")) == 75
    body = feature_names("body")
    for name in ("torso_yaw", "head_turn", "raised_hand_height_rel_shoulder",
                 "thigh_horizontal", "thighs_forward", "raised_forearm_dir_forward",
                 "raised_arm_yaw_rel_torso"):
        assert name in body
    assert len(set(body)) == len(body)
    with pytest.raises(ValueError, match="unknown feature set"):
        feature_names("colour")


def test_all_is_the_raw_frame_in_thesis_order():
    batch = synthetic_batch(TURNED, 5)
    x = compute_features("all", batch)
    assert x.dtype == np.float32 and x.shape == (15, 120)
    i = JOINT_INDEX["right_knee"] * 8
    np.testing.assert_allclose(x[:, i : i + 3], batch.pos[:, JOINT_INDEX["right_knee"]], rtol=1e-6)
    np.testing.assert_allclose(x[:, i + 3 : i + 7], batch.orient[:, JOINT_INDEX["right_knee"]],
                               rtol=1e-6, atol=1e-7)
    orient = compute_features("orientation", batch)
    np.testing.assert_array_equal(orient[:, :5], x[:, [3, 4, 5, 6, 7]])


@pytest.mark.parametrize("name", FEATURE_SETS)
def test_frame_path_equals_batch_path(name):
    batch = synthetic_batch(ALL_LABELS, 3)
    batch.conf[::4, [5, 11, 13]] = 0.0  # lost hand, foot, knee: NaN in both paths
    batch.pos[::4, [5, 11, 13]] = 0.0
    batch.conf[3, 8] = 0.0
    batch.conf[5:7, 0] = 0.0  # an unsure head: its position is used, not its orientation
    x = compute_features(name, batch)
    for i in range(len(batch)):
        np.testing.assert_allclose(compute_frame_features(name, batch.frame(i)), x[i],
                                   rtol=1e-5, atol=1e-4)


def test_body_features_mean_what_their_names_say():
    batch = synthetic_batch(("STAND_TURNED_LEFT", "STAND_TURNED_RIGHT", "STAND_LOOKING_LEFT",
                             "SIT_POINTING_RIGHT", "STAND_TURNED_FORWARD"), 200, noise=0.0)
    x = compute_features("body", batch)
    col = {n: i for i, n in enumerate(feature_names("body"))}
    by = {lab: x[batch.labels == lab] for lab in set(batch.labels)}
    yaw = col["torso_yaw"]
    assert 30 < np.median(by["STAND_TURNED_LEFT"][:, yaw]) < 60
    assert -60 < np.median(by["STAND_TURNED_RIGHT"][:, yaw]) < -30
    assert abs(np.median(by["STAND_TURNED_FORWARD"][:, yaw])) < 5
    head = col["head_turn"]
    assert np.median(by["STAND_LOOKING_LEFT"][:, head]) > np.sin(np.radians(80))
    assert abs(np.median(by["STAND_TURNED_LEFT"][:, head])) < np.sin(np.radians(20))
    thigh = col["right_thigh_dir_up"]
    assert np.median(by["SIT_POINTING_RIGHT"][:, thigh]) > -0.2
    assert np.median(by["STAND_TURNED_FORWARD"][:, thigh]) < -0.9
    thighs = col["thighs_forward"]
    assert np.median(by["SIT_POINTING_RIGHT"][:, thighs]) > 0.8
    assert abs(np.median(by["STAND_TURNED_FORWARD"][:, thighs])) < 0.2
    hand = col["raised_arm_dir_right"]
    assert np.median(by["SIT_POINTING_RIGHT"][:, hand]) > 0.5
    assert np.median(by["SIT_POINTING_RIGHT"][:, col["raised_arm_yaw_rel_torso"]]) < -45
    assert np.median(by["SIT_POINTING_RIGHT"][:, col["raised_hand_height_rel_shoulder"]]) > -0.2
    assert np.median(by["STAND_TURNED_FORWARD"][:, col["raised_hand_height_rel_shoulder"]]) < -0.5
    assert np.median(by["SIT_POINTING_RIGHT"][:, col["thigh_horizontal"]]) > 0.9
    assert np.median(by["STAND_TURNED_FORWARD"][:, col["thigh_horizontal"]]) < 0.3


def test_body_is_invariant_to_place_size_and_quaternion_sign():
    a = synthetic_batch(TURNED, 50, seed=3, wander=False, noise=0.0)
    b = synthetic_batch(TURNED, 50, seed=3, wander=False, noise=0.0)
    # move everyone 1 m to the side and make them 20 % taller: body stays, yaw is to the sensor
    shift = np.array([1.0, 0.0, 0.0])
    b.pos = (b.pos - b.pos[:, TORSO : TORSO + 1]) * 1.2 + b.pos[:, TORSO : TORSO + 1] + shift
    phi = np.arctan2(b.pos[:, TORSO, 0], b.pos[:, TORSO, 2]) - np.arctan2(
        a.pos[:, TORSO, 0], a.pos[:, TORSO, 2])
    # rotate the people about their torso so that they keep facing the sensor the same way
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    rel = b.pos - b.pos[:, TORSO : TORSO + 1]
    rx = c * rel[..., 0] + s * rel[..., 2]
    rz = -s * rel[..., 0] + c * rel[..., 2]
    b.pos = np.stack((rx, rel[..., 1], rz), -1) + b.pos[:, TORSO : TORSO + 1]
    half_s, half_c = np.sin(phi / 2)[:, None], np.cos(phi / 2)[:, None]
    qx, qy, qz, qw = (b.orient[..., k] for k in range(4))
    b.orient = np.stack((half_c * qx + half_s * qz, half_c * qy + half_s * qw,
                         half_c * qz - half_s * qx, half_c * qw - half_s * qy), -1)
    b.orient[:, [5, 8, 11, 14]] = (0, 0, 0, 1)
    b.orient[::2] *= -1  # q and -q are the same rotation
    xa, xb = compute_features("body", a), compute_features("body", b)
    # angles in degrees to 0.1 (the body's up axis leans a little with the knees, so the
    # sensor's elevation enters the yaw a hair), ratios and directions to 2e-3
    names = feature_names("body")
    degrees = np.array([n.endswith(("_yaw", "_angle", "_twist", "_pitch", "_torso",
                                    "_elevation")) for n in names])
    np.testing.assert_allclose(xa[:, degrees], xb[:, degrees], atol=0.1)
    np.testing.assert_allclose(xa[:, ~degrees], xb[:, ~degrees], atol=2e-3)


def test_lost_joints_and_identity_quaternions_do_not_break_it():
    batch = synthetic_batch(TURNED, 10)
    batch.conf[:5, JOINT_INDEX["left_hand"]] = 0.0
    batch.pos[:5, JOINT_INDEX["left_hand"]] = 0.0  # at the sensor: an implausible forearm
    batch.conf[5:8] = 0.0  # tracking lost entirely
    batch.pos[5:8] = 0.0
    batch.orient[8] = (0, 0, 0, 1)
    with np.errstate(all="raise"):
        x = compute_features("body", batch)
    col = feature_names("body").index("raised_hand_height_rel_shoulder")
    assert np.isfinite(x[8:, col]).all()
    # with the left hand lost, the right arm is the raised one: its features are there
    assert np.isfinite(x[:5, feature_names("body").index("raised_arm_dir_up")]).all()
    assert np.isfinite(x[8]).all() and np.isnan(x[5:8]).all()
    assert np.isfinite(compute_features("all", batch)).all()


def test_unsure_joints_are_used_when_plausible():
    """NITE and the Kinect SDK keep inferring joints they mark unsure (confidence 0): a
    seated person's occluded knees still give horizontal thighs; a joint thrown to the
    sensor's origin is missing."""
    batch = synthetic_batch(("SIT_TURNED_FORWARD",), 10, noise=0.0)
    names = feature_names("body")
    sure = compute_features("body", batch)
    batch.conf[:, [JOINT_INDEX["left_knee"], JOINT_INDEX["right_knee"]]] = 0.0
    unsure = compute_features("body", batch)
    np.testing.assert_allclose(unsure, sure, atol=1e-6)
    batch.pos[:, JOINT_INDEX["left_knee"]] = 0.0
    x = compute_features("body", batch)
    assert np.isnan(x[:, names.index("left_thigh_dir_up")]).all()
    assert np.isnan(x[:, names.index("left_shin_dir_up")]).all()  # its child goes with it
    assert np.isfinite(x[:, names.index("right_thigh_dir_up")]).all()
    # the seen thigh alone still says the person sits
    assert (x[:, names.index("thighs_forward")] > 0.8).all()
    assert (x[:, names.index("thigh_horizontal")] > 0.8).all()


def _turned(batch, joints, yaw_deg):
    """The batch with ``joints`` rotated about the vertical through the torso by ``yaw_deg``
    (+ = to the person's left for a person facing the sensor)."""
    out = batch.select(slice(None))
    a = np.radians(yaw_deg)
    c, s = np.cos(a), np.sin(a)
    rot = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])
    centre = out.pos[:, TORSO : TORSO + 1]
    out.pos[:, joints] = (out.pos[:, joints] - centre) @ rot.T + centre
    return out


def test_head_turn_saturates_at_45_degrees_and_keeps_its_sign():
    """A head turned 45 degrees or more reads +-1 (the tree's threshold then falls half-way
    between the teacher's forward and 45 degrees, however far the teacher looks); smaller
    turns read the sine of twice the angle; to the person's left is +."""
    from poseapp.learning.features import HEAD_TURN_FULL_DEG

    assert HEAD_TURN_FULL_DEG == 45.0
    labels = ("STAND_LOOKING_LEFT", "STAND_LOOKING_RIGHT", "STAND_TURNED_FORWARD")
    batch = synthetic_batch(labels, 60, noise=0.0)
    head = compute_features("body", batch)[:, feature_names("body").index("head_turn")]
    by = {lab: head[batch.labels == lab] for lab in labels}
    assert (by["STAND_LOOKING_LEFT"] > 0.95).all() and (by["STAND_LOOKING_RIGHT"] < -0.95).all()
    # (the builder's figures sway a few degrees)
    assert np.percentile(np.abs(by["STAND_TURNED_FORWARD"]), 95) < 0.35
    # a pure head yaw of 15 degrees: sin(30 degrees) = 0.5
    from scipy.spatial.transform import Rotation

    still = synthetic_batch(("STAND_TURNED_FORWARD",), 4, noise=0.0)
    torso = Rotation.from_quat(still.orient[:, TORSO])
    for deg, want in ((15.0, 0.5), (-15.0, -0.5), (60.0, 1.0), (-80.0, -1.0)):
        turned = still.select(slice(None))
        # a turn to the person's left is a negative rotation about up (R_y(-yaw))
        turned.orient[:, JOINT_INDEX["head"]] = (
            Rotation.from_euler("y", -deg, degrees=True) * torso).as_quat()
        x = compute_features("body", turned)[:, feature_names("body").index("head_turn")]
        np.testing.assert_allclose(x, want, atol=1e-5)
        frame = compute_frame_features("body", turned.frame(0))
        assert abs(frame[feature_names("body").index("head_turn")] - want) < 1e-5


def test_thighs_forward_is_measured_from_the_hips_not_the_chest():
    """A seated person who turns the chest keeps the knees ahead of the hips: thighs_forward
    stays; a standing person's thighs hang (about 0), whichever way the chest faces."""
    batch = synthetic_batch(("SIT_TURNED_FORWARD",), 20, noise=0.0, wander=False)
    names = feature_names("body")
    col = names.index("thighs_forward")
    base = compute_features("body", batch)[:, col]
    assert (base > 0.8).all()
    upper = [JOINT_INDEX[j] for j in ("head", "neck", "left_shoulder", "left_elbow",
                                      "left_hand", "right_shoulder", "right_elbow",
                                      "right_hand")]
    np.testing.assert_allclose(compute_features("body", _turned(batch, upper, 40.0))[:, col],
                               base, atol=1e-4)
    # standing: the thighs hang; a leg stepped back reads 0, not negative (clipped)
    stand = synthetic_batch(("STAND_TURNED_FORWARD", "STAND_TURNED_LEFT"), 20, noise=0.0)
    knee, foot, hip = (JOINT_INDEX[f"left_{j}"] for j in ("knee", "foot", "hip"))
    back = stand.select(slice(None))
    thigh = back.pos[:, knee] - back.pos[:, hip]
    forward = compute_features("body", stand)[:, col]
    assert (forward >= 0).all() and (forward < 0.3).all()
    # swing the left leg back by 30 degrees about the hips' axis (the person faces -z)
    a = np.radians(30.0)
    swung = np.stack((thigh[:, 0], thigh[:, 1] * np.cos(a) - thigh[:, 2] * np.sin(a),
                      thigh[:, 1] * np.sin(a) + thigh[:, 2] * np.cos(a)), axis=1)
    shift = back.pos[:, hip] + swung - back.pos[:, knee]
    back.pos[:, knee] += shift
    back.pos[:, foot] += shift
    stepped = compute_features("body", back)[:, col]
    assert (stepped >= 0).all() and (stepped < 0.3).all()
    assert np.isfinite(stepped).all()


def test_position_only_teaching_says_which_poses_differ_only_in_the_head_turn():
    """Taught from frames without orientations, the summary names (once per position) the
    taught poses that differ only in the head's turn, which such a sensor does not give; with
    orientations, or when no such pair was taught, it says nothing of the kind."""
    from poseapp.learning.tree import PoseModel

    labels = ("STAND_LOOKING_LEFT", "STAND_LOOKING_FORWARD", "STAND_POINTING_RIGHT",
              "SIT_LOOKING_RIGHT", "SIT_TURNED_LEFT")
    batch = synthetic_batch(labels, 40)
    bare = batch.select(slice(None))
    bare.orient = np.full_like(bare.orient, np.nan)

    def unseen(model):
        return [w for w in model.training_summary["warnings"]
                if w["kind"] == "unseen_difference"]

    said = unseen(PoseModel().fit(bare))
    assert len(said) == 1
    assert said[0]["labels"] == ["STAND_LOOKING_LEFT", "STAND_LOOKING_FORWARD"]
    assert said[0]["message"].startswith("STAND_LOOKING_LEFT and STAND_LOOKING_FORWARD differ "
                                         "only in the head's turn, which this sensor does not "
                                         "report")
    assert unseen(PoseModel().fit(batch)) == []  # orientations: the head's turn is seen
    assert unseen(PoseModel(feature_set="all").fit(batch)) == []
    # the thesis's sets without orientations say it too; a looking pose alone does not
    assert len(unseen(PoseModel(feature_set="all").fit(bare))) == 1
    alone = bare.select(np.array([lab != "STAND_LOOKING_FORWARD" for lab in bare.labels]))
    assert unseen(PoseModel().fit(alone)) == []
    # all three head families of a position are named in one line
    three = synthetic_batch(("SIT_LOOKING_LEFT", "SIT_LOOKING_RIGHT", "SIT_TURNED_FORWARD",
                             "SIT_POINTING_LEFT"), 40)
    three.orient = np.full_like(three.orient, np.nan)
    (line,) = unseen(PoseModel().fit(three))
    assert line["message"].startswith("SIT_LOOKING_LEFT, SIT_LOOKING_RIGHT and "
                                      "SIT_TURNED_FORWARD differ only")
