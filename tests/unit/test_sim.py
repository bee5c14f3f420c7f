"""The skeleton simulator: kinematics, poses, noise, placement, recordings."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import CAD60_DIR

from poseapp.events import ALL_LABELS
from poseapp.sim.body import (
    BONE_AXES,
    NO_ORIENTATION,
    BodyDims,
    matrix_to_quat,
    quat_to_matrix,
    rotvec_to_matrix,
)
from poseapp.sim.people import DEFAULT_AREA, Person, random_people
from poseapp.sim.recordings import simulate_batch, simulate_frames
from poseapp.sim.simulator import BodySimulator
from poseapp.skeleton import JOINT_INDEX as J
from poseapp.skeleton import Frame, FrameBatch

RATE = 30.0


def hold(label: str, person: Person | None = None, seconds: float = 2.0, **options) -> FrameBatch:
    """Frames of ``person`` holding ``label`` after its transition has finished."""
    sim = BodySimulator(person or Person(seed=1), seed=options.pop("seed", 3), **options)
    sim.set_pose(label)
    sim.run(int(2.5 * RATE))
    return sim.run(int(seconds * RATE))


def yaw_of(R: np.ndarray) -> np.ndarray:
    """Yaw (degrees, + toward the person's left) of orientation matrices (n, 3, 3)."""
    forward = -R[:, :, 2]  # the local -z axis is where the person faces
    return np.degrees(np.arctan2(forward[:, 0], -forward[:, 2]))


# --- kinematics ----------------------------------------------------------------------------


def test_matrix_quaternion_round_trip_and_sign_branches() -> None:
    rng = np.random.default_rng(0)
    R = rotvec_to_matrix(rng.normal(size=(500, 3)) * 1.5)
    q = matrix_to_quat(R)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(quat_to_matrix(q), R, atol=1e-9)
    # KDL's branch rule: w >= 0 only on the trace branch, so large rotations give both signs
    assert (q[:, 3] < 0).any() and (q[:, 3] > 0).any()


def test_body_dims_follow_height() -> None:
    short, tall = BodyDims.from_height(1.50), BodyDims.from_height(1.95)
    assert tall.thigh / short.thigh == pytest.approx(1.95 / 1.50)
    assert 0.50 < short.leg / 1.50 < 0.56  # hip height about 0.53 H (Winter)


def test_noise_free_orientations_follow_the_bones_in_every_pose() -> None:
    person = Person(1.80, seed=11)
    for label in ALL_LABELS:
        batch = hold(label, person, seconds=0.3, noise=0.0)
        R = quat_to_matrix(batch.orient)
        for joint, child, axis in BONE_AXES:
            bone = batch.pos[:, child] - batch.pos[:, joint]
            bone /= np.linalg.norm(bone, axis=1, keepdims=True)
            np.testing.assert_allclose(R[:, joint] @ np.array(axis), bone, atol=1e-9,
                                       err_msg=f"{label}: joint {joint}")


def test_noisy_orientations_are_unit_and_close_to_the_bones() -> None:
    batch = hold("STAND_POINTING_RIGHT", seconds=3.0)
    np.testing.assert_allclose(np.linalg.norm(batch.orient, axis=2), 1.0, atol=1e-9)
    R = quat_to_matrix(batch.orient)
    for joint, child, axis in BONE_AXES:
        bone = batch.pos[:, child] - batch.pos[:, joint]
        bone /= np.linalg.norm(bone, axis=1, keepdims=True)
        cos = np.einsum("ni,ni->n", R[:, joint] @ np.array(axis), bone)
        assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 25.0
    # the upper arm's local bone axis points from shoulder to elbow
    upper = batch.pos[:, J["right_elbow"]] - batch.pos[:, J["right_shoulder"]]
    along = np.einsum("ni,ni->n", R[:, J["right_shoulder"]] @ np.array([-1.0, 0, 0]), upper)
    assert (along > 0.9 * np.linalg.norm(upper, axis=1)).all()


def test_hands_and_feet_have_no_orientation() -> None:
    batch = hold("STAND_POINTING_LEFT", seconds=1.0)
    for joint in NO_ORIENTATION:
        np.testing.assert_array_equal(batch.orient[:, joint], np.tile([0, 0, 0, 1.0], (len(batch), 1)))


def test_quaternion_sign_noise_is_the_same_rotation() -> None:
    clean = hold("STAND_TURNED_LEFT", seconds=10.0, sign_flip_rate=0.0, seed=5)
    flippy = hold("STAND_TURNED_LEFT", seconds=10.0, sign_flip_rate=1.0, seed=5)
    flipped = np.all(np.isclose(flippy.orient, -clean.orient), axis=2)
    assert flipped.any()
    np.testing.assert_allclose(quat_to_matrix(flippy.orient), quat_to_matrix(clean.orient), atol=1e-9)


def test_bone_lengths_are_constant_within_noise() -> None:
    person = Person(1.65, seed=2)
    sim = BodySimulator(person, seed=4)
    parts = []
    for label in ("STAND_TURNED_LEFT", "SIT_POINTING_RIGHT", "STAND_LOOKING_RIGHT"):
        sim.set_pose(label)
        parts.append(sim.run(90))
    batch = FrameBatch.concat(parts)
    d = person.dims
    for a, b, length in (("left_shoulder", "left_elbow", d.upper_arm),
                         ("right_elbow", "right_hand", d.forearm),
                         ("left_hip", "left_knee", d.thigh),
                         ("right_knee", "right_foot", d.shin)):
        bone = np.linalg.norm(batch.pos[:, J[b]] - batch.pos[:, J[a]], axis=1)
        assert abs(bone.mean() - length) < 0.02, (a, b)
        assert bone.std() < 0.02, (a, b)


# --- poses ---------------------------------------------------------------------------------


def test_sitting_head_is_clearly_lower_than_standing() -> None:
    for seed in range(4):
        person = Person.random(np.random.default_rng(seed))
        stand = hold("STAND_TURNED_FORWARD", person).pos[:, J["head"], 1].mean()
        sit = hold("SIT_TURNED_FORWARD", person).pos[:, J["head"], 1].mean()
        assert stand - sit > 0.3
        seat = hold("SIT_TURNED_FORWARD", person)
        hips = seat.pos[:, [J["left_hip"], J["right_hip"]], 1].mean() + 1.0  # above the floor
        assert 0.45 < hips < 0.62  # pelvis on a chair of about 0.45 m


def test_turned_left_moves_the_left_shoulder_away_from_the_sensor() -> None:
    for seed in range(5):
        person = Person.random(np.random.default_rng(seed))
        depth = {}
        for direction in ("LEFT", "FORWARD", "RIGHT"):
            batch = hold(f"STAND_TURNED_{direction}", person)
            depth[direction] = (batch.pos[:, J["left_shoulder"], 2]
                                - batch.pos[:, J["right_shoulder"], 2]).mean()
            yaw = yaw_of(quat_to_matrix(batch.orient[:, J["torso"]])).mean()
            if direction == "LEFT":
                assert 25 < yaw < 80
            elif direction == "RIGHT":
                assert -80 < yaw < -25
            else:
                assert abs(yaw) < 20
        assert depth["LEFT"] > 0.1 > abs(depth["FORWARD"])
        assert depth["RIGHT"] < -0.1


def test_looking_turns_the_head_not_the_torso() -> None:
    person = Person(1.72, seed=8)
    for direction, sign in (("LEFT", 1), ("RIGHT", -1)):
        batch = hold(f"STAND_LOOKING_{direction}", person)
        R = quat_to_matrix(batch.orient)
        torso = yaw_of(R[:, J["torso"]]).mean()
        head = yaw_of(R[:, J["head"]]).mean()
        assert abs(torso) < 15
        assert sign * (head - torso) > 30


def test_pointing_puts_the_hand_far_out_in_the_right_direction() -> None:
    for seed in range(6):
        person = Person.random(np.random.default_rng(seed))
        for direction in ("LEFT", "FORWARD", "RIGHT"):
            batch = hold(f"STAND_POINTING_{direction}", person, seed=seed)
            torso = batch.pos[:, J["torso"]].mean(0)
            hands = batch.pos[:, [J["left_hand"], J["right_hand"]]].mean(0) - torso
            far = int(np.argmax(np.linalg.norm(hands[:, [0, 2]], axis=1)))
            hand = hands[far]
            assert np.hypot(hand[0], hand[2]) > 0.35
            # the person roughly faces the sensor: their left is +x, forward is -z
            if direction == "LEFT":
                assert hand[0] > 0.25
            elif direction == "RIGHT":
                assert hand[0] < -0.25
            else:
                assert hand[2] < -0.3
            assert hand[1] > -0.1  # near shoulder height, not hanging


def test_transitions_are_smooth_and_unlabelled() -> None:
    sim = BodySimulator(Person(seed=3), seed=1)
    sim.run(30)
    duration = sim.set_pose("SIT_POINTING_LEFT")
    assert 0.8 < duration < 2.5
    batch = sim.run(int((duration + 1.0) * RATE))
    labelled = np.array([label is not None for label in batch.labels])
    assert not labelled[: int(duration * RATE) - 1].any()
    assert labelled[-int(0.9 * RATE):].all()
    assert set(batch.labels[labelled]) == {"SIT_POINTING_LEFT"}
    head = batch.pos[:, J["head"], 1]
    assert np.abs(np.diff(head)).max() < 0.05  # no jumps
    with pytest.raises(ValueError, match="unknown pose"):
        sim.set_pose("STAND_DANCING_LEFT")


# --- the live source, determinism ----------------------------------------------------------


def test_same_seed_same_frames_and_run_equals_step() -> None:
    def record(by_step: bool, seed: int) -> FrameBatch:
        sim = BodySimulator(Person(seed=9), seed=seed, glitch_rate=30.0)
        sim.set_pose("STAND_POINTING_RIGHT")
        sim.set_target_position(0.5, 3.2)
        if by_step:
            frames = [sim.step() for _ in range(120)]
            assert all(isinstance(f, Frame) for f in frames)
            return FrameBatch.from_frames(frames)
        return FrameBatch.concat([sim.run(50), sim.run(70)])

    a, b, c = record(True, 1), record(False, 1), record(False, 2)
    for field in ("t", "pos", "orient", "conf"):
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=0, atol=1e-12)
    assert list(a.labels) == list(b.labels)
    assert not np.allclose(a.pos, c.pos)
    np.testing.assert_allclose(np.diff(a.t), 1 / RATE)


