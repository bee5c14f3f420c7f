"""Builders shared by the tests: numpy-made labelled skeletons and the simulated scenario.

``synthetic_batch`` builds labelled skeletons with numpy: a rigid stick figure placed
anywhere in the user area, turned, looking, pointing, sitting or standing, with the OpenNI
conventions (identity quaternion = facing the sensor, hands and feet carry identity
quaternions). ``scenario_frames`` is a simulated stream with noise, a second user and losses.
"""

from __future__ import annotations

import functools

import numpy as np

from poseapp.events import ALL_LABELS, split_label
from poseapp.learning.tree import PoseModel
from poseapp.sim.people import random_people
from poseapp.sim.recordings import simulate_batch
from poseapp.sim.simulator import BodySimulator
from poseapp.skeleton import JOINT_INDEX, JOINTS, N_JOINTS, Frame, FrameBatch

RATE = 30.0

# Joint offsets in the body frame (right, up, forward), metres, for a 1.75 m standing person,
# origin between the feet.
_STAND = {
    "head": (0.0, 1.62, 0.0), "neck": (0.0, 1.45, 0.0), "torso": (0.0, 1.20, 0.0),
    "left_shoulder": (-0.20, 1.42, 0.0), "left_elbow": (-0.23, 1.14, 0.0),
    "left_hand": (-0.24, 0.88, 0.02), "right_shoulder": (0.20, 1.42, 0.0),
    "right_elbow": (0.23, 1.14, 0.0), "right_hand": (0.24, 0.88, 0.02),
    "left_hip": (-0.10, 0.95, 0.0), "left_knee": (-0.10, 0.52, 0.02),
    "left_foot": (-0.10, 0.08, 0.0), "right_hip": (0.10, 0.95, 0.0),
    "right_knee": (0.10, 0.52, 0.02), "right_foot": (0.10, 0.08, 0.0),
}
_TURN = {"LEFT": 45.0, "FORWARD": 0.0, "RIGHT": -45.0}  # degrees towards the person's left


def _quat_y(angle: np.ndarray) -> np.ndarray:
    half = np.radians(angle) / 2
    q = np.zeros(angle.shape + (4,))
    q[..., 1], q[..., 3] = np.sin(-half), np.cos(half)  # yaw to the left = -rotation about y
    return q


def synthetic_batch(
    labels, n_per_label: int, seed: int = 0, wander: bool = True, size: float = 1.0,
    user: int = 1, noise: float = 0.01,
) -> FrameBatch:
    """Labelled frames, one contiguous segment per label (in the order given)."""
    rng = np.random.default_rng(seed)
    batches = []
    t0 = 0.0
    base = np.array([_STAND[j] for j in JOINTS]) * size
    for label in labels:
        position, action, direction = split_label(label)
        n = n_per_label
        body = np.repeat(base[None], n, axis=0)
        if position == "SIT":
            hips = [JOINT_INDEX[j] for j in ("left_hip", "right_hip", "torso", "neck", "head",
                                             "left_shoulder", "right_shoulder", "left_elbow",
                                             "right_elbow", "left_hand", "right_hand")]
            body[:, hips, 1] -= 0.45 * size
            for side in ("left", "right"):
                knee, hip = JOINT_INDEX[f"{side}_knee"], JOINT_INDEX[f"{side}_hip"]
                body[:, knee, 1] = body[:, hip, 1]
                body[:, knee, 2] = 0.45 * size
                body[:, JOINT_INDEX[f"{side}_foot"], 2] = 0.45 * size
        yaw = np.full(n, 0.0)
        head_yaw = np.zeros(n)
        if action == "TURNED":
            yaw += _TURN[direction]
        elif action == "LOOKING":
            head_yaw += _TURN[direction] * 1.3
        else:  # POINTING with the right arm to the left, forward or right
            ang = np.radians(_TURN[direction] * 1.6)
            sh = body[:, JOINT_INDEX["right_shoulder"]]
            for joint, reach in (("right_elbow", 0.28), ("right_hand", 0.55)):
                body[:, JOINT_INDEX[joint]] = sh + reach * size * np.array(
                    [-np.sin(ang), 0.0, np.cos(ang)])
        yaw = yaw + rng.normal(0, 5, n)
        head_yaw = head_yaw + rng.normal(0, 4, n)
        body += rng.normal(0, noise, body.shape)
        # place: somewhere in the 1.8 x 2.4 m area 1.2-3.6 m in front of the sensor
        if wander:
            x = np.cumsum(rng.normal(0, 0.01, n)) + rng.uniform(-0.9, 0.9)
            z = np.cumsum(rng.normal(0, 0.01, n)) + rng.uniform(1.5, 3.3)
            x, z = np.clip(x, -0.9, 0.9), np.clip(z, 1.2, 3.6)
        else:
            x, z = rng.normal(0, 0.02, n), 2.4 + rng.normal(0, 0.02, n)
        # turned towards the sensor: yaw is relative to the line of sight
        phi = np.degrees(np.arctan2(x, z))
        world_yaw = yaw - phi
        a = np.radians(world_yaw)[:, None]
        # body (right, up, forward) -> camera for a person facing the sensor: (-x, y, -z),
        # then turned by world_yaw to the person's left.
        right, up, fwd = body[..., 0], body[..., 1], body[..., 2]
        cx = -right * np.cos(a) + fwd * np.sin(a)
        cz = -fwd * np.cos(a) - right * np.sin(a)
        pos = np.stack((cx + x[:, None], up, cz + z[:, None]), axis=-1)
        orient = _quat_y(np.repeat(world_yaw[:, None], N_JOINTS, axis=1))
        orient[:, JOINT_INDEX["head"]] = _quat_y(world_yaw + head_yaw)
        for j in ("left_hand", "right_hand", "left_foot", "right_foot"):
            orient[:, JOINT_INDEX[j]] = (0.0, 0.0, 0.0, 1.0)
        conf = np.ones((n, N_JOINTS))
        batches.append(FrameBatch(
            t=t0 + np.arange(n) / 30.0, user=np.full(n, user), pos=pos, orient=orient,
            conf=conf, labels=np.full(n, label, dtype=object)))
        t0 += n / 30.0 + 1.0
    return FrameBatch.concat(batches)


