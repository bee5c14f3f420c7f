"""Feature sets: skeleton frames -> fixed-length float32 vectors for the decision tree.

``all``
    The thesis's 120 attributes (its models M1/M3): per joint, in the skeleton's joint
    order, ``pos_x, pos_y, pos_z, orient_x, orient_y, orient_z, orient_w, conf``.
``orientation``
    Orientation and confidence only (the thesis's M2/M4): 15 x 5 = 75 values.
``body`` (the default)
    Ours: placement-free geometry, computed from joint positions only except one feature
    (``head_turn``). What each feature assumes is listed below; nothing depends
    on the sensor's height, distance or sideways offset, on the person's size or place, or
    on the orientation convention, and a position-only source gives the same values but
    that one NaN (missing, which the tree routes like Weka's missing values).

Lost and unsure joints
    Tracking lost (torso confidence 0): every feature is NaN. A joint of confidence 0 in a
    tracked frame is used when it hangs plausibly off its parent (bone length 0.15-1.6
    spine lengths), since NITE and the Kinect SDK go on inferring joints they cannot see;
    a joint at the sensor's origin or metres away is missing, and so are the bones from it.

The body frame
    ``up`` is the camera's y: gravity for a level sensor (or frames levelled first by
    ``poseapp.learning.placement``). ``right`` is the person's own right (from the left
    shoulder/hip to the right shoulder/hip, made horizontal) and ``forward = right x up``
    (where the chest points). Limb directions are unit vectors in (right, up, forward).
    Lengths are divided by the body's size (neck to mid-hips), so children and adults give
    the same numbers. We tried the body's own up (spine plus shanks): it cannot tell a tilted
    sensor from a person reclined on a couch (CAD-60 "relaxing on couch": spine, thighs and
    shanks in one line 50 degrees from vertical), so gravity comes from the sensor.

Yaws and the line of sight
    TURNED LEFT/RIGHT/FORWARD is relative to the robot: a person off to the side who faces
    the sensor is turned *forward*. ``torso_yaw`` is the angle, about up, from the body's
    forward (square to the shoulder and hip lines) to the direction of the sensor as seen
    from the torso: 0 = facing the sensor, positive = turned towards the person's own left,
    degrees in (-180, 180]; the wrap is at facing away, a pose no tracker follows. (The
    shoulders alone read the simulator's turns a little better, 98.5 % against 98.1 % mean
    over 8 trainers for 18 poses, but follow the head: a demo teacher seated looking left
    with the chest turned 15 degrees taught a tree that sent other seated lookers to
    TURNED, 73 % of the demo's frames against 100 %.) Other angles: ``shoulder_twist`` (shoulder line
    against hip line, about up), ``torso_pitch`` (spine against up in the sagittal plane,
    + = leaning forward), ``raised_arm_yaw_rel_torso`` (the raised arm against forward) and
    ``raised_arm_elevation`` (against the horizontal) all lie well inside (-180, 180).

Orientation: one feature, convention-free
    ``head_turn`` is the angle about up of the rotation that takes the torso's orientation
    to the head's (q_head * conj(q_torso)), + = looking to the person's left, read as
    ``sin(90 * clip(yaw / 45, -1, 1))`` degrees: it saturates at +-1 from a 45-degree turn (a
    head turns less than 90 degrees: no wrap). Why: a tree puts its threshold half-way
    between the teacher's forward and looking values, so a teacher who looks 80 degrees
    aside (plain sine 0.98) put it near 37 degrees and missed people who look 35-40 degrees;
    saturated, the teacher's looking frames all read about 1 and the threshold falls near
    20-25 degrees however far the teacher looks (18 poses, 3 trainers: 98.9 % mean, worst
    98.5 %, were 97.7 % / 96.1 % with the plain sine; 97.0 % / 92.8 % in degrees before
    that). Assumes a look aside is a turn of 35 degrees or more and a forward head stays
    within about 15.
    A relative rotation is the same in every convention that differs from NITE's by a
    rotation of the world or of the joints' local frames (Kinect SDK axes, a convention in
    which facing the sensor reads 180 degrees of yaw), and q / -q give the same value. A
    mirrored convention flips its sign: ``poseapp.learning.conventions`` detects and fixes
    that when a source starts. NaN without orientations: LOOKING_LEFT/RIGHT (the head turning
    on a still body) then cannot be told from LOOKING_FORWARD by any of the 15 joints'
    positions (bench/thesis_experiment.py --only sensors measures it).

Sitting
    ``thigh_horizontal`` is the horizontal extent of the more horizontal thigh (0 hanging
    straight down, 1 horizontal) and ``thighs_forward`` how far the knees are ahead of the
    hips: the mean over the seen thighs of each one's component along the hips' forward
    (square to the hip line, so a chest turned on a chair does not change it), clipped at 0
    (a leg stepped back is a standing leg); with gravity as up they read seated on a chair,
    on a couch and reclined alike, and the thighs' own directions are features too. Why
    ``thighs_forward``: taught on CAD-60 subject 1, a tree on one thigh
    (``right_thigh_dir_forward``) missed the seated UTKinect people whose right knee points
    aside (SIT 89.0 %; on ``thighs_forward`` 100 %), and bending down to pick something up
    makes thighs horizontal but not forward (UTKinect "pickUp": a tree on
    ``thigh_horizontal`` alone read 3.1 % of the standing frames as seated). Clipped, a
    standing leg reads 0 whatever its step, which gives it the widest margin between sitting
    and standing on the CAD-60 splits (unclipped, one split's tree chose the teacher's
    raised forearm instead: 0 % on that split). Knee and hip angles and the
    hip height above the feet were features and are not: they depend on how a tracker places
    the hip and foot joints and read a reclined sitter (straight legs) as standing; taught on
    CAD-60 subject 1 they sent seated UTKinect people (thighs 37 degrees below horizontal,
    knees at 122 degrees) to STAND. The torso's height above the sensor (which depends on
    where the sensor is mounted) is gone for the same reason.

Arms by role
    The arm whose hand is higher (along up) in a frame is the ``raised`` arm (the pointing
    one): ``raised_hand_height_rel_shoulder``, ``raised_arm_dir_right``,
    ``raised_arm_yaw_rel_torso``... So a trainer pointing with the right hand teaches a tree
    that also reads left-handed people, and pointing across the body. The other ("lower")
    arm is not a feature: it is where a person rests the free arm, personal and part of no
    pose; with it, trees taught on CAD-60 told sitting from standing by the teacher's resting
    forearm (within CAD-60, holding out "talking on couch": 65.5 %; without: 99.5 %). Legs
    keep their sides.

What ``body`` holds: 10 named angles and ratios and the unit directions of 7 limbs (the
raised arm's upper arm, forearm and whole arm; both thighs and shins) in the body frame,
31 values (see ``feature_names("body")``). Earlier we also tried torso-relative joint
positions, sign-free joint quaternions and confidences: with one trainer and other people
testing they lowered the 18-pose accuracy from 85-87 % to 70-77 % (the tree latches on to
the trainer's personal details), so they are left out.
"""