def test_simulate_frames_is_deterministic_for_a_seed() -> None:
    labels = ["STAND_TURNED_LEFT", "SIT_LOOKING_RIGHT"]
    a = simulate_batch(2, labels, 1.0, True, seed=3)
    b = FrameBatch.from_frames(simulate_frames(2, labels, 1.0, True, seed=3))
    c = simulate_batch(2, labels, 1.0, True, seed=4)
    np.testing.assert_array_equal(a.pos, b.pos)
    np.testing.assert_array_equal(a.orient, b.orient)
    assert list(a.labels) == list(b.labels)
    assert not np.array_equal(a.pos[:100], c.pos[:100])


def test_walking_to_a_target_and_staying_inside_the_area() -> None:
    sim = BodySimulator(Person(seed=2), seed=0, position=(0.0, 2.0))
    assert sim.set_target_position(5.0, 9.0) == pytest.approx((0.9, 3.8))  # clipped to the area
    sim.set_target_position(0.6, 3.4)
    batch = sim.run(int(6 * RATE))
    pelvis = batch.pos[:, [J["left_hip"], J["right_hip"]]].mean(axis=1)
    assert np.hypot(pelvis[-1, 0] - 0.6, pelvis[-1, 2] - 3.4) < 0.15
    assert np.abs(np.diff(pelvis[:, 2])).max() < 0.06  # walking, not teleporting


