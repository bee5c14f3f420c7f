"""Joint orientations for the camera path: the head's from the face landmarks, the rest from
the bones (plain arrays, no MediaPipe needed).

MediaPipe gives positions only. So that the head can be told looking aside from looking
ahead (``head_turn``, ``poseapp.learning.features``), every camera frame carries a rotation
per joint in NITE's convention (``poseapp.learning.conventions``): a joint's rotation ``R``
maps its local axes into the camera frame; the identity is the T-pose facing the sensor;
local x is the person's left, y is up, z = x cross y (the person's back).

``torso``
    y along the spine (mid-hips to mid-shoulders), x the person's left from the shoulder
    and hip lines (right to left shoulder plus right to left hip, made square to y), the
    same lines the body features' frame uses.
``head``
    The head's **yaw relative to the torso**, estimated from the face: the angle about the
    camera's up (y: gravity for a level camera, the features' up) from the torso's line
    (right to left shoulder plus right to left hip) to the ear-to-ear vector of MediaPipe's
    world landmarks (right ear to left ear, metres), + = looking to the person's left. The
    head's rotation is then ``R_y(-yaw) R_torso``, whose relative rotation to the torso is
    exactly what ``head_turn`` reads: only the yaw is estimated; the head's pitch and roll
    are the torso's. The neck gets half the yaw.
``arms, legs``
    The torso's rotation carried along each bone by the smallest rotation that points the
    joint's bone axis (arms: +x left, -x right; legs: -y) at its child; the elbow's and the
    knee's from the shoulder's and the hip's likewise. The twist about a bone is not seen:
    none is added. Hands and feet: the identity (NITE gives them none either).

Why the ears in 3D rather than the nose between the ears in the image: measured on real
photos (tests/data/media: two people looking to their right, five looking ahead, each also
mirrored), the ears against the torso read the lookers 16.6-23.1 degrees aside and the
forward people within 10.6, and each looker's mirror image the opposite way. The image cue
(``atan2(nose offset, 1.6 * half the ear span)``) averaged in read the lookers from 9.6 and
the forward people up to 12.4: MediaPipe's depth of the torso is often off by 10-20
degrees, and the ears' depth, from the same model, errs with it, so their difference holds.
MediaPipe reads a head turn smaller than it is (those lookers turn some 30-45 degrees):
a tree taught on camera frames learns its threshold from them.

Confidence: the head's is the lowest visibility of the ears and the nose (the landmarks its
position and orientation come from); under ``HEAD_MIN_VISIBILITY`` it is 0, so features do
not read its yaw. MediaPipe reports its face landmarks visible even from behind (the
street video's walker: 0.99), where their yaw is a guess (that walker's median yaw read -15
degrees, in the mirrored video +5, not -(-15)): so the head's confidence is also 0 when the
torso is turned more than ``FACE_SEEN_MAX_DEGREES`` from facing the camera (its back to it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from poseapp.sim.body import matrix_to_quat
from poseapp.skeleton import JOINT_INDEX, N_JOINTS
from poseapp.sources.landmarks import (
    DEFAULT_FOV_DEGREES,
    L_EAR,
    NOSE,
    R_EAR,
    Landmarks,
    mirrored,
    to_joints,
)

#: Under this visibility of the ears or the nose the head's yaw is not used (conf 0).
HEAD_MIN_VISIBILITY = 0.5
#: Beyond this torso yaw from facing the camera (degrees) the face is not seen: conf 0.
FACE_SEEN_MAX_DEGREES = 110.0

_J = JOINT_INDEX
_EX, _EY = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
#: (joint, child, parent whose rotation is carried along, local bone axis)
_CHAINS: tuple[tuple[int, int, int, np.ndarray], ...] = (
    (_J["left_shoulder"], _J["left_elbow"], _J["torso"], _EX),
    (_J["left_elbow"], _J["left_hand"], _J["left_shoulder"], _EX),
    (_J["right_shoulder"], _J["right_elbow"], _J["torso"], -_EX),
    (_J["right_elbow"], _J["right_hand"], _J["right_shoulder"], -_EX),
    (_J["left_hip"], _J["left_knee"], _J["torso"], -_EY),
    (_J["left_knee"], _J["left_foot"], _J["left_hip"], -_EY),
    (_J["right_hip"], _J["right_knee"], _J["torso"], -_EY),
    (_J["right_knee"], _J["right_foot"], _J["right_hip"], -_EY),
)


@dataclass(slots=True)
class CameraPose:
    """One person's skeleton from one picture: ``pos`` (15, 3), ``orient`` (15, 4) NITE
    quaternions, ``conf`` (15,), and the estimated ``head_yaw`` relative to the torso
    (degrees, + = the person's left; NaN when the head's confidence is 0)."""

    pos: np.ndarray
    orient: np.ndarray
    conf: np.ndarray
    head_yaw: float


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for two 3-vectors (numpy's cross costs ten times more on one pair)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))


def _unit(v: np.ndarray) -> np.ndarray | None:
    x, y, z = v.tolist()
    n = math.sqrt(x * x + y * y + z * z)
    return v / n if n > 1e-9 and math.isfinite(n) else None


def _lateral(pos: np.ndarray) -> np.ndarray:
    """The body's right-to-left line: right to left shoulder plus right to left hip."""
    return ((pos[_J["left_shoulder"]] - pos[_J["right_shoulder"]])
            + (pos[_J["left_hip"]] - pos[_J["right_hip"]]))


