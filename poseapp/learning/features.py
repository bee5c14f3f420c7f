"""Feature sets: skeleton frames -> fixed-length float32 vectors for the decision tree.

``all``
    The thesis's 120 attributes (its models M1/M3): per joint, in the skeleton's joint
    order, ``pos_x, pos_y, pos_z, orient_x, orient_y, orient_z, orient_w, conf``.
``orientation``
    Orientation and confidence only (the thesis's M2/M4): 15 x 5 = 75 values.
``body``
    Ours: body-relative geometry that does not change when the person walks around the
    area or when somebody taller teaches. Lost joints (confidence 0) give NaN (missing),
    which the tree routes like Weka's missing values.

The body frame
    Origin at the torso joint. ``right`` is the person's own right (from the left
    shoulder/hip to the right shoulder/hip, made horizontal), ``up`` is the camera's y,
    ``forward`` = right x up (where the chest points). Lengths are divided by the body's
    size, the distance from the neck to the middle of the hips, so children and adults
    give the same numbers.

The sight frame and "turned"
    TURNED LEFT/RIGHT/FORWARD is relative to the robot. A person standing off to the side
    who faces the robot is turned *forward* even though their chest is not parallel to the
    camera's z axis. So yaws are measured against the line of sight from the sensor to the
    person (the sight frame is the camera frame rotated about the up axis until that line
    is its z axis), never against the camera's z axis. 0 degrees = facing the sensor,
    positive = turned towards the person's own left, in degrees in (-180, 180].

Arms by role
    The arm whose hand is higher in a frame is the ``raised`` arm (the pointing one), the
    other the ``lower`` arm: ``raised_hand_height_rel_shoulder``, ``raised_arm_dir_right``,
    ``raised_arm_yaw_rel_torso``... So a trainer pointing with the right hand teaches a tree
    that also reads left-handed people, and pointing across the body. Legs keep their sides.

What ``body`` holds (measured, see bench/thesis_experiment.py): 15 named angles and ratios
(yaws, pitch, hip and knee angles, hand heights, the raised arm's yaw, elevation and reach,
hip height, and the torso's height in metres above or below the sensor, which a robot
carries at a fixed height: with the feet out of view it still tells sitting from standing) and
the unit directions of 10 limbs in the body frame. Orientations enter through
the torso's and head's yaws (from the quaternions, so q and -q give the same value). We also
tried torso-relative joint positions, sign-free joint quaternions and confidences: with one
trainer and other people testing they lowered the 18-pose accuracy from 85-87 % to 70-77 %
(the tree latches on to the trainer's personal details, e.g. which limb the sensor sees
worse when turned), so they are left out; lost joints still give NaN.
"""

from __future__ import annotations

import math

import numpy as np

from poseapp.skeleton import (
    JOINT_INDEX,
    JOINTS,
    N_JOINTS,
    TORSO,
    Frame,
    FrameBatch,
    no_orientations,
)

FEATURE_SETS: tuple[str, ...] = ("all", "orientation", "body")
_NO_ORIENT = no_orientations(1)[0]

_J = JOINT_INDEX
_HEAD, _NECK = _J["head"], _J["neck"]
_LSH, _RSH, _LHIP, _RHIP = _J["left_shoulder"], _J["right_shoulder"], _J["left_hip"], _J["right_hip"]
_LHAND, _RHAND = _J["left_hand"], _J["right_hand"]
_LKNEE, _RKNEE, _LFOOT, _RFOOT = _J["left_knee"], _J["right_knee"], _J["left_foot"], _J["right_foot"]

#: Arm joints are named by what the arm does, not by its side: per frame the arm whose hand
#: is higher is the "raised" arm (the pointing one), the other the "lower" arm. A trainer who
#: points with the right hand then teaches a tree that also reads left-handed pointers.
ARM_ROLES = ("raised", "lower")
_ARM_PARTS = ("shoulder", "elbow", "hand")
_LEFT_ARM = np.array([_J[f"left_{x}"] for x in _ARM_PARTS])
_RIGHT_ARM = np.array([_J[f"right_{x}"] for x in _ARM_PARTS])

# Virtual skeleton (the 15 joints with the arms renamed): the left arm slots hold the lower
# arm, the right arm slots the raised arm.
_VIRTUAL_NAMES = tuple(
    j.replace("left_", "lower_") if j.split("_", 1)[-1] in _ARM_PARTS and j.startswith("left_")
    else j.replace("right_", "raised_") if j.split("_", 1)[-1] in _ARM_PARTS
    and j.startswith("right_") else j
    for j in JOINTS
)
_V = {name: i for i, name in enumerate(_VIRTUAL_NAMES)}