def test_glitches_lose_tracking_only_when_asked() -> None:
    lossy = hold("STAND_TURNED_FORWARD", seconds=60.0, glitch_rate=6.0)
    assert 0 < (~lossy.tracked).sum() < len(lossy) // 5
    assert (lossy.conf[~lossy.tracked] == 0).all()
    assert hold("STAND_TURNED_FORWARD", seconds=60.0).tracked.all()


# --- sensor realism ------------------------------------------------------------------------


def test_confidences_and_occlusion_of_the_far_side() -> None:
    batch = hold("STAND_TURNED_LEFT", Person(1.7, seed=1, turn_deg=68.0), seconds=4.0)
    assert ((batch.conf >= 0) & (batch.conf <= 1)).all()
    assert set(np.unique(batch.conf)) <= {0.0, 0.5, 1.0}
    # turned to their left: the left arm is behind the body
    assert batch.conf[:, J["left_elbow"]].mean() < 0.8
    assert batch.conf[:, J["right_elbow"]].mean() == 1.0
    assert batch.conf[:, J["torso"]].min() == 1.0


def test_noise_grows_with_distance() -> None:
    def noise_at(z: float) -> float:
        kwargs = {"seed": 6, "position": (0.0, z)}
        noisy = hold("STAND_TURNED_FORWARD", seconds=8.0, **kwargs)
        clean = hold("STAND_TURNED_FORWARD", seconds=8.0, noise=0.0, **kwargs)
        return float(np.std(noisy.pos - clean.pos))

    near, far = noise_at(1.5), noise_at(3.7)
    assert 0.001 < near < far / 2
    assert far < 0.05


