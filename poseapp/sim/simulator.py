"""A realistic skeleton source: simulated people taking the 18 poses in the user area.

``Person``: one simulated human (height, proportions, pointing arm and posture quirks: how
far they turn, look and point, how they stand and sit, how much they sway).
``BodySimulator``: a live frame source for one person (``set_pose``, ``set_target_position``,
``step()`` -> Frame at ``rate`` Hz); ``run(n)`` gives the next n frames at once (same frames).
``simulate_frames`` / ``simulate_batch``: labeled recordings of several people.

The scene (metres, camera frame of ``poseapp.skeleton``; conventions in ``poseapp.sim.body``):
the sensor is at the origin, ``sensor_height`` (1.0 m) above the floor, with the Kinect's
57 x 43 degree field of view. The thesis's 180 x 240 cm user area is
``x in [-0.9, 0.9], z in [1.4, 3.8]`` (``UserArea``), further limited to where a body fits in
the horizontal field of view; its centre (0, 2.6) is where "stay" people stand.

Poses (``poseapp.events.ALL_LABELS``), all relative to the person's "forward", which is partly
toward the sensor (``facing_bias``: 1 = faces the sensor, 0 = faces along -z):

- TURNED_LEFT/RIGHT: the body yawed 35-70 degrees (person-dependent) to their own left/right;
  the pelvis follows the chest by ``pelvis_follow``. TURNED_FORWARD: facing forward.
- LOOKING_LEFT/RIGHT: the head yawed 40-80 degrees, the body forward (the chest follows a
  little). LOOKING_FORWARD is the same body pose as TURNED_FORWARD.
- POINTING_LEFT/FORWARD/RIGHT: one arm extended near shoulder height; the person's
  ``pointing_arm``, or for the far side sometimes the other arm (``switch_arm_prob``),
  otherwise across the body. The head (and a little the chest) turns toward the target.
- SIT: on a chair of ``seat_height`` (hips/knees bent about 90 degrees), torso leaned.

Placement: "stay" (the thesis's poor dataset D2) keeps a person within a few centimetres of
one spot (the area's centre by default); "wander" (D1) sends them to random spots of the area
at each pose change and every 1.5-4 s while they stand; before a sitting pose they walk
there standing (unlabelled frames) and then sit down, so nobody slides around on a chair.
Walking uses a minimum-jerk path at the person's ``walk_speed`` with a leg-swinging gait.

Realism: transitions follow a minimum-jerk profile (about 1 s; labels are None meanwhile),
sway and weight shifts are slow random walks (Ornstein-Uhlenbeck), breathing, walking with a
gait, measurement noise that grows with z^2 and is correlated over ~0.25 s, orientation noise,
quaternion sign jumps (KDL branch rule plus rare random flips), confidence 0.5 for the far
limbs when turned and for joints outside the field of view, and optional tracking glitches
(a run of frames with all confidences 0: tracking lost). The head joint's orientation carries
the head's own yaw/pitch (the neck carries half of it) so that LOOKING is visible; in real NITE
data the head and neck orientations are often identical. Every random number comes from a
numpy Generator seeded by ``seed``: the same arguments give the same frames.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, fields, replace

import numpy as np

from poseapp.defaults import FRAME_RATE, USER_AREA_X, USER_AREA_Z
from poseapp.events import ALL_LABELS, split_label
from poseapp.sim.body import ANGLES, NO_ORIENTATION, BodyDims, matrix_to_quat, pose_skeleton
from poseapp.sim.body import rotvec_to_matrix as _rotvec_to_matrix
from poseapp.sim.sensor import Sensor, observe
from poseapp.skeleton import JOINT_INDEX, N_JOINTS, Frame, FrameBatch

DEG = math.pi / 180.0
#: Kinect v1 field of view (degrees).
FOV_H_DEG, FOV_V_DEG = 57.0, 43.0
NEUTRAL_LABEL = "STAND_TURNED_FORWARD"


# --- the scene -----------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class UserArea:
    """Where people stand: a floor rectangle in front of the sensor, kept inside the FOV.

    ``margin`` is the half-width of a body that must stay inside the horizontal field of view.
    """

    x_min: float = USER_AREA_X[0]
    x_max: float = USER_AREA_X[1]
    z_min: float = USER_AREA_Z[0]
    z_max: float = USER_AREA_Z[1]
    margin: float = 0.3

    @property
    def centre(self) -> tuple[float, float]:
        return (0.5 * (self.x_min + self.x_max), 0.5 * (self.z_min + self.z_max))

    def x_limits(self, z: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The usable x range at depth z (rectangle intersected with the FOV minus margin)."""
        half = np.maximum(np.asarray(z) * math.tan(FOV_H_DEG / 2 * DEG) - self.margin, 0.0)
        return np.maximum(self.x_min, -half), np.minimum(self.x_max, half)

    def clip(self, x: float | np.ndarray, z: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = np.clip(z, self.z_min, self.z_max)
        lo, hi = self.x_limits(z)
        return np.clip(x, lo, hi), z

    def contains(self, x: np.ndarray, z: np.ndarray, tolerance: float = 0.0) -> np.ndarray:
        lo, hi = self.x_limits(z)
        return (
            (z >= self.z_min - tolerance) & (z <= self.z_max + tolerance)
            & (x >= lo - tolerance) & (x <= hi + tolerance)
        )

    def sample(self, rng: np.random.Generator) -> tuple[float, float]:
        """A uniformly random usable point."""
        while True:
            x = rng.uniform(self.x_min, self.x_max)
            z = rng.uniform(self.z_min, self.z_max)
            if self.contains(np.array(x), np.array(z)):
                return float(x), float(z)

    def lanes(self, count: int) -> list[UserArea]:
        """The area split into ``count`` side-by-side strips (for people tracked together)."""
        width = (self.x_max - self.x_min) / count
        return [
            replace(self, x_min=self.x_min + i * width, x_max=self.x_min + (i + 1) * width)
            for i in range(count)
        ]


DEFAULT_AREA = UserArea()


# --- people --------------------------------------------------------------------------------

#: Trait -> (average value, how Person(seed=...) draws it: ("u", lo, hi) or ("n", mean, sd)).
_TRAITS: dict[str, tuple[float, tuple]] = {
    # anthropometric scale factors (1 = Winter's ratios)
    "arm_scale": (1.0, ("n", 1.0, 0.03)),
    "leg_scale": (1.0, ("n", 1.0, 0.03)),
    "spine_scale": (1.0, ("n", 1.0, 0.03)),
    "shoulder_scale": (1.0, ("n", 1.0, 0.07)),
    "hip_scale": (1.0, ("n", 1.0, 0.07)),
    # how the poses are taken (degrees unless noted)
    "turn_deg": (52.0, ("u", 35.0, 70.0)),
    "turn_asymmetry_deg": (0.0, ("n", 0.0, 5.0)),  # + = turns further to the left
    "pelvis_follow": (0.85, ("u", 0.65, 1.0)),
    "look_deg": (60.0, ("u", 40.0, 80.0)),
    "look_asymmetry_deg": (0.0, ("n", 0.0, 6.0)),
    "look_torso_follow": (0.05, ("u", 0.0, 0.15)),
    "point_side_deg": (80.0, ("u", 60.0, 100.0)),
    "point_forward_deg": (0.0, ("n", 0.0, 6.0)),
    "cross_body_deg": (55.0, ("u", 40.0, 70.0)),
    "point_elevation_deg": (5.0, ("u", -15.0, 25.0)),
    "point_elbow_deg": (8.0, ("u", 0.0, 25.0)),
    "switch_arm_prob": (0.5, ("c", 0.0, 0.5, 1.0)),
    "point_head_follow": (0.6, ("u", 0.2, 0.9)),
    "point_torso_follow": (0.1, ("u", 0.0, 0.25)),
    "facing_bias": (0.7, ("u", 0.3, 1.0)),
    "forward_offset_deg": (0.0, ("n", 0.0, 4.0)),
    "head_pitch_deg": (4.0, ("n", 4.0, 5.0)),
    "stand_lean_deg": (2.0, ("n", 2.0, 3.0)),
    "sit_lean_deg": (6.0, ("u", -10.0, 20.0)),
    "arm_rest_deg": (8.0, ("u", 3.0, 15.0)),
    "rest_elbow_deg": (12.0, ("u", 3.0, 35.0)),
    "sit_elbow_deg": (55.0, ("u", 30.0, 80.0)),
    "stance_deg": (3.0, ("u", 1.0, 7.0)),
    "stand_knee_deg": (3.0, ("u", 0.0, 10.0)),
    "sit_knees_deg": (8.0, ("u", 2.0, 16.0)),
    "sit_shin_deg": (8.0, ("u", -12.0, 25.0)),
    "sway": (1.0, ("u", 0.5, 2.0)),
    "transition_s": (1.0, ("u", 0.8, 1.3)),
    "walk_speed": (0.6, ("u", 0.4, 0.9)),
    "seat_height": (0.45, ("u", 0.42, 0.48)),
}


@dataclass(frozen=True)
class Person:
    """One simulated person. Unset traits are the average person, or drawn from ``seed``.

    ``Person(1.62, pointing_arm="left", seed=7)`` is a 1.62 m left-pointer whose other traits
    come from seed 7; ``Person()`` is a 1.70 m average right-pointer; ``Person.random(rng)``
    also draws height (N(1.70, 0.09) in [1.50, 1.95]) and pointing arm (15 % left).
    """

    height: float = 1.70
    pointing_arm: str = "right"
    seed: int | None = None
    arm_scale: float | None = None
    leg_scale: float | None = None
    spine_scale: float | None = None
    shoulder_scale: float | None = None
    hip_scale: float | None = None
    turn_deg: float | None = None
    turn_asymmetry_deg: float | None = None
    pelvis_follow: float | None = None
    look_deg: float | None = None
    look_asymmetry_deg: float | None = None
    look_torso_follow: float | None = None
    point_side_deg: float | None = None
    point_forward_deg: float | None = None
    cross_body_deg: float | None = None
    point_elevation_deg: float | None = None
    point_elbow_deg: float | None = None
    switch_arm_prob: float | None = None
    point_head_follow: float | None = None
    point_torso_follow: float | None = None
    facing_bias: float | None = None
    forward_offset_deg: float | None = None
    head_pitch_deg: float | None = None
    stand_lean_deg: float | None = None
    sit_lean_deg: float | None = None
    arm_rest_deg: float | None = None
    rest_elbow_deg: float | None = None
    sit_elbow_deg: float | None = None
    stance_deg: float | None = None
    stand_knee_deg: float | None = None
    sit_knees_deg: float | None = None
    sit_shin_deg: float | None = None
    sway: float | None = None
    transition_s: float | None = None
    walk_speed: float | None = None
    seat_height: float | None = None
    dims: BodyDims = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not 1.0 <= self.height <= 2.3:
            raise ValueError(f"height {self.height} m is outside 1.0-2.3 m")
        if self.pointing_arm not in ("left", "right"):
            raise ValueError(f"pointing_arm must be 'left' or 'right', not {self.pointing_arm!r}")
        rng = np.random.default_rng(self.seed) if self.seed is not None else None
        for name, (average, draw) in _TRAITS.items():
            value = None if rng is None else _draw(rng, draw)  # always draw: stable streams
            if getattr(self, name) is None:
                object.__setattr__(self, name, average if value is None else value)
        scales = {
            "upper_arm": self.arm_scale, "forearm": self.arm_scale,
            "thigh": self.leg_scale, "shin": self.leg_scale,
            "spine": self.spine_scale, "head": self.spine_scale,
            "shoulder_width": self.shoulder_scale, "hip_width": self.hip_scale,
        }
        object.__setattr__(self, "dims", BodyDims.from_height(self.height, scales))

    @classmethod
    def random(cls, rng: np.random.Generator, **overrides: float | str) -> Person:
        """A random person from the population (overrides fix chosen traits)."""
        height = float(np.clip(rng.normal(1.70, 0.09), 1.50, 1.95))
        arm = "left" if rng.random() < 0.15 else "right"
        seed = int(rng.integers(2**31))
        kwargs: dict = {"height": height, "pointing_arm": arm, "seed": seed}
        kwargs.update(overrides)
        return cls(**kwargs)

    def traits(self) -> dict[str, float | str | int | None]:
        """All traits as plain data (for file headers and reports)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "dims"}


def _draw(rng: np.random.Generator, spec: tuple) -> float:
    kind = spec[0]
    if kind == "u":
        return float(rng.uniform(spec[1], spec[2]))
    if kind == "n":
        return float(rng.normal(spec[1], spec[2]))
    return float(spec[1 + int(rng.integers(len(spec) - 1))])  # "c": choice


def random_people(count: int, seed: int = 0) -> list[Person]:
    """``count`` random people, the same for the same seed."""
    rng = np.random.default_rng([seed, 7919])
    return [Person.random(rng) for _ in range(count)]


# --- pose targets --------------------------------------------------------------------------

_A = {name: i for i, name in enumerate(ANGLES)}
#: Parameters interpolated during a transition: the joint angles plus the sitting blend.
_PARAMS = (*ANGLES, "sit")
_P = {name: i for i, name in enumerate(_PARAMS)}


def _seated_legs(person: Person, floor_y: float) -> tuple[float, float]:
    """Hip and knee flexion that put the pelvis on the seat with the feet on the floor."""
    d = person.dims
    shin_tilt = person.sit_shin_deg * DEG  # type: ignore[operator]
    hip_y = person.seat_height + 0.08  # hip joint centre above the seat
    knee_y = d.ankle + d.shin * math.cos(shin_tilt)
    hip = math.acos(max(-0.6, min(1.0, (hip_y - knee_y) / d.thigh)))
    return hip, hip - shin_tilt


def pose_target(person: Person, label: str, rng: np.random.Generator, floor_y: float) -> np.ndarray:
    """The person's joint angles for ``label`` (one performance: a little different each time)."""
    position, action, direction = split_label(label)
    p = person
    j = rng.normal(size=8)  # per-performance variation
    t = np.zeros(len(_PARAMS))
    sit = position == "SIT"
    t[_P["sit"]] = 1.0 if sit else 0.0
    t[_P["lean"]] = ((p.sit_lean_deg if sit else p.stand_lean_deg) + 2.0 * j[0]) * DEG
    t[_P["head_pitch"]] = (p.head_pitch_deg + 2.0 * j[1]) * DEG
    if sit:
        hip, knee = _seated_legs(p, floor_y)
        abd = p.sit_knees_deg * DEG
    else:
        hip, knee, abd = 0.5 * p.stand_knee_deg * DEG, p.stand_knee_deg * DEG, p.stance_deg * DEG
    for side in ("l", "r"):
        t[_P[f"{side}_hip"]], t[_P[f"{side}_knee"]], t[_P[f"{side}_abd"]] = hip, knee, abd
    # resting arms: hanging (standing) or on the lap (sitting)
    rest_el = (-70.0 if sit else -(90.0 - p.arm_rest_deg)) * DEG
    rest_elbow = (p.sit_elbow_deg if sit else p.rest_elbow_deg) * DEG
    t[_P["l_az"]], t[_P["r_az"]] = (45.0 if sit else 90.0) * DEG, -(45.0 if sit else 90.0) * DEG
    t[_P["l_el"]] = t[_P["r_el"]] = rest_el
    t[_P["l_elbow"]] = t[_P["r_elbow"]] = rest_elbow

    sign = {"LEFT": 1.0, "FORWARD": 0.0, "RIGHT": -1.0}[direction]
    if action == "TURNED":
        amount = p.turn_deg + sign * 0.5 * p.turn_asymmetry_deg + 4.0 * j[2]  # type: ignore[operator]
        total = sign * amount * DEG
        t[_P["yaw"]] = total * p.pelvis_follow
        t[_P["twist"]] = total * (1.0 - p.pelvis_follow)
    elif action == "LOOKING":
        amount = (p.look_deg + sign * 0.5 * p.look_asymmetry_deg + 5.0 * j[2]) * DEG  # type: ignore[operator]
        t[_P["twist"]] = sign * amount * p.look_torso_follow
        t[_P["head_yaw"]] = sign * amount * (1.0 - p.look_torso_follow)
    else:  # POINTING
        own = p.pointing_arm
        side_of = {1.0: "left", -1.0: "right"}
        if sign == 0.0:
            arm, target = own, (p.point_forward_deg + 4.0 * j[3]) * DEG
        elif side_of[sign] == own or rng.random() >= p.switch_arm_prob:
            arm = own
            angle = p.point_side_deg if side_of[sign] == own else p.cross_body_deg
            target = sign * (angle + 6.0 * j[3]) * DEG
        else:
            arm, target = side_of[sign], sign * (p.point_side_deg + 6.0 * j[3]) * DEG
        twist = target * p.point_torso_follow
        t[_P["twist"]] = twist
        t[_P["head_yaw"]] = float(np.clip(target * p.point_head_follow, -70 * DEG, 70 * DEG)) - twist
        s = arm[0]
        t[_P[f"{s}_az"]] = target - twist
        t[_P[f"{s}_el"]] = (p.point_elevation_deg + 5.0 * j[4]) * DEG
        t[_P[f"{s}_elbow"]] = max(0.0, p.point_elbow_deg + 4.0 * j[5]) * DEG
    return t


# --- random processes ----------------------------------------------------------------------

#: Sway components: (parameter, standard deviation, correlation time s). Sway scales the std.
_SWAY: tuple[tuple[str, float, float], ...] = (
    ("yaw", 2.5 * DEG, 2.5),
    ("twist", 1.5 * DEG, 2.0),
    ("lean", 1.2 * DEG, 3.0),
    ("roll", 1.0 * DEG, 3.0),
    ("pelvis_shift", 0.015, 4.0),
    ("head_yaw", 4.0 * DEG, 1.5),
    ("head_pitch", 3.0 * DEG, 2.0),
    ("head_roll", 2.0 * DEG, 2.0),
    ("l_az", 3.0 * DEG, 1.5),
    ("l_el", 3.0 * DEG, 1.5),
    ("l_elbow", 3.0 * DEG, 1.5),
    ("r_az", 3.0 * DEG, 1.5),
    ("r_el", 3.0 * DEG, 1.5),
    ("r_elbow", 3.0 * DEG, 1.5),
    ("l_hip", 1.5 * DEG, 3.0),
    ("r_hip", 1.5 * DEG, 3.0),
    ("l_knee", 1.5 * DEG, 3.0),
    ("r_knee", 1.5 * DEG, 3.0),
)
_N_SWAY = len(_SWAY)
_DRIFT_STD, _DRIFT_TAU = 0.03, 6.0  # standing-in-place shuffle of x and z (m, s)
_POS_NOISE_TAU, _ROT_NOISE_TAU, _OCCLUSION_TAU = 0.4, 0.5, 0.7
_FLIP_EPISODE_S = 0.5
_N_AR = _N_SWAY + 2 + 3 * N_JOINTS + 3 * N_JOINTS + 2

#: Per-joint factors for the measurement noise (hands and feet are the noisiest).
_JOINT_NOISE = np.ones(N_JOINTS)
for _name, _factor in (("head", 0.8), ("torso", 0.6), ("neck", 0.7), ("left_hand", 1.8),
                       ("right_hand", 1.8), ("left_foot", 1.5), ("right_foot", 1.5),
                       ("left_elbow", 1.3), ("right_elbow", 1.3)):
    _JOINT_NOISE[JOINT_INDEX[_name]] = _factor


def position_noise_std(z: np.ndarray | float) -> np.ndarray:
    """Standard deviation (m) of the position noise at depth z, before the per-joint factor."""
    return 0.002 + 0.0008 * np.square(z)


def orientation_noise_std(z: np.ndarray | float) -> np.ndarray:
    """Standard deviation (rad) of each rotation-vector component of the orientation noise."""
    return (1.0 + 0.3 * np.square(z)) * DEG


def _minjerk(tau: np.ndarray) -> np.ndarray:
    return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))


