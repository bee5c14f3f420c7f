"""Where is up? Estimating a sensor's tilt from the people it sees, and levelling frames.

The ``body`` features take the camera's y as up (see ``poseapp.learning.features``). A
sensor tilted by more than a few degrees (a robot looking up at people, a ceiling mount) is
levelled first: :func:`estimate_up` finds gravity in the sensor's coordinates from a stretch
of frames, :func:`level` rotates frames (positions and orientations) so that it becomes y.

How up is estimated, in order:

1. ``floor``: the feet (confidence > 0) over the frames lie on the floor. When they cover
   the floor in two directions (standard deviation >= ``FLOOR_SPREAD`` m across the
   feet's main direction, e.g. somebody walking about), the floor plane's normal is up.
2. ``body``: otherwise the median over frames of the body's own up (spine plus shanks,
   :func:`body_up`) in the frames where the person stands straight (spine, thighs and
   shanks within ``STRAIGHT_DEG`` of one line: :func:`standing_straight`); a seated person
   leans and tilts the shins (20-25 degrees is common), so seated frames do not count.
   Not trusted alone: a person reclined on a couch lies 30-50 degrees off in one line, so
   it is used only when within ``MAX_TILT_DEG`` of the camera's y.
3. ``camera``: else the camera's y (a level sensor).

Every estimate more than ``MAX_TILT_DEG`` from the camera's y is refused in favour of the
next, so a stream never makes things worse than assuming a level sensor.
"""

from __future__ import annotations

import numpy as np

from poseapp.skeleton import JOINT_INDEX, TORSO, FrameBatch

_J = JOINT_INDEX
_NECK, _LHIP, _RHIP = _J["neck"], _J["left_hip"], _J["right_hip"]
_LKNEE, _RKNEE, _LFOOT, _RFOOT = _J["left_knee"], _J["right_knee"], _J["left_foot"], _J["right_foot"]
_HEAD = _J["head"]

#: Estimates further than this from the camera's y are not trusted (degrees).
MAX_TILT_DEG = 25.0
#: The feet must cover the floor this much (metres, standard deviation) in two directions.
FLOOR_SPREAD = 0.15
#: Fewest frames an estimate is made from.
MIN_FRAMES = 15
#: Spine, thighs and shanks within this of one line (degrees): standing straight.
STRAIGHT_DEG = 20.0

_Y = np.array([0.0, 1.0, 0.0])


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def body_up(pos: np.ndarray) -> np.ndarray:
    """Per frame, the body's own up ``(n, 3)`` from positions ``(n, 15, 3)`` (NaN = lost):
    the spine's direction (mid-hips -> neck) plus the mean of the seen shanks' (foot -> knee)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        hip_mid = 0.5 * (pos[:, _LHIP] + pos[:, _RHIP])
        spine = _unit(pos[:, _NECK] - hip_mid)
        shanks = _unit(pos[:, [_LKNEE, _RKNEE]] - pos[:, [_LFOOT, _RFOOT]])
        seen = (~np.isnan(shanks[..., 0])).sum(axis=1)[:, None]
        shank = np.where(seen > 0, np.nansum(shanks, axis=1) / np.maximum(seen, 1), 0.0)
        return _unit(spine + shank)


def standing_straight(pos: np.ndarray) -> np.ndarray:
    """Per frame, whether spine, thighs and shanks are within ``STRAIGHT_DEG`` of one line
    (every seen thigh and shank; NaN = lost; a frame with no seen leg is not straight)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        hip_mid = 0.5 * (pos[:, _LHIP] + pos[:, _RHIP])
        spine = _unit(pos[:, _NECK] - hip_mid)
        bones = np.stack([_unit(pos[:, a] - pos[:, b]) for a, b in (
            (_LHIP, _LKNEE), (_RHIP, _RKNEE), (_LKNEE, _LFOOT), (_RKNEE, _RFOOT))], axis=1)
        cos = np.einsum("nbi,ni->nb", bones, spine)
        seen = np.isfinite(cos)
        bent = seen & ~(cos >= np.cos(np.radians(STRAIGHT_DEG)))
        return seen.any(axis=1) & ~bent.any(axis=1) & np.isfinite(spine).all(axis=1)


def _within(up: np.ndarray) -> bool:
    return bool(np.degrees(np.arccos(np.clip(up @ _Y, -1.0, 1.0))) <= MAX_TILT_DEG)


def estimate_up(batch: FrameBatch) -> tuple[np.ndarray, str]:
    """Gravity's direction (unit, sensor coordinates) and how it was found: ``"floor"``,
    ``"body"`` or ``"camera"`` (see the module docstring)."""
    seen = batch.select(batch.tracked)
    if len(seen) < MIN_FRAMES:
        return _Y.copy(), "camera"
    pos = np.where((seen.conf > 0)[:, :, None], seen.pos, np.nan)
    feet = pos[:, [_LFOOT, _RFOOT]].reshape(-1, 3)
    feet = feet[np.isfinite(feet).all(axis=1)]
    if len(feet) >= 2 * MIN_FRAMES:
        centred = feet - feet.mean(axis=0)
        _, sv, vt = np.linalg.svd(centred, full_matrices=False)
        spread = sv / np.sqrt(len(feet))
        if spread[1] >= FLOOR_SPREAD:
            normal = vt[2]
            head = np.nanmedian(pos[:, _HEAD] - pos[:, TORSO], axis=0)
            if np.isfinite(head).all() and normal @ head < 0:
                normal = -normal
            if _within(normal):
                return normal, "floor"
    ups = body_up(pos)
    ups = ups[np.isfinite(ups).all(axis=1) & standing_straight(pos)]
    if len(ups) >= MIN_FRAMES:
        up = _unit(np.median(ups, axis=0))
        if _within(up):
            return up, "body"
    return _Y.copy(), "camera"


def levelling_rotation(up: np.ndarray) -> np.ndarray:
    """The smallest rotation (3x3) that takes ``up`` onto the camera's y."""
    up = _unit(np.asarray(up, dtype=np.float64))
    axis = np.cross(up, _Y)
    s, c = np.linalg.norm(axis), float(up @ _Y)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = axis / s
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * kx + (1 - c) * (kx @ kx)


def rotate(batch: FrameBatch, rotation: np.ndarray) -> FrameBatch:
    """The batch seen from a sensor turned by ``rotation``: positions ``R p``, orientations
    ``R Q`` (quaternion product; missing orientations stay missing)."""
    from scipy.spatial.transform import Rotation

    pos = batch.pos @ rotation.T
    orient = batch.orient.copy()
    have = np.isfinite(orient).all(axis=2)
    if have.any():
        turned = Rotation.from_matrix(rotation) * Rotation.from_quat(orient[have])
        orient[have] = turned.as_quat()
    return FrameBatch(t=batch.t, user=batch.user, pos=pos, orient=orient, conf=batch.conf,
                      labels=batch.labels)


def level(batch: FrameBatch, up: np.ndarray | None = None) -> FrameBatch:
    """The batch rotated so that ``up`` (default: :func:`estimate_up` of the batch) is y."""
    if up is None:
        up, _ = estimate_up(batch)
    return rotate(batch, levelling_rotation(up))


__all__ = ["body_up", "estimate_up", "level", "levelling_rotation", "rotate",
           "standing_straight"]
