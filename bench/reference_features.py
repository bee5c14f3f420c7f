"""The batch ``body`` features as poseapp computed them before issue 14's rewrite (numpy on
(n, joints, 3) arrays with einsum dot products, every column, 1,024-frame blocks): kept for
bench/live_latency.py, which times it side by side with today's code and checks that both
give the same values bit for bit. Not used by poseapp itself."""

from __future__ import annotations

import numpy as np

from poseapp.learning.features import (
    _BONE_RANGE,
    _BONES,
    _LEFT_ARM,
    _LIMB_END,
    _LIMB_START,
    _RAISED_ARM,
    _RIGHT_ARM,
    _THIGHS,
    LIMBS,
    _head_turn,
    feature_names,
)
from poseapp.skeleton import JOINT_INDEX as _J
from poseapp.skeleton import TORSO, FrameBatch

_HEAD, _NECK = _J["head"], _J["neck"]
_LSH, _RSH, _LHIP, _RHIP = _J["left_shoulder"], _J["right_shoulder"], _J["left_hip"], _J["right_hip"]
_LHAND, _RHAND = _J["left_hand"], _J["right_hand"]
_UP = np.array([0.0, 1.0, 0.0])
_TIE = 1e-3
_CHUNK = 1024
_NAMES = {"body": feature_names("body")}


def body_features(batch: FrameBatch) -> np.ndarray:
    """The whole ``body`` matrix (n, 31) float32, the previous way."""
    pos, orient, conf = batch.pos, batch.orient, batch.conf
    n = len(pos)
    out = np.empty((n, len(_NAMES["body"])), dtype=np.float32)
    for i in range(0, n, _CHUNK):
        out[i : i + _CHUNK] = _body_block(pos[i : i + _CHUNK], orient[i : i + _CHUNK],
                                          conf[i : i + _CHUNK])
    return out


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.sqrt(np.einsum("...i,...i->...", v, v))[..., None]


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


def _lost_joints(pos: np.ndarray, conf: np.ndarray) -> np.ndarray:
    """(n, 15) mask of joints to treat as missing. Tracking lost (torso confidence 0): all.
    Otherwise a joint of confidence 0 is kept when it hangs plausibly off a kept parent:
    NITE and the Kinect SDK go on inferring joints they cannot see (CAD-60's couch
    recordings have both knees at confidence 0, with horizontal thighs, in 908 of 1681
    frames), and dropping them left a tree to learn sitting from the teacher's arms."""
    unsure = conf <= 0.0
    lost = np.zeros_like(unsure)
    lost[:] = unsure[:, TORSO : TORSO + 1]
    if not (unsure & ~lost).any():
        return lost
    with np.errstate(invalid="ignore"):
        spine = pos[:, _NECK] - 0.5 * (pos[:, _LHIP] + pos[:, _RHIP])
        scale = np.sqrt(_dot(spine, spine))
        scale = np.where((scale > 0.2) & (scale < 1.0), scale, np.nan)
        for joint, parent in _BONES:
            bone = pos[:, joint] - pos[:, parent]
            length = np.sqrt(_dot(bone, bone)) / scale
            plausible = (length >= _BONE_RANGE[0]) & (length <= _BONE_RANGE[1])
            lost[:, joint] |= unsure[:, joint] & (lost[:, parent] | ~plausible)
    return lost