from __future__ import annotations

import math
from collections.abc import Collection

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
    ("left_thigh", "left_hip", "left_knee"),
    ("left_shin", "left_knee", "left_foot"),
    ("right_thigh", "right_hip", "right_knee"),
    ("right_shin", "right_knee", "right_foot"),
)
_LIMB_START = np.array([_V[s] for _, s, _ in LIMBS])
_LIMB_END = np.array([_V[e] for _, _, e in LIMBS])

_LIMB_NAMES = [limb for limb, _, _ in LIMBS]
_THIGHS = [_LIMB_NAMES.index("left_thigh"), _LIMB_NAMES.index("right_thigh")]
_RAISED_ARM = _LIMB_NAMES.index("raised_arm")

_AXES = ("right", "up", "forward")

_SCALARS: tuple[str, ...] = (
    "torso_yaw",
    "shoulder_twist",
    "head_turn",
    "torso_pitch",
    "raised_hand_height_rel_shoulder",
    "raised_arm_yaw_rel_torso",
    "raised_arm_elevation",
    "raised_arm_reach",
    "thigh_horizontal",
    "thighs_forward",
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
_ORIENTATION_DERIVED = frozenset({"head_turn"})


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


def compute_features(name: str, batch: FrameBatch, columns: Collection[int] | None = None,
                     order: str = "C") -> np.ndarray:
    """Feature matrix ``(n, d)`` float32 of a batch, columns as :func:`feature_names`.

    ``columns``: the indices of the columns the caller reads (a tree's split features):
    for ``body`` only those are computed, the others are NaN; a computed column is the
    same, bit for bit, as in the whole matrix. ``order``: "C" row-major, "F" column-major
    (each column contiguous: the batch prediction's table, which the tree and the novelty
    model read column by column; for ``body`` made so directly, without transposing)."""
    check_feature_set(name)
    if order not in ("C", "F"):
        raise ValueError(f"order is 'C' or 'F', not {order!r}")
    if name == "body":
        return _body(batch.pos, batch.orient, batch.conf, columns, order)
    out = _compute(name, batch.pos, batch.orient, batch.conf, columns)
    return np.asfortranarray(out) if order == "F" else out


def compute_frame_features(name: str, frame: Frame) -> np.ndarray:
    """Feature vector ``(d,)`` of one frame (the live path: a few tens of microseconds)."""
    check_feature_set(name)
    orient = _NO_ORIENT if frame.orient is None else frame.orient
    if name == "body":
        return _body_frame(frame.pos, orient, frame.conf)
    return _compute(name, frame.pos[None], orient[None], frame.conf[None])[0]


def _compute(name: str, pos: np.ndarray, orient: np.ndarray, conf: np.ndarray,
             columns: Collection[int] | None = None) -> np.ndarray:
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
    return _body(pos, orient, conf, columns)


_TIE = 1e-3  # hand heights (in body sizes) closer than this are a tie
#: Frames per block of the batch code: its temporaries are 1-D arrays of this length (one
#: coordinate of one vector each), small enough to stay in cache.
_CHUNK = 4096
_N_BODY = len(_NAMES["body"])
_COL = {name: i for i, name in enumerate(_NAMES["body"])}
_LIMB_COL0 = len(_SCALARS)  # limb l's direction along axis a is column _LIMB_COL0 + 3 l + a
_ALL_BODY = frozenset(range(_N_BODY))


def _body(pos: np.ndarray, orient: np.ndarray, conf: np.ndarray,
          columns: Collection[int] | None = None, order: str = "C") -> np.ndarray:
    want = _ALL_BODY if columns is None else frozenset(int(c) for c in columns)
    if not want <= _ALL_BODY:
        raise ValueError(f"body feature columns are 0..{_N_BODY - 1}, not {sorted(want)}")
    n = pos.shape[0]
    pos = np.asarray(pos, dtype=np.float64)
    orient = np.asarray(orient, dtype=np.float64)
    conf = np.asarray(conf, dtype=np.float64)
    if order == "F":
        # the columns are the rows of a (d, n) table, written block by block in place; the
        # columns not wanted are NaN
        table = np.empty((_N_BODY, n), dtype=np.float32)
        table[sorted(_ALL_BODY - want)] = np.nan
        for i in range(0, n, _CHUNK):
            block = slice(i, i + _CHUNK)
            _body_block(pos[block], orient[block], conf[block], want, table[:, block])
        return table.T
    out = np.empty((n, _N_BODY), dtype=np.float32)
    # each block's columns are written as rows of ``rows`` (contiguous), then copied into
    # ``out`` at once; the columns not wanted stay NaN
    rows = np.full((_N_BODY, min(n, _CHUNK)), np.nan, dtype=np.float32)
    for i in range(0, n, _CHUNK):
        block = slice(i, i + _CHUNK)
        m = len(pos[block])
        _body_block(pos[block], orient[block], conf[block], want, rows[:, :m])
        out[block] = rows[:, :m].T
    return out


#: (joint, parent) from the torso outwards, and the plausible length of each bone in spine
#: lengths (neck to mid-hips): an adult's is 0.3-0.9, a child's or another tracker's a little
#: different; a joint put at the sensor's origin or metres away fails it.
_BONES = tuple((_J[a], _J[b]) for a, b in (
    ("neck", "torso"), ("head", "neck"), ("left_shoulder", "neck"), ("right_shoulder", "neck"),
    ("left_elbow", "left_shoulder"), ("right_elbow", "right_shoulder"),
    ("left_hand", "left_elbow"), ("right_hand", "right_elbow"),
    ("left_hip", "torso"), ("right_hip", "torso"), ("left_knee", "left_hip"),
    ("right_knee", "right_hip"), ("left_foot", "left_knee"), ("right_foot", "right_knee")))
_BONE_RANGE = (0.15, 1.6)


def _lost_joints(p: np.ndarray, conf: np.ndarray) -> np.ndarray | None:
    """(15, n) mask of joints to treat as missing (None: none), from positions ``p``
    (15, 3, n) and confidences (n, 15). Tracking lost (torso confidence 0): all. Otherwise a
    joint of confidence 0 is kept when it hangs plausibly off a kept parent: NITE and the
    Kinect SDK go on inferring joints they cannot see (CAD-60's couch recordings have both
    knees at confidence 0, with horizontal thighs, in 908 of 1681 frames), and dropping them
    left a tree to learn sitting from the teacher's arms."""
    at = np.flatnonzero(conf <= 0.0)  # (frame, joint) pairs, flat: few in most blocks
    if not len(at):
        return None
    frames, joints = np.divmod(at, N_JOINTS)
    n = len(conf)
    lost = np.zeros((N_JOINTS, n), dtype=bool)
    lost[:, frames[joints == TORSO]] = True
    with np.errstate(invalid="ignore"):
        for joint, parent in _BONES:  # (a parent comes before its joints)
            r = frames[joints == joint]  # only these frames can lose the joint
            if not len(r):
                continue
            spine = p[_NECK][:, r] - 0.5 * (p[_LHIP][:, r] + p[_RHIP][:, r])
            scale = np.sqrt(spine[0] * spine[0] + spine[1] * spine[1] + spine[2] * spine[2])
            scale = np.where((scale > 0.2) & (scale < 1.0), scale, np.nan)
            bone = p[joint][:, r] - p[parent][:, r]
            length = np.sqrt(bone[0] * bone[0] + bone[1] * bone[1] + bone[2] * bone[2]) / scale
            plausible = (length >= _BONE_RANGE[0]) & (length <= _BONE_RANGE[1])
            lost[joint, r] |= lost[parent, r] | ~plausible
    return lost if lost.any() else None


#: ``head_turn`` saturates at this head yaw (degrees): see the module docstring.
HEAD_TURN_FULL_DEG = 45.0
_HEAD_GAIN = 90.0 / HEAD_TURN_FULL_DEG


def _head_turn(yaw: np.ndarray) -> np.ndarray:
    """sin of the head's yaw (radians) scaled so that HEAD_TURN_FULL_DEG reads +-1, clipped."""
    return np.sin(np.clip(yaw * _HEAD_GAIN, -0.5 * np.pi, 0.5 * np.pi))


def _head_turn_1(yaw: float) -> float:
    return math.sin(min(max(yaw * _HEAD_GAIN, -0.5 * math.pi), 0.5 * math.pi))


def _body_block(pos: np.ndarray, orient: np.ndarray, conf: np.ndarray, want: frozenset[int],
                out: np.ndarray) -> None:
    """The ``body`` columns ``want`` of a block of frames, written into ``out`` (d, n).

    Vectors are (3, n) arrays (one row per coordinate, contiguous), and each column is
    computed only if wanted. ``up`` is the camera's y, so a dot product with it is a y
    coordinate and the body frame is right = (rx, 0, rz), forward = right x up = (-rz, 0,
    rx): the products with the constant zeros and ones are left out. They only changed the
    sign of a zero result, and the ``+ 0.0`` after a former dot product gives its zeros the
    sign the dot product gave them (+0; atan2 of -0 and +0 differ by 360 degrees)."""
    def wanted(*names: str) -> bool:
        return any(_COL[name] in want for name in names)

    def put(name: str, value: np.ndarray) -> None:
        if _COL[name] in want:
            out[_COL[name]] = value

    limb_cols = [[_LIMB_COL0 + 3 * k + a for a in range(3)] for k in range(len(LIMBS))]
    limbs_wanted = [any(c in want for c in cols) for cols in limb_cols]
    raised_arm = wanted("raised_arm_yaw_rel_torso", "raised_arm_elevation", "raised_arm_reach")
    limbs_needed = list(limbs_wanted)
    if raised_arm:
        limbs_needed[_RAISED_ARM] = True
    thighs = wanted("thigh_horizontal", "thighs_forward")
    if thighs:
        for k in _THIGHS:
            limbs_needed[k] = True
    swap_needed = raised_arm or any(limbs_needed[k] for k, (_, s, _) in enumerate(LIMBS)
                                    if s.startswith("raised_"))
    scale_needed = swap_needed or wanted("raised_hand_height_rel_shoulder", "raised_arm_reach")
    # right and forward: for the yaws, the pitch and the limbs' right/forward components
    frame_needed = (wanted("torso_yaw", "torso_pitch", "raised_arm_yaw_rel_torso")
                    or any(c in want for cols in limb_cols for c in (cols[0], cols[2])))

    with np.errstate(invalid="ignore", divide="ignore"):
        p = np.array(pos.transpose(1, 2, 0), order="C")  # (joint, xyz, frame): a copy
        lost = _lost_joints(p, conf)
        if lost is not None:
            np.copyto(p, np.nan, where=lost[:, None, :])
        lsh, rsh, lhp, rhp = p[_LSH], p[_RSH], p[_LHIP], p[_RHIP]
        hp = rhp - lhp
        if frame_needed:
            lateral = (rsh - lsh) + hp
            lx, lz = lateral[0], lateral[2]
            norm = np.sqrt(lx * lx + lz * lz)
            rx, rz = lx / norm, lz / norm  # right = (rx, 0, rz), forward = (-rz, 0, rx)
        if scale_needed or wanted("torso_pitch"):
            spine = p[_NECK] - 0.5 * (lhp + rhp)
            sx, sy, sz = spine
        if scale_needed:
            scale = np.sqrt(sx * sx + sy * sy + sz * sz)
        if wanted("shoulder_twist"):
            sh = rsh - lsh
            put("shoulder_twist", np.degrees(np.arctan2(
                hp[2] * sh[0] - hp[0] * sh[2] + 0.0,
                hp[0] * sh[0] + hp[1] * sh[1] + hp[2] * sh[2] + 0.0)))
        if scale_needed:
            hand_l = (p[_LHAND, 1] - lsh[1] + 0.0) / scale
            hand_r = (p[_RHAND, 1] - rsh[1] + 0.0) / scale
            put("raised_hand_height_rel_shoulder", np.fmax(hand_l, hand_r))
        if swap_needed:
            # (a tie within _TIE keeps the right arm as the raised one, so that rounding in
            # the estimated up axis never swaps the roles of two hands held at the same height)
            left_raised = (hand_l > hand_r + _TIE) | (np.isnan(hand_r) & ~np.isnan(hand_l))
            if left_raised.any():
                raised = np.where(left_raised, p[_LEFT_ARM], p[_RIGHT_ARM])
                p[_RIGHT_ARM] = raised  # the raised arm's slots (the lower arm is unused)

        units: dict[int, np.ndarray] = {}
        lengths: dict[int, np.ndarray] = {}
        for k, (a, b) in enumerate(_LIMB_PAIRS):
            if not limbs_needed[k]:
                continue
            d = p[b] - p[a]
            length = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
            u = d / length
            units[k], lengths[k] = u, length
            cols = limb_cols[k]
            if cols[0] in want:
                out[cols[0]] = u[0] * rx + u[2] * rz + 0.0
            if cols[1] in want:
                out[cols[1]] = u[1] + 0.0
            if cols[2] in want:
                out[cols[2]] = u[2] * rx - u[0] * rz + 0.0

        if wanted("torso_yaw"):  # against the line of sight: the sensor seen from the body
            tx, tz = p[TORSO, 0], p[TORSO, 2]
            put("torso_yaw", np.degrees(np.arctan2(-(tx * rx + tz * rz + 0.0),
                                                   tx * rz - tz * rx + 0.0)))
        if wanted("head_turn"):
            # Head yaw relative to the torso from the orientations: the rotation taking the
            # torso's orientation to the head's, its angle about the body's up axis.
            # Relative, so the same in any convention that differs by a world rotation;
            # sign-free: q and -q give the same value. (An unsure joint's position may be
            # inferred; its orientation is not used.)
            unsure = (conf[:, TORSO] <= 0.0) | (conf[:, _HEAD] <= 0.0)
            ax, ay, az, aw = orient[:, _HEAD].T
            bx, by, bz, bw = orient[:, TORSO].T
            # head * conj(torso): its y and w (conj negates x, y, z; a - (-b) is a + b)
            rel_y = ax * bz - aw * by + ay * bw - az * bx
            rel_w = aw * bw + ax * bx + ay * by + az * bz
            sign = np.where(rel_w < 0, -1.0, 1.0)
            # (a turn to the person's left is a negative rotation about up: R_y(-yaw))
            head = _head_turn(-2.0 * np.arctan2(sign * (rel_y + 0.0), np.abs(rel_w)))
            if unsure.any():
                head[unsure] = np.nan
            put("head_turn", head)
        if wanted("torso_pitch"):
            put("torso_pitch", np.degrees(np.arctan2(sz * rx - sx * rz + 0.0, sy + 0.0)))
        if raised_arm:
            u = units[_RAISED_ARM]
            if wanted("raised_arm_yaw_rel_torso"):
                put("raised_arm_yaw_rel_torso", np.degrees(np.arctan2(
                    -(u[0] * rx + u[2] * rz + 0.0), u[2] * rx - u[0] * rz + 0.0)))
            put("raised_arm_elevation", np.degrees(np.arcsin(np.clip(u[1] + 0.0, -1.0, 1.0))))
            put("raised_arm_reach", lengths[_RAISED_ARM] / scale)
        if wanted("thigh_horizontal"):
            # The more horizontal thigh: 0 hanging straight down, 1 horizontal (either leg
            # can be the one a sensor loses when seated; one horizontal thigh is sitting).
            left, right = (np.sqrt(np.clip(1.0 - units[k][1] ** 2, 0.0, 1.0)) for k in _THIGHS)
            put("thigh_horizontal", np.fmax(left, right))
        if wanted("thighs_forward"):
            # Knees ahead of the hips: each seen thigh's component along the hips' forward
            # (the thighs hang from the pelvis, so a chest turned on a chair does not
            # change it).
            hnorm = np.sqrt(hp[0] * hp[0] + hp[2] * hp[2])
            hx, hz = hp[0] / hnorm, hp[2] / hnorm  # the hips' right; forward (-hz, 0, hx)
            ahead = [np.maximum(units[k][2] * hx - units[k][0] * hz + 0.0, 0.0)
                     for k in _THIGHS]
            seen = [np.isfinite(v) for v in ahead]
            total = np.where(seen[0], ahead[0], 0.0) + np.where(seen[1], ahead[1], 0.0)
            put("thighs_forward", total / (seen[0].astype(np.int64) + seen[1]))


_NAN = float("nan")
_DEG = 180.0 / math.pi
_LIMB_PAIRS = tuple(zip(_LIMB_START.tolist(), _LIMB_END.tolist(), strict=True))
_L_ARM, _R_ARM = _LEFT_ARM.tolist(), _RIGHT_ARM.tolist()


def _div(a: float, b: float) -> float:
    return a / b if b else _NAN


def _atan2_deg(a: float, b: float) -> float:
    return math.atan2(a, b) * _DEG if a == a and b == b else _NAN


def _nanmax(a: float, b: float) -> float:
    return b if a != a else (a if b != b else max(a, b))


def _norm(v: tuple[float, float, float]) -> float:
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


def _sub(a: tuple, b: tuple) -> tuple[float, float, float]:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _body_frame(pos: np.ndarray, orient: np.ndarray, conf: np.ndarray) -> np.ndarray:
    """``_body`` for one frame in plain Python floats (numpy's per-call cost dominates there:
    about 20x faster than the batch code on one frame); the same numbers to float32."""
    nan3 = (_NAN, _NAN, _NAN)
    cf = conf.tolist()
    raw = [tuple(v) for v in pos.tolist()]
    if cf[TORSO] <= 0.0:
        return np.full(len(_NAMES["body"]), np.nan, dtype=np.float32)
    lost = [c <= 0.0 for c in cf]
    if any(lost):
        lh, rh, nk = raw[_LHIP], raw[_RHIP], raw[_NECK]
        mid = (0.5 * (lh[0] + rh[0]), 0.5 * (lh[1] + rh[1]), 0.5 * (lh[2] + rh[2]))
        scale0 = _norm(_sub(nk, mid))
        if not 0.2 < scale0 < 1.0:
            scale0 = _NAN
        dropped = [False] * N_JOINTS
        for joint, parent in _BONES:
            if lost[joint]:
                length = _div(_norm(_sub(raw[joint], raw[parent])), scale0)
                plausible = _BONE_RANGE[0] <= length <= _BONE_RANGE[1]
                dropped[joint] = dropped[parent] or not plausible
        p = [nan3 if d else v for v, d in zip(raw, dropped, strict=True)]
    else:
        p = raw
    tx, _, tz = p[TORSO]
    lsh, rsh, lhp, rhp = p[_LSH], p[_RSH], p[_LHIP], p[_RHIP]
    lat_x = (rsh[0] - lsh[0]) + (rhp[0] - lhp[0])
    lat_z = (rsh[2] - lsh[2]) + (rhp[2] - lhp[2])
    norm = math.hypot(lat_x, lat_z)
    rx, rz = _div(lat_x, norm), _div(lat_z, norm)  # right = (rx, 0, rz); forward = (-rz, 0, rx)
    mid = (0.5 * (lhp[0] + rhp[0]), 0.5 * (lhp[1] + rhp[1]), 0.5 * (lhp[2] + rhp[2]))
    spine = _sub(p[_NECK], mid)
    scale = _norm(spine)
    sh, hp = _sub(rsh, lsh), _sub(rhp, lhp)
    twist = _atan2_deg(hp[2] * sh[0] - hp[0] * sh[2], hp[0] * sh[0] + hp[1] * sh[1] + hp[2] * sh[2])
    hand_l = _div(p[_LHAND][1] - lsh[1], scale)
    hand_r = _div(p[_RHAND][1] - rsh[1], scale)
    if hand_l > hand_r + _TIE or (hand_r != hand_r and hand_l == hand_l):
        p = list(p)
        for a, b in zip(_L_ARM, _R_ARM, strict=True):
            p[a], p[b] = p[b], p[a]
    limbs, raw_dirs = [], []
    for a, b in _LIMB_PAIRS:
        d = _sub(p[b], p[a])
        length = _norm(d)
        dx, dy, dz = _div(d[0], length), _div(d[1], length), _div(d[2], length)
        limbs.append((dx * rx + dz * rz, dy, dz * rx - dx * rz))
        raw_dirs.append((dx, dz))
    torso_yaw = _atan2_deg(-(tx * rx + tz * rz), -(tz * rx - tx * rz))
    head_rel = _NAN
    if cf[_HEAD] > 0.0:  # (an unsure joint's orientation is not used)
        ax, ay, az, aw = orient[_HEAD].tolist()
        bx, by, bz, bw = orient[TORSO].tolist()
        bx, by, bz = -bx, -by, -bz
        rel_y = aw * by - ax * bz + ay * bw + az * bx
        rel_w = aw * bw - ax * bx - ay * by - az * bz
        sign = -1.0 if rel_w < 0 else 1.0
        head_rel = _head_turn_1(-2.0 * math.atan2(sign * rel_y, abs(rel_w)))
    pitch = _atan2_deg(spine[2] * rx - spine[0] * rz, spine[1])
    arm_r, arm_u, arm_f = limbs[_RAISED_ARM]
    arm_yaw = _atan2_deg(-arm_r, arm_f)
    arm_el = math.asin(min(max(arm_u, -1.0), 1.0)) * _DEG if arm_u == arm_u else _NAN
    reach = _div(_norm(_sub(p[_RHAND], p[_RSH])), scale)
    thigh_h = _NAN
    for k in _THIGHS:
        up = limbs[k][1]
        if up == up:
            thigh_h = _nanmax(thigh_h, math.sqrt(min(max(1.0 - up * up, 0.0), 1.0)))
    norm = math.hypot(hp[0], hp[2])
    hx, hz = _div(hp[0], norm), _div(hp[2], norm)  # the hips' right; forward (-hz, 0, hx)
    ahead = [raw_dirs[k][1] * hx - raw_dirs[k][0] * hz for k in _THIGHS]
    ahead = [max(v, 0.0) for v in ahead if v == v]
    thighs_fwd = sum(ahead) / len(ahead) if ahead else _NAN
    values = [torso_yaw, twist, head_rel, pitch, _nanmax(hand_l, hand_r), arm_yaw, arm_el,
              reach, thigh_h, thighs_fwd]
    for limb in limbs:
        values += limb
    return np.array(values, dtype=np.float32)


# -- what a position-only source cannot show ---------------------------------------------


def _orientations_missing(x: np.ndarray, feature_set: str) -> bool:
    """Whether the feature matrix carries no orientation at all (every orientation-derived
    column missing in every frame): a position-only source."""
    names = feature_names(feature_set)
    cols = [i for i, n in enumerate(names) if needs_orientations([n])]
    return bool(cols) and len(x) > 0 and bool(np.isnan(np.asarray(x)[:, cols]).all())


def head_turn_families(classes, x: np.ndarray, feature_set: str) -> list[list[str]]:
    """The taught labels that differ only in the head's turn, per position (families:
    looking left, looking right, head forward = LOOKING_FORWARD / TURNED_FORWARD), when the
    frames carry no orientations and two or more families of a position were taught; else
    []. Only the thesis's labels are judged (a grammar's own labels say nothing of it)."""
    if not _orientations_missing(x, feature_set):
        return []
    taught = {str(c) for c in classes}
    out = []
    for position in ("STAND", "SIT"):
        families = ((f"{position}_LOOKING_LEFT",), (f"{position}_LOOKING_RIGHT",),
                    (f"{position}_LOOKING_FORWARD", f"{position}_TURNED_FORWARD"))
        seen = [[c for c in family if c in taught] for family in families]
        seen = [family for family in seen if family]
        if len(seen) >= 2:
            out.append([c for family in seen for c in family])
    return out


def unseen_differences(classes, x: np.ndarray, feature_set: str) -> list[dict]:
    """One warning per position whose taught labels differ only in the head's turn, which a
    source without orientations does not report (none when it does)."""
    out = []
    for labels in head_turn_families(classes, x, feature_set):
        forward = [c for c in labels if c.endswith("_FORWARD")]
        named = [c for c in labels if not c.endswith("_FORWARD")]
        if forward:
            named.append(" / ".join(forward))
        listed = (" and ".join(named) if len(named) == 2
                  else ", ".join(named[:-1]) + " and " + named[-1])
        out.append({"kind": "unseen_difference", "labels": labels,
                    "message": f"{listed} differ only in the head's turn, which this sensor "
                               "does not report (no joint orientations): they cannot be told "
                               "apart"})
    return out