#: Limbs whose unit direction (start -> end) is a feature, in the body frame.
LIMBS: tuple[tuple[str, str, str], ...] = (
    ("raised_upper_arm", "raised_shoulder", "raised_elbow"),
    ("raised_forearm", "raised_elbow", "raised_hand"),
    ("raised_arm", "raised_shoulder", "raised_hand"),
    ("lower_upper_arm", "lower_shoulder", "lower_elbow"),
    ("lower_forearm", "lower_elbow", "lower_hand"),
    ("lower_arm", "lower_shoulder", "lower_hand"),
    ("left_thigh", "left_hip", "left_knee"),
    ("left_shin", "left_knee", "left_foot"),
    ("right_thigh", "right_hip", "right_knee"),
    ("right_shin", "right_knee", "right_foot"),
)
_LIMB_START = np.array([_V[s] for _, s, _ in LIMBS])
_LIMB_END = np.array([_V[e] for _, _, e in LIMBS])

_LIMB_NAMES = [limb for limb, _, _ in LIMBS]
_THIGHS = [_LIMB_NAMES.index("left_thigh"), _LIMB_NAMES.index("right_thigh")]
_SHINS = [_LIMB_NAMES.index("left_shin"), _LIMB_NAMES.index("right_shin")]
_RAISED_ARM = _LIMB_NAMES.index("raised_arm")
_AXES = ("right", "up", "forward")

_SCALARS: tuple[str, ...] = (
    "torso_yaw",
    "torso_orient_yaw",
    "head_yaw",
    "head_yaw_rel_torso",
    "torso_pitch",
    "left_hip_angle",
    "right_hip_angle",
    "left_knee_angle",
    "right_knee_angle",
    "raised_hand_height_rel_shoulder",
    "lower_hand_height_rel_shoulder",
    "raised_arm_yaw_rel_torso",
    "raised_arm_elevation",
    "raised_arm_reach",
    "hip_height_above_feet",
    "torso_height",
)


def _names_all() -> list[str]:
    names = []
    for j in JOINTS:
        names += [f"{j}_pos_{a}" for a in "xyz"]
        names += [f"{j}_orient_{a}" for a in "xyzw"]
        names.append(f"{j}_conf")
    return names


def _names_orientation() -> list[str]:
    names = []
    for j in JOINTS:
        names += [f"{j}_orient_{a}" for a in "xyzw"]
        names.append(f"{j}_conf")
    return names


def _names_body() -> list[str]:
    names = list(_SCALARS)
    names += [f"{limb}_dir_{a}" for limb, _, _ in LIMBS for a in _AXES]
    return names


_NAMES: dict[str, tuple[str, ...]] = {
    "all": tuple(_names_all()),
    "orientation": tuple(_names_orientation()),
    "body": tuple(_names_body()),
}

#: ``body`` features computed from joint orientations although their names do not say "orient".
_ORIENTATION_DERIVED = frozenset({"head_yaw", "head_yaw_rel_torso"})


def needs_orientations(names: list[str] | tuple[str, ...]) -> bool:
    """Whether any of these feature columns is computed from joint orientations (a model
    splitting on one cannot read a position-only stream)."""
    return any("orient" in name or name in _ORIENTATION_DERIVED for name in names)


def feature_names(name: str) -> list[str]:
    """Column names of a feature set (Weka-style, e.g. ``right_knee_orient_z``)."""
    return list(_NAMES[check_feature_set(name)])


def check_feature_set(name: str) -> str:
    if name not in _NAMES:
        raise ValueError(f"unknown feature set {name!r}: choose one of {', '.join(FEATURE_SETS)}")
    return name


def compute_features(name: str, batch: FrameBatch) -> np.ndarray:
    """Feature matrix ``(n, d)`` float32 of a batch, columns as :func:`feature_names`."""
    check_feature_set(name)
    return _compute(name, batch.pos, batch.orient, batch.conf)


def compute_frame_features(name: str, frame: Frame) -> np.ndarray:
    """Feature vector ``(d,)`` of one frame (the live path: a few tens of microseconds)."""
    check_feature_set(name)
    orient = _NO_ORIENT if frame.orient is None else frame.orient
    if name == "body":
        return _body_frame(frame.pos, orient, frame.conf)
    return _compute(name, frame.pos[None], orient[None], frame.conf[None])[0]


