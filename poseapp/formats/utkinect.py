"""Import UTKinect-Action3D skeleton files (Xia, Chen, Aggarwal, CVPRW 2012).

One recording per file: 3 numbers per line (x y z, metres, sensor coordinates), 20 lines
per frame, in the Kinect for Windows SDK v1 joint order (:data:`UTK_JOINTS`). No joint
orientations, no confidences, no time stamps (the dataset's authors dropped frames, so the
spacing is unknown: ``t`` is the frame index at a nominal ``rate``).

Conversion into poseapp frames (positions only: ``orient`` is absent, confidence 1):

- Joints, 20 -> 15: head, neck = shoulder_center, torso = the middle of shoulder_center and
  hip_center (NITE's torso joint sits half-way up the trunk; the SDK's "spine" joint is just
  above the hips), shoulders, elbows, hands = hand (the SDK's wrists are dropped), hips,
  knees, feet = ankle (NITE's foot joint sits at the ankle; the SDK's foot is the toe end).
- Axes and sides, established from the data (all 200 files): y is up (the head is above the
  hips in every frame; the feet lie on a plane y = 0.006 z - 0.95, a level sensor about
  0.95 m above the floor); at the end of every sitDown recording the knees are nearer the
  sensor than the hips, so the people face the sensor, and in 99.7 % of all frames the
  joint named shoulder_left has the *smaller* x. In poseapp's frame (x to the sensor's right
  as it looks out) a person facing the sensor has their own left at the larger x. The
  SDK documents x as growing to the sensor's left and its names as the person's own sides,
  which explains the data: the default ``"mirror-x"`` negates x and keeps the names (as
  for CAD-60's NITE files). ``"swap"`` keeps x and exchanges the left/right names; ``"raw"``
  keeps the file as it is.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from poseapp.formats.cad60 import SIDES, SWAP_SIDES, Sides
from poseapp.skeleton import JOINT_INDEX, N_JOINTS, FrameBatch

UTK_JOINTS: tuple[str, ...] = (
    "hip_center", "spine", "shoulder_center", "head",
    "shoulder_left", "elbow_left", "wrist_left", "hand_left",
    "shoulder_right", "elbow_right", "wrist_right", "hand_right",
    "hip_left", "knee_left", "ankle_left", "foot_left",
    "hip_right", "knee_right", "ankle_right", "foot_right",
)
N_UTK = len(UTK_JOINTS)
_U = {name: i for i, name in enumerate(UTK_JOINTS)}

#: poseapp joint -> the SDK joint it is taken from (torso: see the module docstring).
JOINT_MAP: dict[str, str] = {
    "head": "head", "neck": "shoulder_center",
    "left_shoulder": "shoulder_left", "left_elbow": "elbow_left", "left_hand": "hand_left",
    "right_shoulder": "shoulder_right", "right_elbow": "elbow_right", "right_hand": "hand_right",
    "left_hip": "hip_left", "left_knee": "knee_left", "left_foot": "ankle_left",
    "right_hip": "hip_right", "right_knee": "knee_right", "right_foot": "ankle_right",
}
_DST = np.array([JOINT_INDEX[k] for k in JOINT_MAP])
_SRC = np.array([_U[v] for v in JOINT_MAP.values()])

#: What the header says about this sensor (``poseapp.formats.jsonl.sensor_of``).
SENSOR = {"kind": "kinect-sdk-v1", "gives_orientations": False}


def _read_values(path: Path, skipped: list[tuple[int, str]]) -> np.ndarray:
    """(n, 20, 3) of the complete, finite frames; other lines and frames go to ``skipped``."""
    rows: list[list[float]] = []
    numbers: list[int] = []
    with open(path, encoding="utf-8", errors="replace") as stream:
        for number, line in enumerate(stream, start=1):
            fields = line.split()
            if not fields:
                skipped.append((number, "empty line"))
                continue
            try:
                values = [float(v) for v in fields]
            except ValueError:
                skipped.append((number, "has a non-numeric value"))
                continue
            if len(values) != 3:
                skipped.append((number, f"has {len(values)} values, expected 3 (x y z)"))
                continue
            rows.append(values)
            numbers.append(number)
    n = len(rows) // N_UTK
    if len(rows) % N_UTK:
        skipped.append((numbers[n * N_UTK], f"last frame is incomplete "
                        f"({len(rows) % N_UTK} of {N_UTK} joint lines)"))
    if n == 0:
        return np.zeros((0, N_UTK, 3))
    frames = np.array(rows[: n * N_UTK]).reshape(n, N_UTK, 3)
    good = np.isfinite(frames).all(axis=(1, 2))
    for i in np.flatnonzero(~good):
        skipped.append((numbers[i * N_UTK], "frame has NaN or infinite values"))
    return frames[good]


def read_utkinect(
    path: str | Path,
    label: str | None = None,
    t0: float = 0.0,
    rate: float = 30.0,
    sides: Sides = "mirror-x",
    skipped: list[tuple[int, str]] | None = None,
) -> FrameBatch:
    """Read one UTKinect skeleton file into a position-only FrameBatch (labelled ``label``).

    Malformed lines are skipped; pass a list as ``skipped`` to receive ``(line, reason)``.
    Raises ``OSError`` for an unreadable file and ``ValueError`` for a bad ``sides``/``rate``.
    """
    if sides not in SIDES:
        raise ValueError(f"sides must be one of {SIDES}, not {sides!r}")
    if not rate > 0:
        raise ValueError(f"rate must be positive, not {rate}")
    notes: list[tuple[int, str]] = [] if skipped is None else skipped
    raw = _read_values(Path(path), notes)
    n = len(raw)
    pos = np.empty((n, N_JOINTS, 3))
    pos[:, _DST] = raw[:, _SRC]
    pos[:, JOINT_INDEX["torso"]] = 0.5 * (raw[:, _U["shoulder_center"]] + raw[:, _U["hip_center"]])
    if sides == "mirror-x":
        pos[:, :, 0] *= -1.0
    elif sides == "swap":
        pos = pos[:, SWAP_SIDES]
    labels = np.empty(n, dtype=object)
    labels[:] = label
    return FrameBatch(t=t0 + np.arange(n) / rate, user=np.ones(n, dtype=np.int64), pos=pos,
                      orient=None, conf=np.ones((n, N_JOINTS)), labels=labels)


__all__ = ["JOINT_MAP", "SENSOR", "UTK_JOINTS", "read_utkinect"]
