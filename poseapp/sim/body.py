"""Kinematics of the simulated body: body dimensions + joint angles -> joint positions and frames.

Coordinates (the project's camera frame, see ``poseapp.skeleton``): metres, x to the sensor's
right as it looks out at the scene, y up, z away from the sensor; y = 0 is the sensor's height,
the floor is at ``y = floor_y`` (``-sensor_height``). A person facing the sensor looks toward
-z, so their *left* side is at +x.

Orientation convention (OpenNI / NITE): every joint's orientation is the rotation ``R`` of its
local frame in camera coordinates (the columns of ``R`` are the local x, y, z axes). The
identity is the calibration pose: standing upright in a T-pose *facing the sensor*. Hence

- torso, neck, head: local x = the person's left, y = up, z = the person's back;
- arms (shoulder = upper arm, elbow = forearm): the bone lies along local **+x for the left arm**
  and **-x for the right arm** (shoulder -> elbow, elbow -> hand), as in the T-pose;
- legs (hip = thigh, knee = shin): the bone lies along local **-y** (hip -> knee, knee -> foot);
- a joint's orientation describes the segment that starts at it; hands and feet carry no
  orientation (identity), as in NITE.

Quaternions are (x, y, z, w), obtained from the rotation matrix with the branch rule of KDL's
``Rotation::GetQuaternion`` (what ROS ``pi_tracker`` uses), so the sign of a quaternion jumps
between q and -q where the branch changes, as real recordings do.

Angles (radians). Yaws are about the vertical axis, positive = toward the person's own left
(``R_y(-yaw)``): a body yawed by +50 degrees has turned to its left, its left shoulder moved
away from the sensor. Everything here is vectorised over frames: each angle is an ``(n,)`` array.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from poseapp.skeleton import JOINT_INDEX, N_JOINTS

# --- anthropometry (fractions of body height; Winter 2009 / Drillis & Contini 1966) ---------

#: Segment lengths as fractions of height H, adapted to where the OpenNI/NITE joints sit.
RATIOS: dict[str, float] = {
    "upper_arm": 0.186,  # shoulder -> elbow
    "forearm": 0.146 + 0.25 * 0.108,  # elbow -> palm centre (NITE "hand")
    "thigh": 0.245,  # hip -> knee (0.530 H - 0.285 H)
    "shin": 0.246,  # knee -> ankle (0.285 H - 0.039 H)
    "ankle": 0.039,  # ankle height over the floor (NITE "foot" joint)
    "spine": 0.818 - 0.530,  # hip centre -> neck (shoulder height - hip height)
    "head": 0.925 - 0.818,  # neck -> head centre
    "shoulder_width": 0.165,  # between the shoulder joint centres
    "hip_width": 0.105,  # between the hip joint centres
    "shoulder_drop": 0.008,  # shoulder joints below the neck joint
}

J = JOINT_INDEX
_HEAD, _NECK, _TORSO = J["head"], J["neck"], J["torso"]
_LSH, _LEL, _LHA = J["left_shoulder"], J["left_elbow"], J["left_hand"]
_RSH, _REL, _RHA = J["right_shoulder"], J["right_elbow"], J["right_hand"]
_LHIP, _LKN, _LFT = J["left_hip"], J["left_knee"], J["left_foot"]
_RHIP, _RKN, _RFT = J["right_hip"], J["right_knee"], J["right_foot"]

#: Joints whose orientation NITE does not report (identity quaternion).
NO_ORIENTATION = (_LHA, _RHA, _LFT, _RFT)

#: The joint angles and offsets :func:`pose_skeleton` reads (all (n,) arrays).
ANGLES: tuple[str, ...] = (
    "yaw",  # pelvis yaw in the camera frame
    "twist",  # torso yaw relative to the pelvis
    "lean",  # torso pitch, + = forward
    "roll",  # torso sideways lean, + = toward the person's left
    "pelvis_shift",  # lateral pelvis offset (weight shift), metres, + = person's left
    "head_yaw",  # head yaw relative to the torso
    "head_pitch",  # + = looking down
    "head_roll",
    "l_az",  # left upper arm azimuth from forward, + = toward the person's left
    "l_el",  # left upper arm elevation, 0 = shoulder height, -pi/2 = hanging
    "l_elbow",  # elbow flexion
    "r_az",
    "r_el",
    "r_elbow",
    "l_hip",  # hip flexion, + = thigh forward
    "l_knee",  # knee flexion, + = shin backward
    "l_abd",  # hip abduction, + = outward
    "r_hip",
    "r_knee",
    "r_abd",
    "breath",  # chest rise, metres
)


@dataclass(frozen=True, slots=True)
class BodyDims:
    """Segment lengths (metres) of one person."""

    height: float
    upper_arm: float
    forearm: float
    thigh: float
    shin: float
    ankle: float
    spine: float
    head: float
    shoulder_width: float
    hip_width: float
    shoulder_drop: float

    @classmethod
    def from_height(cls, height: float, scales: Mapping[str, float] | None = None) -> BodyDims:
        """Dimensions from the height and optional per-segment scale factors (default 1)."""
        scales = scales or {}
        return cls(height=height, **{k: v * height * scales.get(k, 1.0) for k, v in RATIOS.items()})

    @property
    def leg(self) -> float:
        """Hip joint height when standing straight."""
        return self.thigh + self.shin + self.ankle


# --- rotations, vectorised -----------------------------------------------------------------


def _axis_rotation(a: np.ndarray, i: int, j: int, k: int) -> np.ndarray:
    """Rotations by angles ``a`` about axis ``k`` (i, j, k a cyclic order of 0, 1, 2)."""
    a = np.asarray(a, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    R = np.zeros((*a.shape, 3, 3))
    R[..., k, k] = 1.0
    R[..., i, i] = c
    R[..., j, j] = c
    R[..., i, j] = -s
    R[..., j, i] = s
    return R


def rot_x(a: np.ndarray) -> np.ndarray:
    """(n,) angles -> (n, 3, 3) rotations about x."""
    return _axis_rotation(a, 1, 2, 0)


def rot_y(a: np.ndarray) -> np.ndarray:
    """(n,) angles -> (n, 3, 3) rotations about y."""
    return _axis_rotation(a, 2, 0, 1)


def rot_z(a: np.ndarray) -> np.ndarray:
    """(n,) angles -> (n, 3, 3) rotations about z."""
    return _axis_rotation(a, 0, 1, 2)


def rotvec_to_matrix(v: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors (axis * angle) -> (..., 3, 3) matrices (Rodrigues)."""
    angle = np.linalg.norm(v, axis=-1)
    safe = np.where(angle > 1e-12, angle, 1.0)
    k = v / safe[..., None]
    kx, ky, kz = k[..., 0], k[..., 1], k[..., 2]
    zero = np.zeros_like(kx)
    K = np.stack([zero, -kz, ky, kz, zero, -kx, -ky, kx, zero], axis=-1).reshape(*v.shape[:-1], 3, 3)
    s = np.sin(angle)[..., None, None]
    c = (1.0 - np.cos(angle))[..., None, None]
    return np.eye(3) + s * K + c * (K @ K)


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations -> (..., 4) unit quaternions x, y, z, w (KDL's branch rule)."""
    r00, r01, r02 = R[..., 0, 0], R[..., 0, 1], R[..., 0, 2]
    r10, r11, r12 = R[..., 1, 0], R[..., 1, 1], R[..., 1, 2]
    r20, r21, r22 = R[..., 2, 0], R[..., 2, 1], R[..., 2, 2]
    trace = r00 + r11 + r22
    q = np.empty(R.shape[:-2] + (4,))
    b0 = trace > 1e-9
    b1 = ~b0 & (r00 > r11) & (r00 > r22)
    b2 = ~b0 & ~b1 & (r11 > r22)
    b3 = ~b0 & ~b1 & ~b2
    with np.errstate(invalid="ignore", divide="ignore"):
        s = 0.5 / np.sqrt(np.maximum(trace + 1.0, 1e-12))
        q0 = np.stack([(r21 - r12) * s, (r02 - r20) * s, (r10 - r01) * s, 0.25 / s], axis=-1)
        s = 2.0 * np.sqrt(np.maximum(1.0 + r00 - r11 - r22, 1e-12))
        q1 = np.stack([0.25 * s, (r01 + r10) / s, (r02 + r20) / s, (r21 - r12) / s], axis=-1)
        s = 2.0 * np.sqrt(np.maximum(1.0 + r11 - r00 - r22, 1e-12))
        q2 = np.stack([(r01 + r10) / s, 0.25 * s, (r12 + r21) / s, (r02 - r20) / s], axis=-1)
        s = 2.0 * np.sqrt(np.maximum(1.0 + r22 - r00 - r11, 1e-12))
        q3 = np.stack([(r02 + r20) / s, (r12 + r21) / s, 0.25 * s, (r10 - r01) / s], axis=-1)
    q[b0], q[b1], q[b2], q[b3] = q0[b0], q1[b1], q2[b2], q3[b3]
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions x, y, z, w -> (..., 3, 3) rotation matrices."""
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = np.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
            2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
            2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
        ],
        axis=-1,
    )
    return m.reshape(*q.shape[:-1], 3, 3)


def _apply(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(n, 3, 3) @ (n, 3) or (3,) -> (n, 3)."""
    if v.ndim == 1:
        return R @ v
    return np.einsum("nij,nj->ni", R, v)


# --- forward kinematics --------------------------------------------------------------------


def pose_skeleton(
    dims: BodyDims,
    q: Mapping[str, np.ndarray],
    x: np.ndarray,
    z: np.ndarray,
    floor_y: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Joint positions ``(n, 15, 3)`` and orientation matrices ``(n, 15, 3, 3)``.

    ``q`` maps every name in :data:`ANGLES` to an ``(n,)`` array; ``x, z`` place the pelvis
    centre on the floor plane. The pelvis height follows from the legs: the lower foot stands
    on the floor (so bending the knees lowers the body and one leg can swing while walking).
    For sitting, the caller chooses hip and knee angles that put the pelvis on the seat.
    """
    n = len(x)
    R_pelvis = rot_y(-q["yaw"])
    R_torso = R_pelvis @ rot_y(-q["twist"]) @ rot_x(-q["lean"]) @ rot_z(q["roll"])

    # legs (relative to the pelvis, then the pelvis is lifted until the lower foot is on the floor)
    R_lthigh = R_pelvis @ rot_x(q["l_hip"]) @ rot_z(q["l_abd"])
    R_rthigh = R_pelvis @ rot_x(q["r_hip"]) @ rot_z(-q["r_abd"])
    R_lshin = R_lthigh @ rot_x(-q["l_knee"])
    R_rshin = R_rthigh @ rot_x(-q["r_knee"])
    down_thigh = np.array([0.0, -dims.thigh, 0.0])
    down_shin = np.array([0.0, -dims.shin, 0.0])
    half_hips = np.array([dims.hip_width / 2, 0.0, 0.0])
    shift = np.stack([q["pelvis_shift"], np.zeros(n), np.zeros(n)], axis=-1)

    rel_lhip = _apply(R_pelvis, half_hips) + _apply(R_pelvis, shift)
    rel_rhip = -_apply(R_pelvis, half_hips) + _apply(R_pelvis, shift)
    rel_lknee = rel_lhip + _apply(R_lthigh, down_thigh)
    rel_rknee = rel_rhip + _apply(R_rthigh, down_thigh)
    rel_lfoot = rel_lknee + _apply(R_lshin, down_shin)
    rel_rfoot = rel_rknee + _apply(R_rshin, down_shin)
    lowest = np.minimum(rel_lfoot[:, 1], rel_rfoot[:, 1])
    pelvis = np.stack([x, floor_y + dims.ankle - lowest, z], axis=-1)

    pos = np.empty((n, N_JOINTS, 3))
    rot = np.empty((n, N_JOINTS, 3, 3))
    pos[:, _LHIP] = pelvis + rel_lhip
    pos[:, _RHIP] = pelvis + rel_rhip
    pos[:, _LKN] = pelvis + rel_lknee
    pos[:, _RKN] = pelvis + rel_rknee
    pos[:, _LFT] = pelvis + rel_lfoot
    pos[:, _RFT] = pelvis + rel_rfoot
    rot[:, _LHIP], rot[:, _RHIP], rot[:, _LKN], rot[:, _RKN] = R_lthigh, R_rthigh, R_lshin, R_rshin

    # spine, head
    hip_centre = pelvis + _apply(R_pelvis, shift)
    spine = dims.spine + q["breath"]
    up_spine = np.stack([np.zeros(n), spine, np.zeros(n)], axis=-1)
    neck = hip_centre + _apply(R_torso, up_spine)
    pos[:, _TORSO] = hip_centre + 0.5 * _apply(R_torso, up_spine)
    pos[:, _NECK] = neck
    R_head = R_torso @ rot_y(-q["head_yaw"]) @ rot_x(-q["head_pitch"]) @ rot_z(q["head_roll"])
    R_neck = R_torso @ rot_y(-0.5 * q["head_yaw"]) @ rot_x(-0.5 * q["head_pitch"])
    pos[:, _HEAD] = neck + _apply(R_head, np.array([0.0, dims.head, -0.02]))
    rot[:, _TORSO], rot[:, _NECK], rot[:, _HEAD] = R_torso, R_neck, R_head

    # arms: left R_torso R_y(pi/2 - az) R_z(el); right is its mirror image
    half_sh = np.array([dims.shoulder_width / 2, -dims.shoulder_drop, 0.0])
    mirror = np.array([-1.0, 1.0, 1.0])
    pos[:, _LSH] = neck + _apply(R_torso, half_sh)
    pos[:, _RSH] = neck + _apply(R_torso, half_sh * mirror)
    R_lup = R_torso @ rot_y(np.pi / 2 - q["l_az"]) @ rot_z(q["l_el"])
    R_rup = R_torso @ rot_y(-(np.pi / 2 + q["r_az"])) @ rot_z(-q["r_el"])
    R_lfore = R_lup @ rot_y(q["l_elbow"])
    R_rfore = R_rup @ rot_y(-q["r_elbow"])
    upper = np.array([dims.upper_arm, 0.0, 0.0])
    fore = np.array([dims.forearm, 0.0, 0.0])
    pos[:, _LEL] = pos[:, _LSH] + _apply(R_lup, upper)
    pos[:, _REL] = pos[:, _RSH] - _apply(R_rup, upper)
    pos[:, _LHA] = pos[:, _LEL] + _apply(R_lfore, fore)
    pos[:, _RHA] = pos[:, _REL] - _apply(R_rfore, fore)
    rot[:, _LSH], rot[:, _RSH], rot[:, _LEL], rot[:, _REL] = R_lup, R_rup, R_lfore, R_rfore

    rot[:, list(NO_ORIENTATION)] = np.eye(3)
    return pos, rot


#: (joint, child joint, local bone axis) for every joint whose orientation follows a bone.
BONE_AXES: tuple[tuple[int, int, tuple[float, float, float]], ...] = (
    (_LSH, _LEL, (1.0, 0.0, 0.0)),
    (_LEL, _LHA, (1.0, 0.0, 0.0)),
    (_RSH, _REL, (-1.0, 0.0, 0.0)),
    (_REL, _RHA, (-1.0, 0.0, 0.0)),
    (_LHIP, _LKN, (0.0, -1.0, 0.0)),
    (_LKN, _LFT, (0.0, -1.0, 0.0)),
    (_RHIP, _RKN, (0.0, -1.0, 0.0)),
    (_RKN, _RFT, (0.0, -1.0, 0.0)),
    (_TORSO, _NECK, (0.0, 1.0, 0.0)),
)

__all__ = [
    "ANGLES",
    "BONE_AXES",
    "BodyDims",
    "NO_ORIENTATION",
    "RATIOS",
    "matrix_to_quat",
    "pose_skeleton",
    "quat_to_matrix",
    "rot_x",
    "rot_y",
    "rot_z",
    "rotvec_to_matrix",
]