def _compute(name: str, pos: np.ndarray, orient: np.ndarray, conf: np.ndarray) -> np.ndarray:
    if name == "all":
        n = pos.shape[0]
        out = np.empty((n, N_JOINTS, 8), dtype=np.float32)
        out[:, :, 0:3] = pos
        out[:, :, 3:7] = orient
        out[:, :, 7] = conf
        return out.reshape(n, N_JOINTS * 8)
    if name == "orientation":
        n = pos.shape[0]
        out = np.empty((n, N_JOINTS, 5), dtype=np.float32)
        out[:, :, 0:4] = orient
        out[:, :, 4] = conf
        return out.reshape(n, N_JOINTS * 5)
    return _body(pos, orient, conf)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.sqrt(np.einsum("...i,...i->...", v, v))[..., None]


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle in degrees between vectors a and b (last axis)."""
    cos = np.einsum("...i,...i->...", _unit(a), _unit(b))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


_CHUNK = 1024  # frames per block: keeps the temporaries in cache (2-3x faster than one block)


def _body(pos: np.ndarray, orient: np.ndarray, conf: np.ndarray) -> np.ndarray:
    n = pos.shape[0]
    if n <= _CHUNK:
        return _body_block(pos, orient, conf)
    out = np.empty((n, len(_NAMES["body"])), dtype=np.float32)
    for i in range(0, n, _CHUNK):
        out[i : i + _CHUNK] = _body_block(pos[i : i + _CHUNK], orient[i : i + _CHUNK],
                                          conf[i : i + _CHUNK])
    return out


def _body_block(pos: np.ndarray, orient: np.ndarray, conf: np.ndarray) -> np.ndarray:
    n = pos.shape[0]
    d = len(_NAMES["body"])
    out = np.empty((n, d), dtype=np.float32)
    with np.errstate(invalid="ignore", divide="ignore"):
        lost = conf <= 0.0
        p = np.where(lost[:, :, None], np.nan, pos)
        torso = p[:, TORSO]
        hip_mid = 0.5 * (p[:, _LHIP] + p[:, _RHIP])

        # Sight frame: rotation about y that brings the sensor->person line onto +z.
        phi = np.arctan2(torso[:, 0], torso[:, 2])
        cos_phi, sin_phi = np.cos(phi), np.sin(phi)

        # Body frame (right, up, forward) from shoulders and hips, made horizontal.
        lateral = (p[:, _RSH] - p[:, _LSH]) + (p[:, _RHIP] - p[:, _LHIP])
        norm = np.hypot(lateral[:, 0], lateral[:, 2])
        rx, rz = lateral[:, 0] / norm, lateral[:, 2] / norm
        # right=(rx,0,rz), up=(0,1,0), forward = right x up = (-rz, 0, rx)
        spine = p[:, _NECK] - hip_mid
        scale = np.sqrt(np.einsum("ij,ij->i", spine, spine))

        # Arms by role: the raised arm (higher hand) and the lower arm.
        hand_l = (p[:, _LHAND, 1] - p[:, _LSH, 1]) / scale
        hand_r = (p[:, _RHAND, 1] - p[:, _RSH, 1]) / scale
        left_raised = (hand_l > hand_r) | (np.isnan(hand_r) & ~np.isnan(hand_l))
        swap = left_raised[:, None, None]
        pv = p.copy()
        pv[:, _LEFT_ARM] = np.where(swap, p[:, _RIGHT_ARM], p[:, _LEFT_ARM])
        pv[:, _RIGHT_ARM] = np.where(swap, p[:, _LEFT_ARM], p[:, _RIGHT_ARM])
        p = pv

        limb = _unit(p[:, _LIMB_END] - p[:, _LIMB_START])
        limb_right = limb[..., 0] * rx[:, None] + limb[..., 2] * rz[:, None]
        limb_up = limb[..., 1]
        limb_fwd = limb[..., 2] * rx[:, None] - limb[..., 0] * rz[:, None]

        # Torso yaw from positions, in the sight frame: forward_s = R_y(-phi) forward.
        fx, fz = -rz, rx
        fxs = cos_phi * fx - sin_phi * fz
        fzs = sin_phi * fx + cos_phi * fz
        torso_yaw = np.degrees(np.arctan2(fxs, -fzs))

        # Torso and head orientations in the sight frame: q_s = q_y(-phi) * q.
        q = orient[:, [TORSO, _HEAD]]
        q = np.where(lost[:, [TORSO, _HEAD], None], np.nan, q)
        c = np.cos(-phi / 2)[:, None]
        s = np.sin(-phi / 2)[:, None]
        x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
        sight = np.empty((n, 2, 4))
        sight[..., 0], sight[..., 1] = c * x + s * z, c * y + s * w
        sight[..., 2], sight[..., 3] = c * z - s * x, c * w - s * y

        # Yaw of a joint's forward axis (-local z) in the sight frame.
        def q_yaw(qj: np.ndarray) -> np.ndarray:
            x, y, z, w = qj[:, 0], qj[:, 1], qj[:, 2], qj[:, 3]
            fwd_x = -2.0 * (x * z + w * y)
            fwd_z = -(1.0 - 2.0 * (x * x + y * y))
            return np.degrees(np.arctan2(fwd_x, -fwd_z))

        torso_q_yaw = q_yaw(sight[:, 0])
        head_yaw = q_yaw(sight[:, 1])
        head_rel = (head_yaw - torso_q_yaw + 180.0) % 360.0 - 180.0

        pitch = np.degrees(np.arctan2(spine[:, 2] * rx - spine[:, 0] * rz, spine[:, 1]))
        # hip angle: spine vs thigh; knee angle: thigh (knee->hip) vs shin (knee->foot)
        thigh = limb[:, _THIGHS]
        shin = limb[:, _SHINS]
        hip_l, hip_r, knee_l, knee_r = _angle(
            np.stack((spine, spine, -thigh[:, 0], -thigh[:, 1]), axis=1),
            np.stack((thigh[:, 0], thigh[:, 1], shin[:, 0], shin[:, 1]), axis=1),
        ).T
        raised_hand, lower_hand = np.fmax(hand_l, hand_r), np.fmin(hand_l, hand_r)
        arm_r, arm_u, arm_f = (limb_right[:, _RAISED_ARM], limb_up[:, _RAISED_ARM],
                               limb_fwd[:, _RAISED_ARM])
        arm_yaw = np.degrees(np.arctan2(-arm_r, arm_f))
        arm_elevation = np.degrees(np.arcsin(np.clip(arm_u, -1.0, 1.0)))
        reach_vec = p[:, _RHAND] - p[:, _RSH]  # the raised arm's slots
        arm_reach = np.sqrt(np.einsum("ij,ij->i", reach_vec, reach_vec)) / scale
        feet_y = np.fmin(p[:, _LFOOT, 1], p[:, _RFOOT, 1])
        hip_height = (hip_mid[:, 1] - feet_y) / scale

        col = 0
        for v in (torso_yaw, torso_q_yaw, head_yaw, head_rel, pitch, hip_l, hip_r,
                  knee_l, knee_r, raised_hand, lower_hand, arm_yaw, arm_elevation, arm_reach,
                  hip_height, torso[:, 1]):
            out[:, col] = v
            col += 1
        k = len(LIMBS)
        block = out[:, col : col + 3 * k].reshape(n, k, 3)
        block[..., 0], block[..., 1], block[..., 2] = limb_right, limb_up, limb_fwd
    return out


_NAN = float("nan")
_DEG = 180.0 / math.pi
_LIMB_PAIRS = tuple(zip(_LIMB_START.tolist(), _LIMB_END.tolist(), strict=True))
_L_ARM, _R_ARM = _LEFT_ARM.tolist(), _RIGHT_ARM.tolist()


def _div(a: float, b: float) -> float:
    return a / b if b else _NAN


def _fmax(a: float, b: float) -> float:
    return b if a != a else (a if b != b else max(a, b))


def _fmin(a: float, b: float) -> float:
    return b if a != a else (a if b != b else min(a, b))


def _acos_deg(c: float) -> float:
    return math.acos(min(max(c, -1.0), 1.0)) * _DEG if c == c else _NAN


def _body_frame(pos: np.ndarray, orient: np.ndarray, conf: np.ndarray) -> np.ndarray:
    """``_body`` for one frame in plain Python floats (numpy's per-call cost dominates there)."""
    nan3 = (_NAN, _NAN, _NAN)
    cf = conf.tolist()
    p = [xyz if c > 0.0 else nan3 for xyz, c in zip(pos.tolist(), cf, strict=True)]
    tx, ty, tz = p[TORSO]
    lh, rh = p[_LHIP], p[_RHIP]
    hmx, hmy, hmz = 0.5 * (lh[0] + rh[0]), 0.5 * (lh[1] + rh[1]), 0.5 * (lh[2] + rh[2])
    phi = math.atan2(tx, tz) if tx == tx and tz == tz else _NAN
    cos_phi, sin_phi = math.cos(phi), math.sin(phi)
    ls, rs = p[_LSH], p[_RSH]
    lat_x = (rs[0] - ls[0]) + (rh[0] - lh[0])
    lat_z = (rs[2] - ls[2]) + (rh[2] - lh[2])
    norm = math.hypot(lat_x, lat_z)
    rx, rz = _div(lat_x, norm), _div(lat_z, norm)
    nk = p[_NECK]
    sx, sy, sz = nk[0] - hmx, nk[1] - hmy, nk[2] - hmz
    scale = math.sqrt(sx * sx + sy * sy + sz * sz) if sx == sx else _NAN
    hand_l = _div(p[_LHAND][1] - ls[1], scale)
    hand_r = _div(p[_RHAND][1] - rs[1], scale)
    if hand_l > hand_r or (hand_r != hand_r and hand_l == hand_l):
        p = list(p)
        for a, b in zip(_L_ARM, _R_ARM, strict=True):
            p[a], p[b] = p[b], p[a]
    limbs = []
    for a, b in _LIMB_PAIRS:
        pa, pb = p[a], p[b]
        dx, dy, dz = pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]
        length = math.sqrt(dx * dx + dy * dy + dz * dz) if dx == dx else _NAN
        dx, dy, dz = _div(dx, length), _div(dy, length), _div(dz, length)
        limbs.append((dx, dy, dz))
    fx, fz = -rz, rx
    fxs = cos_phi * fx - sin_phi * fz
    fzs = sin_phi * fx + cos_phi * fz
    torso_yaw = math.atan2(fxs, -fzs) * _DEG if fxs == fxs and fzs == fzs else _NAN
    c, s = math.cos(-phi / 2), math.sin(-phi / 2)
    oq = orient.tolist()

    def q_yaw(joint: int) -> float:
        if cf[joint] <= 0.0:
            return _NAN
        x, y, z, w = oq[joint]
        x, y, z, w = c * x + s * z, c * y + s * w, c * z - s * x, c * w - s * y
        fwd_x = -2.0 * (x * z + w * y)
        fwd_z = -(1.0 - 2.0 * (x * x + y * y))
        return math.atan2(fwd_x, -fwd_z) * _DEG if fwd_x == fwd_x and fwd_z == fwd_z else _NAN

    torso_q_yaw, head_yaw = q_yaw(TORSO), q_yaw(_HEAD)
    head_rel = (head_yaw - torso_q_yaw + 180.0) % 360.0 - 180.0
    pitch = math.atan2(sz * rx - sx * rz, sy) * _DEG if sy == sy and rx == rx else _NAN
    sl = math.sqrt(sx * sx + sy * sy + sz * sz) if sx == sx else _NAN
    su = (_div(sx, sl), _div(sy, sl), _div(sz, sl))

    def angle(a: tuple, b: tuple) -> float:
        return _acos_deg(a[0] * b[0] + a[1] * b[1] + a[2] * b[2])

    thigh_l, shin_l = limbs[_THIGHS[0]], limbs[_SHINS[0]]
    thigh_r, shin_r = limbs[_THIGHS[1]], limbs[_SHINS[1]]
    neg = lambda v: (-v[0], -v[1], -v[2])  # noqa: E731
    hip_l, hip_r = angle(su, thigh_l), angle(su, thigh_r)
    knee_l, knee_r = angle(neg(thigh_l), shin_l), angle(neg(thigh_r), shin_r)
    ax, ay, az = limbs[_RAISED_ARM]
    arm_r, arm_f = ax * rx + az * rz, az * rx - ax * rz
    arm_yaw = math.atan2(-arm_r, arm_f) * _DEG if arm_r == arm_r and arm_f == arm_f else _NAN
    arm_elevation = math.asin(min(max(ay, -1.0), 1.0)) * _DEG if ay == ay else _NAN
    hand, sh = p[_RHAND], p[_RSH]
    vx, vy, vz = hand[0] - sh[0], hand[1] - sh[1], hand[2] - sh[2]
    arm_reach = _div(math.sqrt(vx * vx + vy * vy + vz * vz), scale) if vx == vx else _NAN
    feet_y = _fmin(p[_LFOOT][1], p[_RFOOT][1])
    hip_height = _div(hmy - feet_y, scale)
    values = [torso_yaw, torso_q_yaw, head_yaw, head_rel, pitch, hip_l, hip_r, knee_l, knee_r,
              _fmax(hand_l, hand_r), _fmin(hand_l, hand_r), arm_yaw, arm_elevation, arm_reach,
              hip_height, ty]
    for lx, ly, lz in limbs:
        values += (lx * rx + lz * rz, ly, lz * rx - lx * rz)
    return np.array(values, dtype=np.float32)
