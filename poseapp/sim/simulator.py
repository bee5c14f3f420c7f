"""A realistic skeleton source: a simulated person taking the 18 poses in the user area.

``BodySimulator``: a live frame source for one person (``set_pose``, ``set_target_position``,
``step()`` -> Frame at ``rate`` Hz); ``run(n)`` gives the next n frames at once (same frames).
Who the people are and what each pose is: ``poseapp.sim.people``; labelled recordings of
several people (``simulate_frames`` / ``simulate_batch``): ``poseapp.sim.recordings``.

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

import numpy as np

from poseapp.defaults import FRAME_RATE
from poseapp.events import ALL_LABELS
from poseapp.sim.body import ANGLES, NO_ORIENTATION, matrix_to_quat, pose_skeleton
from poseapp.sim.body import rotvec_to_matrix as _rotvec_to_matrix
from poseapp.sim.people import (
    ANGLE_INDEX,
    DEFAULT_AREA,
    DEG,
    FOV_H_DEG,
    FOV_V_DEG,
    NEUTRAL_LABEL,
    PARAM_INDEX,
    Person,
    UserArea,
    pose_target,
)
from poseapp.skeleton import JOINT_INDEX, N_JOINTS, Frame, FrameBatch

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
            if target[PARAM_INDEX["sit"]] != current[PARAM_INDEX["sit"]]:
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

        sit = params[:, PARAM_INDEX["sit"]]
        standing = 1.0 - sit
        q = {name: params[:, ANGLE_INDEX[name]].copy() for name in ANGLES}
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



__all__ = ["BodySimulator", "orientation_noise_std", "position_noise_std"]
