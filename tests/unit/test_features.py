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
    for name in ("torso_yaw", "head_yaw_rel_torso_sin", "raised_hand_height_rel_shoulder",
                 "thigh_horizontal", "raised_forearm_dir_forward",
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
    head = col["head_yaw_rel_torso_sin"]
    assert np.median(by["STAND_LOOKING_LEFT"][:, head]) > np.sin(np.radians(40))
    assert abs(np.median(by["STAND_TURNED_LEFT"][:, head])) < np.sin(np.radians(10))
    thigh = col["right_thigh_dir_up"]
    assert np.median(by["SIT_POINTING_RIGHT"][:, thigh]) > -0.2
    assert np.median(by["STAND_TURNED_FORWARD"][:, thigh]) < -0.9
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