TURNED = ("STAND_TURNED_LEFT", "STAND_TURNED_FORWARD", "STAND_TURNED_RIGHT")


PEOPLE = random_people(3, seed=5)


@functools.cache
def taught_pose_model() -> PoseModel:
    """A real PoseModel (body features) taught all 18 poses by the three simulated people."""
    batch = simulate_batch(PEOPLE, ALL_LABELS, seconds_per_pose=3.0, seed=11)
    return PoseModel("body", ccp_alpha=0.0).fit(batch)


def _hold(person, user: int, pose: str, t0: float, seconds: float, seed: int,
          position=None) -> list[Frame]:
    sim = BodySimulator(person, seed, RATE, user=user, t0=t0, pose=pose, position=position)
    return list(sim.run(int(round(seconds * RATE))))


def scenario_frames(seed: int = 3) -> list[Frame]:
    """User 1 (a person the model was taught by) goes through poses with real simulated
    transitions, two bursts of wrong frames shorter than the dwell, 2 s of unstable frames
    (alternating poses: nothing is confident), and 0.5 s of tracking loss; user 2 enters at
    3 s and walks out of view at 8 s (no lost frame: the timeout notices)."""
    p1, p2 = PEOPLE[0], PEOPLE[1]
    # User 1 starts in the pose: standing forward is taught both as TURNED_FORWARD and
    # LOOKING_FORWARD (the same body pose), so a start there would be announced as either.
    sim = BodySimulator(p1, seed, RATE, user=1, t0=0.0, pose="STAND_TURNED_LEFT")
    out: list[Frame] = []

    def run_until(t_end: float) -> None:
        out.extend(sim.run(int(round((t_end - sim.t) * RATE))))

    def splice(frames: list[Frame]) -> None:
        index = {round(f.t * RATE): i for i, f in enumerate(out)}
        for f in frames:
            out[index[round(f.t * RATE)]] = f

    run_until(4.0)
    splice(_hold(p1, 1, "SIT_LOOKING_RIGHT", 2.5, 5 / RATE, seed + 1))  # 5 wrong frames
    sim.set_pose("SIT_POINTING_FORWARD")
    run_until(11.0)
    splice(_hold(p1, 1, "STAND_TURNED_LEFT", 7.0, 10 / RATE, seed + 2))  # 10 wrong frames
    mix = [_hold(p1, 1, pose, 9.0, 2.0, seed + 3 + k) for k, pose in
           enumerate(("STAND_TURNED_LEFT", "SIT_LOOKING_RIGHT", "STAND_POINTING_RIGHT"))]
    splice([mix[i % 3][i] for i in range(len(mix[0]))])  # 9-11 s: unstable
    sim.set_pose("SIT_LOOKING_RIGHT")
    run_until(14.0)
    sim.set_pose("STAND_TURNED_LEFT")
    run_until(14.5)
    for i in range(len(out) - 15, len(out)):  # 14.0-14.5 s: tracking lost
        f = out[i]
        out[i] = Frame(f.t, f.user, f.pos, f.orient, np.zeros_like(f.conf), None)
    run_until(17.0)
    out += _hold(p2, 2, "STAND_POINTING_RIGHT", 3.0, 5.0, seed + 9, position=(0.6, 2.8))
    out.sort(key=lambda f: (f.t, f.user))
    return out




class ManualTime:
    """A stand-in for the ``time`` module of code that paces itself (``monotonic``, ``sleep``):
    time moves only when the code sleeps or the test calls :meth:`spend`, so a pacing test
    checks the schedule exactly, on any machine under any load. ``sleeps`` lists the delays
    asked for."""

    def __init__(self, start: float = 1000.0) -> None:
        self.now = float(start)
        self.sleeps: list[float] = []

    def monotonic(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        assert seconds >= 0, seconds
        self.sleeps.append(seconds)
        self.now += seconds

    def spend(self, seconds: float) -> None:
        """The consumer works for ``seconds`` (the clock moves on without a sleep)."""
        self.now += seconds