def _minjerk_rate(tau: np.ndarray) -> np.ndarray:
    return 30.0 * tau * tau * (1.0 - tau) ** 2


_LEFT_FAR = np.array([JOINT_INDEX[j] for j in ("left_elbow", "left_hand")])
_RIGHT_FAR = np.array([JOINT_INDEX[j] for j in ("right_elbow", "right_hand")])
_LEFT_LEG = np.array([JOINT_INDEX[j] for j in ("left_knee", "left_foot")])
_RIGHT_LEG = np.array([JOINT_INDEX[j] for j in ("right_knee", "right_foot")])
_LHAND, _RHAND = JOINT_INDEX["left_hand"], JOINT_INDEX["right_hand"]
_NO_ORIENT = list(NO_ORIENTATION)


# --- the live source -----------------------------------------------------------------------


class BodySimulator:
    """One simulated person in front of the sensor, frame by frame.

    ``set_pose(label)`` starts a smooth transition to the pose; ``set_target_position(x, z)``
    makes the person walk there (clipped to the user area); ``step()`` returns the frame at
    the current time and advances 1/rate s; ``run(n)`` returns the next n frames as a batch,
    identical to n ``step()`` calls. Frames carry the pose as ``label`` once the transition
    has ended, None during it. ``glitch_rate`` (per minute) adds tracking losses.
    """

    def __init__(
        self,
        person: Person,
        seed: int | np.random.Generator | None = 0,
        rate: float = FRAME_RATE,
        *,
        user: int = 1,
        t0: float = 0.0,
        position: tuple[float, float] | None = None,
        pose: str = NEUTRAL_LABEL,
        area: UserArea = DEFAULT_AREA,
        sensor_height: float = 1.0,
        noise: float = 1.0,
        glitch_rate: float = 0.0,
        sign_flip_rate: float = 0.01,
    ) -> None:
        if rate <= 0:
            raise ValueError("rate must be positive")
        self.person = person
        self.rate = float(rate)
        self.dt = 1.0 / self.rate
        self.user = int(user)
        self.area = area
        self.floor_y = -float(sensor_height)
        self.noise = float(noise)
        self.glitch_rate = float(glitch_rate)
        self.sign_flip_rate = float(sign_flip_rate)
        root = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        self._rng_pose, self._rng_ar, self._rng_events = root.spawn(3)
        self._frame_index = 0
        self.t0 = float(t0)

        # pose transition state
        self._label = pose
        target = pose_target(person, pose, self._rng_pose, self.floor_y)
        self._p_from = target.copy()
        self._p_to = target
        self._p_start, self._p_duration = self.t0 - 1.0, 1e-9

        # walking state
        x, z = position if position is not None else area.centre
        x, z = (float(v) for v in area.clip(x, z))
        self._xz_from = np.array([x, z])
        self._xz_to = self._xz_from.copy()
        self._w_start, self._w_duration = self.t0 - 1.0, 1e-9
        self._travelled = 0.0  # distance walked before the current walk

        # autoregressive processes: sway, drift, position noise, orientation noise, occlusion
        taus = np.concatenate([
            [tau for _, _, tau in _SWAY], [_DRIFT_TAU] * 2,
            [_POS_NOISE_TAU] * (3 * N_JOINTS), [_ROT_NOISE_TAU] * (3 * N_JOINTS),
            [_OCCLUSION_TAU] * 2,
        ])
        self._ar_a = np.exp(-self.dt / taus)
        self._ar_b = np.sqrt(1.0 - self._ar_a**2)
        stds = np.concatenate([
            [std * person.sway for _, std, _ in _SWAY],  # type: ignore[operator]
            [_DRIFT_STD * person.sway] * 2,  # type: ignore[operator]
            [1.0] * (6 * N_JOINTS), [0.08] * 2,
        ])
        self._ar_std = stds
        self._ar = self._rng_ar.standard_normal(_N_AR) * stds  # stationary start
        self._flipped = np.zeros(N_JOINTS, dtype=bool)
        self._glitch_left = 0
        self._breath_phase = float(self._rng_pose.uniform(0, 2 * math.pi))
        self._breath_hz = float(self._rng_pose.uniform(0.2, 0.33))
        self._stride = 0.8 * person.height

    # -- commands --------------------------------------------------------------------------

    @property
    def t(self) -> float:
        """Time of the next frame."""
        return self.t0 + self._frame_index * self.dt

    @property
    def pose(self) -> str:
        """The pose being taken (or transitioned to)."""
        return self._label

    @property
    def in_transition(self) -> bool:
        return self.t < self._p_start + self._p_duration

    @property
    def position(self) -> tuple[float, float]:
        """Where the person is heading (pelvis x, z on the floor), the current walk target."""
        return float(self._xz_to[0]), float(self._xz_to[1])

    @property
    def walking_time_left(self) -> float:
        """Seconds until the person reaches the target position (0 when standing still)."""
        return max(0.0, self._w_start + self._w_duration - self.t)

    def current_position(self) -> tuple[float, float]:
        xz, _, _ = self._walk(np.array([self.t]))
        return float(xz[0, 0]), float(xz[0, 1])

    def set_pose(self, label: str, duration: float | None = None) -> float:
        """Start moving into ``label``; returns the transition's duration (s)."""
        if label not in ALL_LABELS:
            raise ValueError(f"unknown pose {label!r}; expected one of {', '.join(ALL_LABELS)}")
        now = np.array([self.t])
        current = self._params(now)[0]
        target = pose_target(self.person, label, self._rng_pose, self.floor_y)
        if duration is None:
            duration = self.person.transition_s * float(self._rng_pose.uniform(0.85, 1.15))  # type: ignore[operator]
            if target[_P["sit"]] != current[_P["sit"]]:
                duration *= 1.4  # sitting down / standing up takes longer
        self._p_from, self._p_to = current, target
        self._p_start, self._p_duration = self.t, max(float(duration), 1e-9)
        self._label = label
        return self._p_duration

    def set_target_position(self, x: float, z: float) -> tuple[float, float]:
        """Walk to (x, z) (clipped to the user area); returns the clipped target."""
        x, z = (float(v) for v in self.area.clip(x, z))
        now = np.array([self.t])
        xz, travelled, _ = self._walk(now)
        self._travelled = float(travelled[0])
        self._xz_from = xz[0]
        self._xz_to = np.array([x, z])
        distance = float(np.hypot(*(self._xz_to - self._xz_from)))
        self._w_start = self.t
        self._w_duration = max(distance / self.person.walk_speed + 0.4, 1e-9) if distance else 1e-9  # type: ignore[operator]
        return x, z

    # -- frames ----------------------------------------------------------------------------

    def step(self) -> Frame:
        """The frame at the current time; advances the clock by 1/rate s."""
        return self.run(1).frame(0)

    def run(self, n: int) -> FrameBatch:
        """The next ``n`` frames (vectorised; the same frames as n calls of ``step``)."""
        if n <= 0:
            return FrameBatch.empty()
        times = self.t0 + (self._frame_index + np.arange(n)) * self.dt
        self._frame_index += n
        person, dims = self.person, self.person.dims

        params = self._params(times)
        xz, travelled, speed = self._walk(times)

        # autoregressive noise, one draw per frame (so run(n) == n x step())
        eps = self._rng_ar.standard_normal((n, _N_AR))
        ar = np.empty((n, _N_AR))
        state, a, b = self._ar, self._ar_a, self._ar_b * self._ar_std
        for i in range(n):
            state = a * state + b * eps[i]
            ar[i] = state
        self._ar = state
        k = 0
        sway = ar[:, k:k + _N_SWAY]
        k += _N_SWAY
        drift = ar[:, k:k + 2]
        k += 2
        pos_noise = ar[:, k:k + 3 * N_JOINTS].reshape(n, N_JOINTS, 3)
        k += 3 * N_JOINTS
        rot_noise = ar[:, k:k + 3 * N_JOINTS].reshape(n, N_JOINTS, 3)
        k += 3 * N_JOINTS
        occlusion_noise = ar[:, k:k + 2]

        sit = params[:, _P["sit"]]
        standing = 1.0 - sit
        q = {name: params[:, _A[name]].copy() for name in ANGLES}
        for i, (name, _, _) in enumerate(_SWAY):
            factor = standing if name.endswith(("_hip", "_knee")) else 1.0
            q[name] += sway[:, i] * factor
        x, z = self.area.clip(xz[:, 0] + drift[:, 0], xz[:, 1] + drift[:, 1])

        # "forward" leans toward the sensor; yaw is positive toward the person's left
        bearing = np.arctan2(x, z)
        q["yaw"] += person.forward_offset_deg * DEG - person.facing_bias * bearing  # type: ignore[operator]

        # walking gait and breathing
        phase = 2.0 * math.pi * travelled / self._stride
        amp = 18.0 * DEG * np.clip(speed / 0.8, 0.0, 1.0) * standing
        swing = amp * np.sin(phase)
        q["l_hip"] += swing
        q["r_hip"] -= swing
        q["l_knee"] += 1.4 * amp * np.maximum(0.0, np.cos(phase))
        q["r_knee"] += 1.4 * amp * np.maximum(0.0, -np.cos(phase))
        q["breath"] = 0.004 * np.sin(self._breath_phase + 2 * math.pi * self._breath_hz * times)
        q["lean"] -= 0.3 * DEG * np.sin(self._breath_phase + 2 * math.pi * self._breath_hz * times)

        pos, rot = pose_skeleton(dims, q, x, z, self.floor_y)

        # measurement noise: orientations (local-frame perturbation) and positions
        depth = pos[:, :, 2]
        if self.noise > 0:
            rot_std = self.noise * orientation_noise_std(depth)
            rot_std[:, _NO_ORIENT] = 0.0
            rot = rot @ _rotvec_to_matrix(rot_noise * (rot_std * _JOINT_NOISE)[:, :, None])
            pos = pos + pos_noise * (self.noise * position_noise_std(depth) * _JOINT_NOISE)[:, :, None]
        orient = matrix_to_quat(rot)
        orient[:, _NO_ORIENT] = (0.0, 0.0, 0.0, 1.0)

        # events: sign flips, glitches
        u = self._rng_events.random((n, N_JOINTS + 2))
        flip_u = u[:, :N_JOINTS].copy()
        flip_u[:, _NO_ORIENT] = 1.0  # hands and feet stay identity
        flipped = self._flip_episodes(flip_u)
        orient[flipped] *= -1.0

        conf = self._confidence(pos, rot, x, z, occlusion_noise)
        lost = np.zeros(n, dtype=bool)
        p_glitch = self.glitch_rate / 60.0 * self.dt
        for i in range(n):
            if self._glitch_left > 0:
                lost[i] = True
                self._glitch_left -= 1
            elif p_glitch > 0 and u[i, N_JOINTS] < p_glitch:
                lost[i] = True
                self._glitch_left = int(u[i, N_JOINTS + 1] * 0.6 * self.rate)  # up to 0.6 s
        conf[lost] = 0.0

        labels = np.full(n, None, dtype=object)
        labels[times >= self._p_start + self._p_duration] = self._label
        return FrameBatch(
            t=times, user=np.full(n, self.user, dtype=np.int64), pos=pos, orient=orient,
            conf=conf, labels=labels,
        )

    # -- internals -------------------------------------------------------------------------

    def _flip_episodes(self, u: np.ndarray) -> np.ndarray:
        """(n, 15) mask of quaternions reported as -q: short episodes (mean 0.5 s) that start
        at ``sign_flip_rate`` per second and joint, like a converter switching branches."""
        p_on = self.sign_flip_rate * self.dt
        p_off = self.dt / _FLIP_EPISODE_S
        state = self._flipped
        out = np.zeros(u.shape, dtype=bool)
        if not state.any() and not (u < p_on).any():
            return out
        for i in range(len(u)):
            state = np.where(state, u[i] >= p_off, u[i] < p_on)
            out[i] = state
        self._flipped = state
        return out

    def _params(self, times: np.ndarray) -> np.ndarray:
        tau = np.clip((times - self._p_start) / self._p_duration, 0.0, 1.0)
        s = _minjerk(tau)[:, None]
        return self._p_from + (self._p_to - self._p_from) * s

    def _walk(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pelvis (x, z), total distance walked and walking speed at ``times``."""
        tau = np.clip((times - self._w_start) / self._w_duration, 0.0, 1.0)
        delta = self._xz_to - self._xz_from
        distance = float(np.hypot(*delta))
        s = _minjerk(tau)
        xz = self._xz_from + delta * s[:, None]
        speed = distance / self._w_duration * _minjerk_rate(tau)
        return xz, self._travelled + distance * s, speed

    def _confidence(
        self, pos: np.ndarray, rot: np.ndarray, x: np.ndarray, z: np.ndarray, noise: np.ndarray
    ) -> np.ndarray:
        n = len(pos)
        conf = np.ones((n, N_JOINTS))
        # how far the chest is turned from the line of sight: + = the left side is away
        chest_left = rot[:, JOINT_INDEX["torso"], :, 0]  # the torso's local x (person's left)
        sight = np.stack([x, np.zeros(n), z], axis=-1) / np.hypot(x, z)[:, None]
        away = np.einsum("ni,ni->n", chest_left, sight)  # sin of the relative yaw
        left_score = away + noise[:, 0]
        right_score = -away + noise[:, 1]
        for score, arm, leg, hand in (
            (left_score, _LEFT_FAR, _LEFT_LEG, _LHAND),
            (right_score, _RIGHT_FAR, _RIGHT_LEG, _RHAND),
        ):
            conf[np.ix_(score > 0.72, arm)] = 0.5
            conf[np.ix_(score > 0.85, leg)] = 0.5
            conf[score > 0.93, hand] = 0.0
        # outside the field of view: the tracker only guesses
        outside = (np.abs(pos[:, :, 0]) > pos[:, :, 2] * math.tan(FOV_H_DEG / 2 * DEG)) | (
            np.abs(pos[:, :, 1]) > pos[:, :, 2] * math.tan(FOV_V_DEG / 2 * DEG)
        )
        conf[outside] = np.minimum(conf[outside], 0.5)
        return conf


# --- recordings ----------------------------------------------------------------------------


def simulate_batches(
    people: Sequence[Person] | int,
    labels: Sequence[str] = ALL_LABELS,
    seconds_per_pose: float = 5.0,
    wander: bool = False,
    seed: int = 0,
    *,
    rate: float = FRAME_RATE,
    together: bool = False,
    shuffle: bool = False,
    area: UserArea = DEFAULT_AREA,
    place: tuple[float, float] | None = None,
    glitch_rate: float = 0.0,
    noise: float = 1.0,
    sign_flip_rate: float = 0.01,
    first_user: int = 1,
    gap_seconds: float = 2.0,
    t0: float = 0.0,
    sensor: Sensor | None = None,
) -> Iterator[FrameBatch]:
    """The recording of :func:`simulate_frames` as consecutive batches (one per move/pose),
    as ``sensor`` (placement, convention, orientations or not) reports it."""
    if sensor is not None and not sensor.is_reference:
        for batch in simulate_batches(
            people, labels, seconds_per_pose, wander, seed, rate=rate, together=together,
            shuffle=shuffle, area=area, place=place, glitch_rate=glitch_rate, noise=noise,
            sign_flip_rate=sign_flip_rate, first_user=first_user, gap_seconds=gap_seconds,
            t0=t0,
        ):
            yield observe(batch, sensor)
        return
    if seconds_per_pose <= 0:
        raise ValueError("seconds_per_pose must be positive")
    if rate <= 0:
        raise ValueError("rate must be positive")
    for label in labels:
        if label not in ALL_LABELS:
            raise ValueError(f"unknown pose {label!r}; expected one of {', '.join(ALL_LABELS)}")
    crowd = random_people(people, seed) if isinstance(people, int) else list(people)
    if not crowd or not labels:
        return
    rngs = np.random.default_rng([seed, 104729]).spawn(len(crowd))
    areas = area.lanes(len(crowd)) if together else [area] * len(crowd)

    def script(i: int, start: float) -> Iterator[FrameBatch]:
        rng = rngs[i]
        order = list(labels)
        if shuffle:
            order = [order[k] for k in rng.permutation(len(order))]
        if wander:
            start_xz = areas[i].sample(rng)
        else:
            centre = place if place is not None else areas[i].centre
            start_xz = (centre[0] + rng.normal(0, 0.05), centre[1] + rng.normal(0, 0.05))
        sim = BodySimulator(
            crowd[i], rng, rate, user=first_user + i, t0=start, position=start_xz,
            area=areas[i], noise=noise, glitch_rate=glitch_rate, sign_flip_rate=sign_flip_rate,
        )
        return _perform(sim, order, seconds_per_pose, wander, rng)

    if not together:
        start = t0
        for i in range(len(crowd)):
            last = None
            for batch in script(i, start):
                last = batch
                yield batch
            if last is not None:
                start = float(last.t[-1]) + 1.0 / rate + gap_seconds
        return
    # together: everyone at once, frames interleaved in time order
    scripts = [script(i, t0) for i in range(len(crowd))]
    pending = [next(s, None) for s in scripts]
    while any(b is not None for b in pending):
        horizon = min(float(b.t[-1]) for b in pending if b is not None)
        parts = []
        for k, b in enumerate(pending):
            if b is None:
                continue
            take = b.t <= horizon + 1e-9
            parts.append(b.select(take))
            rest = b.select(~take)
            pending[k] = rest if len(rest) else next(scripts[k], None)
        merged = FrameBatch.concat(parts)
        yield merged.select(np.lexsort((merged.user, merged.t)))


def _perform(
    sim: BodySimulator,
    labels: Sequence[str],
    seconds_per_pose: float,
    wander: bool,
    rng: np.random.Generator,
) -> Iterator[FrameBatch]:
    """One person's recording: each pose after its transition, walking about if ``wander``."""
    rate = sim.rate
    for label in labels:
        sitting = split_label(label)[0] == "SIT"
        if wander and sitting and rng.random() < 0.8:
            # walk to the next chair standing (unlabelled frames), then sit down there
            stand_up = sim.set_pose(NEUTRAL_LABEL) if sim.pose.startswith("SIT") else 0.0
            sim.set_target_position(*sim.area.sample(rng))
            between = sim.run(int(math.ceil(max(stand_up, sim.walking_time_left) * rate)))
            between.labels[:] = None
            if len(between):
                yield between
        duration = sim.set_pose(label)
        if wander and not sitting and rng.random() < 0.8:
            sim.set_target_position(*sim.area.sample(rng))
        frames_left = int(math.ceil(duration * rate)) + int(round(seconds_per_pose * rate))
        while frames_left > 0:
            if wander and not sitting:
                chunk = min(frames_left, max(1, int(rng.uniform(1.5, 4.0) * rate)))
            else:
                chunk = frames_left
            yield sim.run(chunk)
            frames_left -= chunk
            if wander and not sitting and frames_left > 0 and rng.random() < 0.7:
                sim.set_target_position(*sim.area.sample(rng))


def simulate_batch(*args, **kwargs) -> FrameBatch:
    """The whole recording of :func:`simulate_frames` as one FrameBatch (the fast path)."""
    return FrameBatch.concat(list(simulate_batches(*args, **kwargs)))


def simulate_frames(
    people: Sequence[Person] | int,
    labels: Sequence[str] = ALL_LABELS,
    seconds_per_pose: float = 5.0,
    wander: bool = False,
    seed: int = 0,
    **options,
) -> Iterator[Frame]:
    """Labeled frames of several people taking poses, in time order.

    ``people`` is a list of Person or a count of random people (``random_people(count, seed)``).
    Each person gets their own user id (``first_user``, +1, ...) and performs ``labels`` in
    order (``shuffle=True``: a random order per person), each pose held for
    ``seconds_per_pose`` after a transition of about 1 s whose frames have label None.
    People come one after another (``gap_seconds`` apart), or all at once in side-by-side
    lanes of the area with ``together=True``. ``wander=False`` is the thesis's D2 (everyone
    stays near the centre of the area, or ``place``); ``wander=True`` is D1 (people walk to
    random spots between and, when standing, during poses). Options: ``rate`` (Hz), ``area``,
    ``glitch_rate`` (tracking losses per minute), ``noise`` (measurement noise scale), ``t0``,
    ``sensor`` (``poseapp.sim.sensor.Sensor``: another placement, convention or no
    orientations).
    """
    for batch in simulate_batches(people, labels, seconds_per_pose, wander, seed, **options):
        yield from batch


__all__ = [
    "DEFAULT_AREA",
    "BodySimulator",
    "Person",
    "UserArea",
    "orientation_noise_std",
    "random_people",
    "pose_target",
    "position_noise_std",
    "simulate_batch",
    "simulate_batches",
    "simulate_frames",
]
