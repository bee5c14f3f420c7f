"""The MediaPipe-landmark -> 15-joint conversion (plain arrays; MediaPipe itself not needed)."""

from __future__ import annotations

import math

import numpy as np

from poseapp.skeleton import JOINT_INDEX as J
from poseapp.sources.camera import MIRROR, Landmarks, hip_position, mirrored, to_joints


def landmarks(z_camera: float = 3.0, x_camera: float = 0.4, fov: float = 60.0) -> Landmarks:
    """A person whose image is the pinhole projection of their world landmarks placed at
    (x_camera, 0, z_camera) in MediaPipe's axes (y down)."""
    rng = np.random.default_rng(7)
    world = rng.uniform(-0.8, 0.8, size=(33, 3)) * (0.4, 1.0, 0.1)
    world -= (world[23] + world[24]) / 2  # origin between the hips, as MediaPipe's
    width, height = 1280, 720
    focal = (width / 2) / math.tan(math.radians(fov) / 2)
    placed = world + (x_camera, 0.0, z_camera)
    image = np.stack([
        width / 2 + focal * placed[:, 0] / placed[:, 2],
        height / 2 + focal * placed[:, 1] / placed[:, 2],
    ], axis=1)
    visibility = np.linspace(0.5, 1.0, 33)
    return Landmarks(world, visibility, image, width, height)


def test_joints_are_the_documented_means_with_y_up():
    marks = landmarks()
    pos, conf = to_joints(marks)
    body = pos - pos[J["torso"]]
    w = marks.world * (1, -1, 1)
    torso = w[[11, 12, 23, 24]].mean(axis=0)
    assert np.allclose(body[J["head"]], (w[7] + w[8]) / 2 - torso)
    assert np.allclose(body[J["neck"]], (w[11] + w[12]) / 2 - torso)
    assert np.allclose(body[J["left_hand"]], w[[15, 17, 19]].mean(axis=0) - torso)
    assert np.allclose(body[J["right_foot"]], w[28] - torso)
    # Confidence: the lowest visibility among the landmarks used.
    assert conf[J["torso"]] == marks.visibility[[11, 12, 23, 24]].min()
    assert conf[J["left_hand"]] == marks.visibility[[15, 17, 19]].min()


def test_distance_is_recovered_from_the_apparent_size():
    for z, x in ((1.5, -0.3), (3.0, 0.4), (5.0, 1.0)):
        hip = hip_position(landmarks(z, x))
        # Weak perspective: exact up to the body's own depth (about 5 % here).
        assert abs(hip[2] - z) < 0.06 * z and abs(hip[0] - x) < 0.06 * z
        assert abs(hip[1]) < 0.05 * z
    # A wider lens makes the same picture a nearer person.
    assert hip_position(landmarks(3.0), fov_degrees=90)[2] < hip_position(landmarks(3.0))[2]


def test_mirror_is_an_involution_that_swaps_sides_and_negates_x():
    marks = landmarks()
    twice = mirrored(mirrored(marks))
    assert np.allclose(twice.world, marks.world) and np.allclose(twice.image, marks.image)
    assert (MIRROR[MIRROR] == np.arange(33)).all()
    pos, _ = to_joints(marks)
    flipped, _ = to_joints(marks, mirror=True)
    body, fbody = pos - pos[J["torso"]], flipped - flipped[J["torso"]]
    assert np.allclose(fbody[J["left_hand"]], body[J["right_hand"]] * (-1, 1, 1))
    assert np.allclose(fbody[J["head"]], body[J["head"]] * (-1, 1, 1))
    assert np.isclose(flipped[J["torso"], 0], -pos[J["torso"], 0], atol=1e-6)
