"""MediaPipe's 33 pose landmarks -> poseapp's 15 joints: plain arrays, no MediaPipe needed.

Conversion (see ``JOINT_RECIPE``): head = middle of the ears, neck = middle of the shoulders,
torso = mean of shoulders and hips, hand = mean of wrist, index and pinky, foot = ankle; a
joint's confidence is the lowest visibility of the landmarks it uses.

Axes: the body is MediaPipe's ``pose_world_landmarks`` (metres, origin between the hips,
x to the image's right, y down, z away from the camera), brought into poseapp's frame
(x to the sensor's right as it looks out, y up, z away) by flipping y. The whole body is
then placed where the person stands: the hip centre's distance is estimated from the
person's apparent size in the image (weak perspective with an assumed horizontal field
of view, ``fov`` degrees), and its sideways and vertical offsets from where the hips are in
the image. So z is the estimated distance from the camera (about right for a webcam of
that field of view; scale it if yours differs), while distances *within* the body are
MediaPipe's metric estimates and do not depend on the field of view.

A mirrored ("selfie") picture shows a mirror-image person whose left is the real right:
``mirror=True`` negates x and exchanges the left and right landmarks before conversion.
Joint orientations are estimated from the same landmarks by ``poseapp.sources.headpose``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from poseapp.skeleton import JOINTS, N_JOINTS

#: Assumed horizontal field of view of the camera, degrees (a typical webcam).
DEFAULT_FOV_DEGREES = 60.0

# MediaPipe pose landmark indices.
NOSE, L_EAR, R_EAR = 0, 7, 8
L_SHOULDER, R_SHOULDER, L_ELBOW, R_ELBOW = 11, 12, 13, 14
L_WRIST, R_WRIST, L_PINKY, R_PINKY, L_INDEX, R_INDEX = 15, 16, 17, 18, 19, 20
L_HIP, R_HIP, L_KNEE, R_KNEE, L_ANKLE, R_ANKLE = 23, 24, 25, 26, 27, 28
N_LANDMARKS = 33

#: Each poseapp joint: the MediaPipe landmarks whose mean it is.
JOINT_RECIPE: dict[str, tuple[int, ...]] = {
    "head": (L_EAR, R_EAR),
    "neck": (L_SHOULDER, R_SHOULDER),
    "torso": (L_SHOULDER, R_SHOULDER, L_HIP, R_HIP),
    "left_shoulder": (L_SHOULDER,),
    "left_elbow": (L_ELBOW,),
    "left_hand": (L_WRIST, L_INDEX, L_PINKY),
    "right_shoulder": (R_SHOULDER,),
    "right_elbow": (R_ELBOW,),
    "right_hand": (R_WRIST, R_INDEX, R_PINKY),
    "left_hip": (L_HIP,),
    "left_knee": (L_KNEE,),
    "left_foot": (L_ANKLE,),
    "right_hip": (R_HIP,),
    "right_knee": (R_KNEE,),
    "right_foot": (R_ANKLE,),
}


def _recipe_matrix() -> tuple[np.ndarray, np.ndarray]:
    """(15, 33) averaging weights and (15, 33) bool mask of the landmarks each joint uses."""
    weights = np.zeros((N_JOINTS, N_LANDMARKS))
    for j, name in enumerate(JOINTS):
        used = JOINT_RECIPE[name]
        weights[j, list(used)] = 1.0 / len(used)
    return weights, weights > 0


_WEIGHTS, _USED = _recipe_matrix()


def _mirror_permutation() -> np.ndarray:
    """Index permutation of the 33 landmarks that exchanges each left one with its right one.

    Eyes: 1-3 (left inner, left, left outer) <-> 4-6; from the ears (7, 8) to the foot
    tips (31, 32) every odd index is a left landmark and the next one its right twin.
    """
    perm = np.arange(N_LANDMARKS)
    perm[1:7] = [4, 5, 6, 1, 2, 3]
    perm[7::2], perm[8::2] = np.arange(8, N_LANDMARKS, 2), np.arange(7, N_LANDMARKS, 2)
    return perm


MIRROR = _mirror_permutation()


@dataclass(slots=True)
class Landmarks:
    """One person's landmarks from one picture: plain arrays in MediaPipe's conventions."""

    world: np.ndarray  # (33, 3) metres, origin between the hips, x right, y down, z away
    visibility: np.ndarray  # (33,) in [0, 1]
    image: np.ndarray  # (33, 2) pixels, x right, y down
    width: int
    height: int


def mirrored(marks: Landmarks) -> Landmarks:
    """The landmarks of the same person seen un-mirrored (undoes a selfie view)."""
    world = marks.world[MIRROR].copy()
    world[:, 0] *= -1.0
    image = marks.image[MIRROR].copy()
    image[:, 0] = marks.width - image[:, 0]
    return Landmarks(world, marks.visibility[MIRROR].copy(), image, marks.width, marks.height)


def hip_position(marks: Landmarks, fov_degrees: float = DEFAULT_FOV_DEGREES) -> np.ndarray:
    """Estimated (x, y, z) of the hip centre in poseapp's camera frame, metres.

    Weak perspective: the image coordinates of the torso and leg landmarks are fitted as
    ``centre + s * world_xy`` (s in pixels per metre, least squares), and the distance is
    ``focal / s`` with ``focal = (width / 2) / tan(fov / 2)``.
    """
    focal = (marks.width / 2.0) / math.tan(math.radians(fov_degrees) / 2.0)
    idx = np.array([L_SHOULDER, R_SHOULDER, L_HIP, R_HIP, L_KNEE, R_KNEE, L_ANKLE,
                    R_ANKLE, L_EAR, R_EAR])
    keep = idx[marks.visibility[idx] >= 0.5]
    if len(keep) < 3:
        keep = idx
    w = marks.world[keep, :2]
    p = marks.image[keep]
    wc = w - w.mean(axis=0)
    pc = p - p.mean(axis=0)
    denom = float((wc * wc).sum())
    scale = float((wc * pc).sum()) / denom if denom > 1e-9 else 0.0
    if not scale > 1e-6:
        scale = focal / 2.5  # degenerate fit: assume 2.5 m away
    centre = p.mean(axis=0) - scale * w.mean(axis=0)  # pixel where the world origin projects
    z = focal / scale
    x = (centre[0] - marks.width / 2.0) / scale
    y = -(centre[1] - marks.height / 2.0) / scale
    return np.array([x, y, z])


def to_joints(
    marks: Landmarks, mirror: bool = False, fov_degrees: float = DEFAULT_FOV_DEGREES
) -> tuple[np.ndarray, np.ndarray]:
    """MediaPipe landmarks -> ((15, 3) positions in poseapp's frame, (15,) confidences)."""
    if mirror:
        marks = mirrored(marks)
    body = _WEIGHTS @ marks.world
    body[:, 1] *= -1.0  # y down -> y up; x and z already point to the sensor's right and away
    pos = body + hip_position(marks, fov_degrees)
    vis = np.clip(marks.visibility, 0.0, 1.0)
    conf = np.where(_USED, vis[None, :], np.inf).min(axis=1)
    return pos, conf


__all__ = [
    "DEFAULT_FOV_DEGREES",
    "JOINT_RECIPE",
    "MIRROR",
    "N_LANDMARKS",
    "Landmarks",
    "hip_position",
    "mirrored",
    "to_joints",
]
