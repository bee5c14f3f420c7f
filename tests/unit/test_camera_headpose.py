"""Joint orientations estimated from MediaPipe landmarks (``poseapp.sources.headpose``), on
landmarks built here (MediaPipe itself not needed; tests/system/test_camera_media.py runs it
on real photos)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from poseapp.learning.conventions import check_convention
from poseapp.learning.features import compute_features, compute_frame_features, feature_names
from poseapp.sim.body import quat_to_matrix
from poseapp.skeleton import JOINT_INDEX as J
from poseapp.skeleton import Frame, FrameBatch
from poseapp.sources.headpose import HEAD_MIN_VISIBILITY, align, to_skeleton
from poseapp.sources.landmarks import Landmarks

HEAD_TURN = feature_names("body").index("head_turn")


def _turn(v: np.ndarray, deg: float) -> np.ndarray:
    """Rotate MediaPipe-axis points about the vertical so that a person facing the camera
    turns to their own left by ``deg`` (their left, +x, swings towards +z, away)."""
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    x, z = v[..., 0], v[..., 2]
    return np.stack((c * x - s * z, v[..., 1], s * x + c * z), axis=-1)


def person(body_yaw: float = 0.0, head_yaw: float = 0.0, arm_out: bool = False) -> Landmarks:
    """A standing person facing the camera (turned by ``body_yaw``), head turned by
    ``head_yaw`` relative to the body, both degrees, + = the person's left; MediaPipe's axes."""
    w = np.zeros((33, 3))
    for side, sx in ((0, 1.0), (1, -1.0)):  # left landmarks have odd indices from 7 on
        w[11 + side] = (0.18 * sx, -0.5, 0.0)  # shoulders
        w[13 + side] = (0.2 * sx, -0.25, -0.02) if not arm_out else (0.45 * sx, -0.52, 0.0)
        w[15 + side] = (0.21 * sx, 0.0, -0.05) if not arm_out else (0.7 * sx, -0.55, -0.05)
        w[17 + side] = w[19 + side] = w[15 + side] + (0.0, 0.05, 0.0)
        w[23 + side] = (0.1 * sx, 0.0, 0.0)  # hips
        w[25 + side] = (0.11 * sx, 0.45, -0.03)  # knees
        w[27 + side] = (0.11 * sx, 0.9, 0.0)  # ankles
    head = np.array([0.0, -0.68, 0.0])
    face = np.zeros((33, 3))
    face[7], face[8] = (0.075, 0.0, 0.0), (-0.075, 0.0, 0.0)  # ears
    face[0] = (0.0, 0.03, -0.1)  # nose, ahead of the ears
    face[1:7] = (0.03, -0.01, -0.08)
    for k in (7, 8, 0):
        w[k] = head + _turn(face[k], head_yaw)
    w = _turn(w, body_yaw)
    image = w[:, :2] * 400.0 + (640.0, 300.0)
    return Landmarks(w, np.ones(33), image, 1280, 720)


def frame_of(marks: Landmarks, mirror: bool = False) -> Frame:
    pose = to_skeleton(marks, mirror=mirror)
    return Frame(0.0, 1, pose.pos, pose.orient, pose.conf)


@pytest.mark.parametrize("body", [0.0, -30.0, 25.0])
@pytest.mark.parametrize("head", [-60.0, -20.0, 0.0, 35.0])
def test_the_head_yaw_relative_to_the_torso_is_recovered_and_read_by_head_turn(body, head):
    marks = person(body, head)
    pose = to_skeleton(marks)
    assert pose.head_yaw == pytest.approx(head, abs=1e-6)
    frame = Frame(0.0, 1, pose.pos, pose.orient, pose.conf)
    expected = math.sin(math.radians(90.0 * max(-1.0, min(1.0, head / 45.0))))
    assert compute_frame_features("body", frame)[HEAD_TURN] == pytest.approx(expected, abs=1e-5)
    batch = compute_features("body", FrameBatch.from_frames([frame]))[0, HEAD_TURN]
    assert batch == pytest.approx(expected, abs=1e-5)


def test_a_mirrored_picture_with_mirror_reads_the_opposite_turn():
    marks = person(10.0, 30.0)
    assert to_skeleton(marks, mirror=True).head_yaw == pytest.approx(-30.0, abs=1e-6)


def test_rotations_are_nites_and_follow_the_bones():
    frames = [frame_of(person(b, h, arm_out=k % 2 == 0))
              for k, (b, h) in enumerate([(0, 0), (20, -30), (-40, 10), (60, 40), (-10, -50)])]
    for f in frames:
        r = quat_to_matrix(f.orient)
        assert np.allclose(r @ r.transpose(0, 2, 1), np.eye(3), atol=1e-9)
        assert np.allclose(np.linalg.det(r), 1.0)
    facing = quat_to_matrix(frames[0].orient[J["torso"]])
    assert np.allclose(facing, np.eye(3), atol=1e-9)  # NITE: facing the sensor is the identity
    verdict = check_convention(FrameBatch.from_frames(frames))
    assert verdict.convention == "nite" and verdict.agreement["nite"] > 0.999, verdict


def test_an_unseen_face_gives_no_head_yaw():
    marks = person(0.0, 40.0)
    marks.visibility[0] = HEAD_MIN_VISIBILITY - 0.1  # the nose
    pose = to_skeleton(marks)
    assert pose.conf[J["head"]] == 0.0 and math.isnan(pose.head_yaw)
    frame = Frame(0.0, 1, pose.pos, pose.orient, pose.conf)
    assert math.isnan(compute_frame_features("body", frame)[HEAD_TURN])
    assert pose.conf[J["torso"]] == 1.0


@pytest.mark.parametrize("body", [120.0, -150.0, 180.0])
def test_a_person_with_their_back_to_the_camera_gives_no_head_yaw(body):
    pose = to_skeleton(person(body, 20.0))
    assert pose.conf[J["head"]] == 0.0 and math.isnan(pose.head_yaw)
    assert to_skeleton(person(100.0, 20.0)).head_yaw == pytest.approx(20.0)  # still seen


def test_align_takes_a_to_b_also_when_they_are_opposite():
    rng = np.random.default_rng(3)
    for _ in range(20):
        a, b = (v / np.linalg.norm(v) for v in rng.normal(size=(2, 3)))
        for target in (b, -a, a):
            r = align(a, target)
            assert np.allclose(r @ a, target) and np.allclose(r @ r.T, np.eye(3))
            assert np.isclose(np.linalg.det(r), 1.0)
