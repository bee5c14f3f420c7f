"""Simulated sensor placements, conventions and position-only output; the live convention
guard of a recognition session."""

from __future__ import annotations

import numpy as np
import pytest
from builders import PEOPLE

from poseapp.events import ALL_LABELS
from poseapp.learning.conventions import ConventionGuard, check_convention
from poseapp.learning.tree import PoseModel
from poseapp.session.recognize import RecognizeSession
from poseapp.sim.recordings import simulate_batch
from poseapp.sim.sensor import Sensor, observe
from poseapp.skeleton import JOINT_INDEX as J

LABELS = ("STAND_TURNED_LEFT", "STAND_LOOKING_RIGHT", "STAND_POINTING_LEFT")


@pytest.fixture(scope="module")
def scene():
    b = simulate_batch(PEOPLE[:1], LABELS, 2.0, wander=True, seed=9)
    return b.select(b.tracked)


def test_height_distance_and_offset_move_the_people(scene):
    feet = scene.pos[:, [J["left_foot"], J["right_foot"]], 1].min(axis=1)
    for height in (0.5, 1.8):
        seen = observe(scene, Sensor(height=height))
        lowered = seen.pos[:, [J["left_foot"], J["right_foot"]], 1].min(axis=1)
        np.testing.assert_allclose(lowered, feet - (height - 1.0), atol=1e-9)
    seen = observe(scene, Sensor(distance=1.0, offset=0.5))
    np.testing.assert_allclose(seen.pos - scene.pos, np.broadcast_to([-0.5, 0.0, 1.0],
                                                                     scene.pos.shape))
    assert observe(scene, Sensor()) is scene


def test_tilt_turns_the_floor_and_keeps_the_bones(scene):
    seen = observe(scene, Sensor(tilt_deg=15.0))
    spine = seen.pos[:, J["neck"]] - seen.pos[:, J["torso"]]
    spine /= np.linalg.norm(spine, axis=1, keepdims=True)
    # looking down, the world's up is (0, cos, -sin) in the sensor's axes: 15 degrees to -z
    lean = np.degrees(np.arctan2(np.median(spine[:, 2]), np.median(spine[:, 1])))
    assert -20 < lean < -10
    np.testing.assert_allclose(np.linalg.norm(seen.pos - seen.pos[:, [J["torso"]]], axis=2),
                               np.linalg.norm(scene.pos - scene.pos[:, [J["torso"]]], axis=2),
                               atol=1e-9)
    assert check_convention(seen).convention == "nite"  # a turned sensor is still NITE


@pytest.mark.parametrize("convention", ["nite-mirrored", "kinect-sdk", "facing-180"])
def test_conventions_and_position_only_output(scene, convention):
    seen = observe(scene, Sensor(convention=convention))
    np.testing.assert_array_equal(seen.pos, scene.pos)
    assert check_convention(seen).convention == convention
    bare = observe(scene, Sensor(orientations=False))
    assert not bare.has_orient.any()
    with pytest.raises(ValueError, match="unknown convention"):
        observe(scene, Sensor(convention="upside-down"))
    sim = simulate_batch(PEOPLE[:1], LABELS[:1], 1.0, seed=1, sensor=Sensor(height=1.5))
    ref = simulate_batch(PEOPLE[:1], LABELS[:1], 1.0, seed=1)
    np.testing.assert_allclose(sim.pos[:, :, 1], ref.pos[:, :, 1] - 0.5)


def test_a_mirrored_live_source_is_converted_and_said_once(scene):
    taught = simulate_batch(PEOPLE[1:2], ALL_LABELS[:9], 3.0, wander=True, seed=2)
    model = PoseModel().fit(taught)
    notices = []
    session = RecognizeSession(model, emit=notices.append)
    mirrored = observe(scene, Sensor(convention="nite-mirrored"))
    guard = ConventionGuard(window=30)
    for frame in mirrored:
        session.on_frame(frame)
        guard(frame)
    said = [n for n in notices if n.get("event") == "notice"]
    assert len(said) == 1 and "nite-mirrored" in said[0]["message"]
    assert guard.verdict is not None and guard.verdict.convention == "nite-mirrored"
    fixed = guard(mirrored.frame(len(mirrored) - 1))
    np.testing.assert_allclose(np.abs(np.einsum("ji,ji->j", fixed.orient, scene.orient[-1])),
                               1.0, atol=1e-6)
    quiet = []
    plain = RecognizeSession(model, emit=quiet.append)
    for frame in scene:
        plain.on_frame(frame)
    assert not [n for n in quiet if n.get("event") == "notice"]