def torso_rotation(pos: np.ndarray) -> np.ndarray:
    """The torso's rotation (columns: the person's left, up the spine, back) from the
    shoulders and hips; the identity when they are degenerate."""
    up = _unit(0.5 * (pos[_J["left_shoulder"]] + pos[_J["right_shoulder"]])
               - 0.5 * (pos[_J["left_hip"]] + pos[_J["right_hip"]]))
    lateral = _lateral(pos)
    if up is None:
        return np.eye(3)
    left = _unit(lateral - (lateral @ up) * up)
    if left is None:
        return np.eye(3)
    return np.column_stack((left, up, _cross(left, up)))


def rot_y(angle: float) -> np.ndarray:
    """Rotation by ``angle`` radians about y (z towards x)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector ``a`` to unit vector ``b``."""
    v = _cross(a, b)
    c = float(a @ b)
    if c < -1.0 + 1e-9:  # opposite: half a turn about any axis square to a
        u = _unit(_cross(a, _EX if abs(a[0]) < 0.9 else _EY))
        return 2.0 * np.outer(u, u) - np.eye(3)
    k = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + k + (k @ k) / (1.0 + c)


def head_yaw(left_ear: np.ndarray, right_ear: np.ndarray, pos: np.ndarray) -> float:
    """The head's yaw relative to the torso about the camera's up (y), radians, + = the
    person's left: from the shoulder and hip lines to the right-to-left ear vector, both
    seen from above (the features' up; ``poseapp.learning.features``)."""
    lateral = _lateral(pos)
    ear = left_ear - right_ear
    yaw = math.atan2(float(ear[2]), float(ear[0])) - math.atan2(float(lateral[2]),
                                                                 float(lateral[0]))
    return math.remainder(yaw, 2.0 * math.pi)


def facing_away(pos: np.ndarray) -> bool:
    """Whether the torso (its shoulder and hip lines seen from above) is turned more than
    FACE_SEEN_MAX_DEGREES from facing the camera: the person shows the camera their back."""
    lateral = _lateral(pos)
    yaw = math.degrees(math.atan2(float(lateral[2]), float(lateral[0])))
    return abs(yaw) > FACE_SEEN_MAX_DEGREES


def joint_rotations(pos: np.ndarray, yaw: float) -> np.ndarray:
    """(15, 3, 3) NITE rotations from the joint positions and the head's relative yaw."""
    rot = np.tile(np.eye(3), (N_JOINTS, 1, 1))
    torso = torso_rotation(pos)
    rot[_J["torso"]] = torso
    rot[_J["neck"]] = rot_y(-0.5 * yaw) @ torso
    rot[_J["head"]] = rot_y(-yaw) @ torso
    for joint, child, parent, axis in _CHAINS:
        bone = _unit(pos[child] - pos[joint])
        carried = rot[parent]
        rot[joint] = carried if bone is None else align(carried @ axis, bone) @ carried
    return rot


def to_skeleton(
    marks: Landmarks, mirror: bool = False, fov_degrees: float = DEFAULT_FOV_DEGREES
) -> CameraPose:
    """MediaPipe landmarks -> positions, NITE orientations and confidences (see the module)."""
    if mirror:
        marks = mirrored(marks)
    pos, conf = to_joints(marks, fov_degrees=fov_degrees)
    ears = marks.world[[L_EAR, R_EAR]] * (1.0, -1.0, 1.0)  # poseapp's axes (y up)
    yaw = head_yaw(ears[0], ears[1], pos)
    orient = matrix_to_quat(joint_rotations(pos, yaw))
    head = _J["head"]
    conf[head] = min(conf[head], float(np.clip(marks.visibility[NOSE], 0.0, 1.0)))
    if not conf[head] >= HEAD_MIN_VISIBILITY or facing_away(pos):
        conf[head] = 0.0
    shown = math.degrees(yaw) if conf[head] > 0.0 else math.nan
    return CameraPose(pos, orient, conf, shown)


__all__ = [
    "FACE_SEEN_MAX_DEGREES",
    "HEAD_MIN_VISIBILITY",
    "CameraPose",
    "align",
    "facing_away",
    "head_yaw",
    "joint_rotations",
    "to_skeleton",
    "torso_rotation",
]