def _quat_mul_conj(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a * conj(b) for quaternions (x, y, z, w) on the last axis."""
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = -b[..., 0], -b[..., 1], -b[..., 2], b[..., 3]
    return np.stack((aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz), axis=-1)


def _body_block(pos: np.ndarray, orient: np.ndarray, conf: np.ndarray) -> np.ndarray:
    n = pos.shape[0]
    d = len(_NAMES["body"])
    out = np.empty((n, d), dtype=np.float32)
    with np.errstate(invalid="ignore", divide="ignore"):
        lost = _lost_joints(pos, conf)
        p = np.where(lost[:, :, None], np.nan, pos)
        torso = p[:, TORSO]
        hip_mid = 0.5 * (p[:, _LHIP] + p[:, _RHIP])
        # Gravity: the camera's y (a level sensor, or frames levelled by
        # poseapp.learning.placement); the body's own up (body_up) cannot tell a tilted
        # sensor from a person reclined on a couch (measured on CAD-60).
        up = np.broadcast_to(_UP, p[:, TORSO].shape)

        # Body frame: right (shoulders + hips, orthogonal to up), up, forward = right x up.
        lateral = (p[:, _RSH] - p[:, _LSH]) + (p[:, _RHIP] - p[:, _LHIP])
        right = _unit(lateral - _dot(lateral, up)[:, None] * up)
        fwd = np.cross(right, up)
        frame = np.stack((right, up, fwd), axis=1)  # (n, 3 axes, 3)
        spine = p[:, _NECK] - hip_mid
        scale = np.sqrt(_dot(spine, spine))

        # Shoulders against hips (the chest following the head or a pointing arm).
        sh = p[:, _RSH] - p[:, _LSH]
        hp = p[:, _RHIP] - p[:, _LHIP]
        twist = np.degrees(np.arctan2(_dot(np.cross(hp, sh), up), _dot(hp, sh)))
        # Arms by role: the raised arm (higher hand along up) and the lower arm.
        hand_l = _dot(p[:, _LHAND] - p[:, _LSH], up) / scale
        hand_r = _dot(p[:, _RHAND] - p[:, _RSH], up) / scale
        # (a tie within _TIE keeps the right arm as the raised one, so that rounding in
        # the estimated up axis never swaps the roles of two hands held at the same height)
        left_raised = (hand_l > hand_r + _TIE) | (np.isnan(hand_r) & ~np.isnan(hand_l))
        swap = left_raised[:, None, None]
        pv = p.copy()
        pv[:, _LEFT_ARM] = np.where(swap, p[:, _RIGHT_ARM], p[:, _LEFT_ARM])
        pv[:, _RIGHT_ARM] = np.where(swap, p[:, _LEFT_ARM], p[:, _RIGHT_ARM])
        p = pv

        limb = _unit(p[:, _LIMB_END] - p[:, _LIMB_START])
        limb_b = np.einsum("nlj,naj->nla", limb, frame)  # (n, limbs, right/up/forward)

        # Torso yaw against the line of sight: where the sensor is, seen from the body.
        to_sensor = -torso
        s_r, s_f = _dot(to_sensor, right), _dot(to_sensor, fwd)
        torso_yaw = np.degrees(np.arctan2(s_r, s_f))

        # Head yaw relative to the torso from the orientations: the rotation taking the
        # torso's orientation to the head's, its angle about the body's up axis. Relative,
        # so it is the same in any convention that differs by a world rotation (Kinect SDK
        # axes, a 180-degree facing yaw); mirrored conventions are fixed on input
        # (poseapp.conventions). Sign-free: q and -q give the same value.
        # (an unsure joint's position may be inferred; its orientation is not used)
        unsure = conf[:, [TORSO, _HEAD]] <= 0.0
        q = np.where(unsure[:, :, None], np.nan, orient[:, [TORSO, _HEAD]])
        rel = _quat_mul_conj(q[:, 1], q[:, 0])
        sign = np.where(rel[:, 3] < 0, -1.0, 1.0)
        # (a turn to the person's left is a negative rotation about up: R_y(-yaw))
        head_rel = _head_turn(-2.0 * np.arctan2(sign * _dot(rel[:, :3], up), np.abs(rel[:, 3])))

        pitch = np.degrees(np.arctan2(_dot(spine, fwd), _dot(spine, up)))
        raised_hand = np.fmax(hand_l, hand_r)
        arm_r, arm_u, arm_f = limb_b[:, _RAISED_ARM].T
        arm_yaw = np.degrees(np.arctan2(-arm_r, arm_f))
        arm_elevation = np.degrees(np.arcsin(np.clip(arm_u, -1.0, 1.0)))
        reach_vec = p[:, _RHAND] - p[:, _RSH]  # the raised arm's slots
        arm_reach = np.sqrt(_dot(reach_vec, reach_vec)) / scale
        # The more horizontal thigh: 0 hanging straight down, 1 horizontal (either leg can
        # be the one a sensor loses when seated; one horizontal thigh is sitting).
        thigh_h = np.fmax(*np.sqrt(np.clip(1.0 - limb_b[:, _THIGHS, 1] ** 2, 0.0, 1.0)).T)
        # Knees ahead of the hips: each seen thigh's component along the hips' forward (the
        # thighs hang from the pelvis, so a chest turned on a chair does not change it).
        hips_r = _unit(hp - _dot(hp, up)[:, None] * up)
        hips_f = np.cross(hips_r, up)
        thighs_f = np.maximum(_dot(limb[:, _THIGHS], hips_f[:, None, :]), 0.0)  # NaN stays
        seen = np.isfinite(thighs_f)
        thighs_fwd = np.where(seen, thighs_f, 0.0).sum(axis=1) / seen.sum(axis=1)

        col = 0
        for v in (torso_yaw, twist, head_rel, pitch, raised_hand, arm_yaw, arm_elevation, arm_reach,
                  thigh_h, thighs_fwd):
            out[:, col] = v
            col += 1
        k = len(LIMBS)
        out[:, col : col + 3 * k] = limb_b.reshape(n, 3 * k)
    return out
