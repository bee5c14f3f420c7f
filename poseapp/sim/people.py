"""Simulated people and the poses they take: the scene, a person's traits, pose targets.

``UserArea``: the thesis's 180 x 240 cm user area (``x in [-0.9, 0.9], z in [1.4, 3.8]``, metres
in the camera frame of ``poseapp.skeleton``; the sensor at the origin, 1.0 m above the floor, with
the Kinect's 57 x 43 degree field of view), limited to where a body fits in the horizontal field
of view; its centre (0, 2.6) is where "stay" people stand.
``Person``: one simulated human (height, proportions, pointing arm and posture quirks: how far
they turn, look and point, how they stand and sit, how much they sway); ``random_people``.
``pose_target``: a person's joint angles for a label, a little different at each performance.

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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from poseapp.defaults import USER_AREA_X, USER_AREA_Z
from poseapp.events import split_label
from poseapp.sim.body import ANGLES, BodyDims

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

ANGLE_INDEX = {name: i for i, name in enumerate(ANGLES)}
#: Parameters interpolated during a transition: the joint angles plus the sitting blend.
PARAMS = (*ANGLES, "sit")
PARAM_INDEX = {name: i for i, name in enumerate(PARAMS)}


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
    t = np.zeros(len(PARAMS))
    sit = position == "SIT"
    t[PARAM_INDEX["sit"]] = 1.0 if sit else 0.0
    t[PARAM_INDEX["lean"]] = ((p.sit_lean_deg if sit else p.stand_lean_deg) + 2.0 * j[0]) * DEG
    t[PARAM_INDEX["head_pitch"]] = (p.head_pitch_deg + 2.0 * j[1]) * DEG
    if sit:
        hip, knee = _seated_legs(p, floor_y)
        abd = p.sit_knees_deg * DEG
    else:
        hip, knee, abd = 0.5 * p.stand_knee_deg * DEG, p.stand_knee_deg * DEG, p.stance_deg * DEG
    for side in ("l", "r"):
        t[PARAM_INDEX[f"{side}_hip"]], t[PARAM_INDEX[f"{side}_knee"]], t[PARAM_INDEX[f"{side}_abd"]] = hip, knee, abd
    # resting arms: hanging (standing) or on the lap (sitting)
    rest_el = (-70.0 if sit else -(90.0 - p.arm_rest_deg)) * DEG
    rest_elbow = (p.sit_elbow_deg if sit else p.rest_elbow_deg) * DEG
    t[PARAM_INDEX["l_az"]], t[PARAM_INDEX["r_az"]] = (45.0 if sit else 90.0) * DEG, -(45.0 if sit else 90.0) * DEG
    t[PARAM_INDEX["l_el"]] = t[PARAM_INDEX["r_el"]] = rest_el
    t[PARAM_INDEX["l_elbow"]] = t[PARAM_INDEX["r_elbow"]] = rest_elbow

    sign = {"LEFT": 1.0, "FORWARD": 0.0, "RIGHT": -1.0}[direction]
    if action == "TURNED":
        amount = p.turn_deg + sign * 0.5 * p.turn_asymmetry_deg + 4.0 * j[2]  # type: ignore[operator]
        total = sign * amount * DEG
        t[PARAM_INDEX["yaw"]] = total * p.pelvis_follow
        t[PARAM_INDEX["twist"]] = total * (1.0 - p.pelvis_follow)
    elif action == "LOOKING":
        amount = (p.look_deg + sign * 0.5 * p.look_asymmetry_deg + 5.0 * j[2]) * DEG  # type: ignore[operator]
        t[PARAM_INDEX["twist"]] = sign * amount * p.look_torso_follow
        t[PARAM_INDEX["head_yaw"]] = sign * amount * (1.0 - p.look_torso_follow)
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
        t[PARAM_INDEX["twist"]] = twist
        t[PARAM_INDEX["head_yaw"]] = float(np.clip(target * p.point_head_follow, -70 * DEG, 70 * DEG)) - twist
        s = arm[0]
        t[PARAM_INDEX[f"{s}_az"]] = target - twist
        t[PARAM_INDEX[f"{s}_el"]] = (p.point_elevation_deg + 5.0 * j[4]) * DEG
        t[PARAM_INDEX[f"{s}_elbow"]] = max(0.0, p.point_elbow_deg + 4.0 * j[5]) * DEG
    return t


__all__ = [
    "ANGLE_INDEX",
    "DEFAULT_AREA",
    "FOV_H_DEG",
    "FOV_V_DEG",
    "NEUTRAL_LABEL",
    "PARAMS",
    "PARAM_INDEX",
    "Person",
    "UserArea",
    "pose_target",
    "random_people",
]