def test_stay_versus_wander_spread_and_area() -> None:
    labels = ["STAND_TURNED_LEFT", "STAND_POINTING_FORWARD", "SIT_TURNED_RIGHT"]
    stay = simulate_batch(3, labels, 6.0, wander=False, seed=1)
    wander = simulate_batch(3, labels, 6.0, wander=True, seed=1)
    for batch, lo, hi in ((stay, 0.0, 0.12), (wander, 0.3, 2.0)):
        pelvis = batch.pos[:, [J["left_hip"], J["right_hip"]]].mean(axis=1)
        spread = max(np.std(pelvis[:, 0]), np.std(pelvis[:, 2]))
        assert lo <= spread <= hi
        assert DEFAULT_AREA.contains(pelvis[:, 0], pelvis[:, 2], tolerance=0.1).all()
    # people wander between poses and while standing, but do not slide around on a chair
    sitting = np.array([label == "SIT_TURNED_RIGHT" for label in wander.labels])
    for user in (1, 2, 3):
        seated = wander.pos[sitting & (wander.user == user), J["torso"]]
        assert np.ptp(seated[:, 0]) < 0.25 and np.ptp(seated[:, 2]) < 0.25
    centre = stay.pos[:, J["torso"]].mean(axis=0)
    assert abs(centre[0]) < 0.1 and abs(centre[2] - 2.6) < 0.15


# --- people and recordings -----------------------------------------------------------------


def test_people_vary_and_are_reproducible() -> None:
    crowd = random_people(40, seed=5)
    assert crowd == random_people(40, seed=5)
    heights = np.array([p.height for p in crowd])
    assert heights.min() >= 1.5 and heights.max() <= 1.95 and heights.std() > 0.05
    turns = np.array([p.turn_deg for p in crowd])
    assert turns.min() >= 35 and turns.max() <= 70 and turns.std() > 5
    assert {p.pointing_arm for p in random_people(60, seed=1)} == {"left", "right"}
    assert Person(1.6, seed=3).turn_deg == Person(1.6, seed=3).turn_deg != Person().turn_deg
    assert Person(1.6, seed=3, turn_deg=40.0).turn_deg == 40.0
    with pytest.raises(ValueError, match="pointing_arm"):
        Person(pointing_arm="both")


def test_simulate_frames_people_in_sequence_and_together() -> None:
    labels = ["STAND_TURNED_LEFT", "STAND_TURNED_RIGHT", "SIT_POINTING_FORWARD"]
    batch = simulate_batch(3, labels, 2.0, seed=2)
    assert sorted(np.unique(batch.user)) == [1, 2, 3]
    assert (np.diff(batch.t) > 0).all()  # one after another
    for user in (1, 2, 3):
        mine = batch.labels[batch.user == user]
        seen = [label for label in mine if label is not None]
        assert set(seen) == set(labels)
        assert abs(seen.count("STAND_TURNED_LEFT") - 2.0 * RATE) <= 1
        assert None in set(mine)  # transitions
    together = simulate_batch(2, labels, 2.0, seed=2, together=True)
    assert (np.diff(together.t) >= 0).all()
    t1, t2 = (together.t[together.user == u] for u in (1, 2))
    assert abs(t1[0] - t2[0]) < 1e-9  # both in the scene at once
    x1, x2 = (together.pos[together.user == u, J["torso"], 0].mean() for u in (1, 2))
    assert x1 < x2  # in their own lanes
    with pytest.raises(ValueError, match="unknown pose"):
        simulate_batch(1, ["SIT"], 1.0)


CAD60_STILL = CAD60_DIR / "0512172825.txt"


def test_orientation_convention_matches_real_nite_recordings(cad60_dir: Path) -> None:
    """Real Kinect/NITE frames (imported with the default mirror-x) follow the same bone axes
    as the simulator, and a still standing person has the same torso/hip orientations."""
    from poseapp.formats.cad60 import read_cad60

    real = read_cad60(CAD60_STILL)
    simulated = hold("STAND_TURNED_FORWARD", Person(1.75, seed=2), seconds=10.0,
                     position=(0.0, 2.4), sign_flip_rate=0.0)
    for batch in (real, simulated):
        R = quat_to_matrix(batch.orient)
        for joint, child, axis in BONE_AXES:
            bone = batch.pos[:, child] - batch.pos[:, joint]
            bone /= np.linalg.norm(bone, axis=1, keepdims=True)
            assert np.einsum("ni,ni->n", R[:, joint] @ np.array(axis), bone).mean() > 0.95
    for joint in ("torso", "left_hip", "right_hip", "left_shoulder"):
        q_real = real.orient[:, J[joint]].mean(axis=0)
        q_sim = simulated.orient[:, J[joint]].mean(axis=0)
        cos_half = abs(q_real @ q_sim) / np.linalg.norm(q_real) / np.linalg.norm(q_sim)
        assert np.degrees(2 * np.arccos(min(1.0, cos_half))) < 30, joint
