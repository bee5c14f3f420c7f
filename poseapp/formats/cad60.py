"""Import CAD-60 / OpenNI-NITE skeleton text files (Cornell Activity Dataset, Sung et al. 2012).

One line per frame, comma separated, 171 values (and a trailing comma): the frame number,
then joints 1-11 with 14 values each (3x3 orientation matrix row-major, orientation
confidence, x, y, z in millimetres, position confidence), then joints 12-15 (hands, feet)
with 4 values each (x, y, z, position confidence). CAD-60 joint order: HEAD, NECK, TORSO,
L_SHOULDER, L_ELBOW, R_SHOULDER, R_ELBOW, L_HIP, L_KNEE, R_HIP, R_KNEE, L_HAND, R_HAND,
L_FOOT, R_FOOT.

Conversion into poseapp frames:

- millimetres -> metres; ``t = t0 + (frame_number - 1) / rate``; user 1.
- Orientation matrix -> quaternion (x, y, z, w) with scipy's ``Rotation.from_matrix``, which
  also returns the nearest rotation of a noisy, not quite orthonormal matrix. A matrix that
  is not a rotation at all (zero, determinant <= 0.5) gives the identity and counts as
  orientation confidence 0. Hands and feet have no orientation: identity quaternion.
- Confidence of a joint: ``position_conf * (1 + orientation_conf) / 2``: 1 when both are
  sure, 0.5 with a sure position but an unreliable orientation, 0 whenever the position
  is unknown (so a lost torso position means tracking lost). Hands and feet: position_conf.
- Sides (``sides=``): in the recordings a person facing the sensor (knees pointing at it
  when seated) has NITE's RIGHT_SHOULDER at larger x. In poseapp's frame (x to the sensor's
  right as it looks out) a person facing the sensor has their *left* side at larger x, so
  the raw data cannot be taken as it is. NITE's default (mirrored) mode explains it: x
  points to the sensor's left and the names are the person's own sides. The default
  ``"mirror-x"`` therefore negates x (and conjugates each rotation with the reflection:
  quaternion (x, -y, -z, w)) and keeps the names. ``"swap"`` instead keeps the geometry and
  exchanges the left/right names (right if the recording was unmirrored and NITE named
  image sides); ``"raw"`` keeps the file's numbers and names as they are.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import IO, Literal

import numpy as np

from poseapp.errors import InputError
from poseapp.formats.checks import MAX_ABS_POSITION, MAX_ABS_TIME, label_or_reason
from poseapp.skeleton import JOINT_INDEX, JOINTS, N_JOINTS, FrameBatch
from poseapp.text import LabelError, safe

CAD60_JOINTS: tuple[str, ...] = (
    "head",
    "neck",
    "torso",
    "left_shoulder",
    "left_elbow",
    "right_shoulder",
    "right_elbow",
    "left_hip",
    "left_knee",
    "right_hip",
    "right_knee",
    "left_hand",
    "right_hand",
    "left_foot",
    "right_foot",
)
N_ORIENTED = 11  # the first 11 CAD-60 joints carry an orientation matrix
N_VALUES = 1 + N_ORIENTED * 14 + (N_JOINTS - N_ORIENTED) * 4  # 171

Sides = Literal["mirror-x", "swap", "raw"]
SIDES: tuple[str, ...] = ("mirror-x", "swap", "raw")

#: Position in poseapp's JOINTS of each CAD-60 joint.
_TO_POSEAPP = np.array([JOINT_INDEX[name] for name in CAD60_JOINTS])


def _swap_name(name: str) -> str:
    if name.startswith("left_"):
        return "right_" + name[5:]
    if name.startswith("right_"):
        return "left_" + name[6:]
    return name


#: Index permutation that exchanges every left joint with its right counterpart.
SWAP_SIDES = np.array([JOINT_INDEX[_swap_name(name)] for name in JOINTS])


#: Longest line read (a frame is about 1.7 KB): longer ones are skipped unread.
MAX_LINE_CHARS = 1 << 16
#: Largest frame number (a year of frames at 30 fps).
MAX_FRAME_NUMBER = 10**9
#: Largest |coordinate| in millimetres (1 km, as ``formats.checks``).
MAX_ABS_MM = MAX_ABS_POSITION * 1000.0
#: Largest |entry| of an orientation matrix (a rotation's are within [-1, 1]; noise allowed).
MAX_ABS_MATRIX = 2.0

_ORIENTED = np.arange(N_ORIENTED)[:, None] * 14 + 1
_MATRIX_COLS = (_ORIENTED + np.arange(9)).ravel()
_CONF_COLS = np.concatenate([
    (_ORIENTED + 9).ravel(), (_ORIENTED + 13).ravel(),
    1 + N_ORIENTED * 14 + np.arange(N_JOINTS - N_ORIENTED) * 4 + 3,
])
_MM_COLS = np.concatenate([
    (_ORIENTED + np.arange(10, 13)).ravel(),
    (1 + N_ORIENTED * 14 + np.arange(N_JOINTS - N_ORIENTED)[:, None] * 4 + np.arange(3)).ravel(),
])


def _value_problem(values: np.ndarray) -> str | None:
    """Why a 171-value line is not a plausible frame, or None."""
    if (np.abs(values[_MM_COLS]) > MAX_ABS_MM).any():
        return f"has a position beyond +-{MAX_ABS_MM:g} mm"
    if (np.abs(values[_MATRIX_COLS]) > MAX_ABS_MATRIX).any():
        return f"has an orientation matrix entry beyond +-{MAX_ABS_MATRIX:g}"
    conf = values[_CONF_COLS]
    if ((conf < 0) | (conf > 1)).any():
        return "has a confidence outside [0, 1]"
    return None


def _lines(stream: IO[str]) -> Iterator[str]:
    """The lines, each at most ``MAX_LINE_CHARS`` (the rest of a longer line is dropped)."""
    while True:
        line = stream.readline(MAX_LINE_CHARS + 1)
        if not line:
            return
        if len(line) > MAX_LINE_CHARS and not line.endswith("\n"):
            while True:
                rest = stream.readline(MAX_LINE_CHARS)
                if not rest or rest.endswith("\n"):
                    break
        yield line


def _parse_lines(path: Path, skipped: list[tuple[int, str]]) -> tuple[np.ndarray, np.ndarray]:
    """(frame numbers, (n, 171) values) of the well-formed lines; the rest go to ``skipped``."""
    rows: list[np.ndarray] = []
    numbers: list[int] = []
    last = 0
    with open(path, encoding="utf-8", errors="replace") as stream:
        for line_number, line in enumerate(_lines(stream), start=1):
            if len(line) > MAX_LINE_CHARS:
                skipped.append((line_number, f"is longer than {MAX_LINE_CHARS} characters"))
                continue
            text = line.strip()
            if not text:
                skipped.append((line_number, "empty line"))
                continue
            fields = text.split(",")
            if fields[-1] == "":
                fields.pop()  # the trailing comma
            if len(fields) != N_VALUES:
                skipped.append((line_number, f"has {len(fields)} values, expected {N_VALUES}"))
                continue
            try:
                values = np.array(fields, dtype=np.float64)
            except ValueError:
                skipped.append((line_number, "has a non-numeric value"))
                continue
            if not np.isfinite(values).all():
                skipped.append((line_number, "has NaN or infinite values"))
                continue
            frame_number = values[0]
            if not 1 <= frame_number <= MAX_FRAME_NUMBER or frame_number != int(frame_number):
                skipped.append((line_number, f"frame number {safe(fields[0])[:40]} is not an "
                                f"integer in 1..{MAX_FRAME_NUMBER}"))
                continue
            problem = _value_problem(values)
            if problem is not None:
                skipped.append((line_number, problem))
                continue
            if frame_number <= last:
                skipped.append(
                    (line_number, f"frame number {int(frame_number)} does not increase (after {last})")
                )
                continue
            last = int(frame_number)
            numbers.append(last)
            rows.append(values)
    if not rows:
        return np.zeros(0, dtype=np.int64), np.zeros((0, N_VALUES))
    return np.array(numbers, dtype=np.int64), np.stack(rows)


def matrices_to_quaternions(matrices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(m, 3, 3) matrices -> ((m, 4) quaternions x, y, z, w; (m,) bool valid).

    Noisy matrices give their nearest rotation; non-rotations (det <= 0.5) give identity.
    """
    from scipy.spatial.transform import Rotation

    quats = np.tile(np.array([0.0, 0.0, 0.0, 1.0]), (len(matrices), 1))
    valid = np.linalg.det(matrices) > 0.5 if len(matrices) else np.zeros(0, dtype=bool)
    if valid.any():
        quats[valid] = Rotation.from_matrix(matrices[valid]).as_quat()
    # One sign per rotation (q and -q are the same): w >= 0.
    quats[quats[:, 3] < 0] *= -1.0
    return quats, valid


def read_cad60(
    path: str | Path,
    label: str | None = None,
    t0: float = 0.0,
    rate: float = 30.0,
    sides: Sides = "mirror-x",
    skipped: list[tuple[int, str]] | None = None,
) -> FrameBatch:
    """Read one CAD-60 skeleton file into a FrameBatch (all frames labelled ``label``).

    Lines that are not frames are skipped; pass a list as ``skipped`` to receive
    ``(line number, reason)`` for each. Raises ``FileNotFoundError``/``OSError`` for an
    unreadable file and ``InputError`` (a ``ValueError``) for a bad ``sides``, ``rate``,
    ``t0`` or ``label``.
    """
    if sides not in SIDES:
        raise InputError(f"sides must be one of {SIDES}, not {safe(sides)!r}")
    if not 0 < rate <= 10_000:
        raise InputError(f"rate must be positive (at most 10000 frames/s), not {rate}")
    if not abs(t0) <= MAX_ABS_TIME:
        raise InputError(f"t0 must be a finite time within +-{MAX_ABS_TIME:g} s, not {t0}")
    label, problem = label_or_reason(label)
    if problem is not None:
        raise LabelError(problem)
    path = Path(path)
    notes: list[tuple[int, str]] = [] if skipped is None else skipped
    frame_numbers, values = _parse_lines(path, notes)
    n = len(frame_numbers)
    if n == 0:
        return FrameBatch.empty()

    oriented = values[:, 1 : 1 + N_ORIENTED * 14].reshape(n, N_ORIENTED, 14)
    rest = values[:, 1 + N_ORIENTED * 14 :].reshape(n, N_JOINTS - N_ORIENTED, 4)
    pos_c = np.concatenate([oriented[:, :, 10:13], rest[:, :, 0:3]], axis=1) / 1000.0
    pos_conf = np.concatenate([oriented[:, :, 13], rest[:, :, 3]], axis=1)
    quats, valid = matrices_to_quaternions(oriented[:, :, 0:9].reshape(-1, 3, 3))
    quats = quats.reshape(n, N_ORIENTED, 4)
    orient_conf = np.where(valid.reshape(n, N_ORIENTED), oriented[:, :, 9], 0.0)
    orient_c = np.zeros((n, N_JOINTS, 4))
    orient_c[:, :, 3] = 1.0
    orient_c[:, :N_ORIENTED] = quats
    conf_c = pos_conf.copy()
    conf_c[:, :N_ORIENTED] = pos_conf[:, :N_ORIENTED] * (1.0 + orient_conf) / 2.0
    conf_c = np.clip(conf_c, 0.0, 1.0)

    pos = np.empty((n, N_JOINTS, 3))
    orient = np.empty((n, N_JOINTS, 4))
    conf = np.empty((n, N_JOINTS))
    pos[:, _TO_POSEAPP] = pos_c
    orient[:, _TO_POSEAPP] = orient_c
    conf[:, _TO_POSEAPP] = conf_c
    if sides == "mirror-x":
        pos[:, :, 0] *= -1.0
        orient[:, :, 1:3] *= -1.0  # S R S with S = diag(-1, 1, 1)
    elif sides == "swap":
        pos, orient, conf = pos[:, SWAP_SIDES], orient[:, SWAP_SIDES], conf[:, SWAP_SIDES]
    labels = np.empty(n, dtype=object)
    labels[:] = label
    return FrameBatch(
        t=t0 + (frame_numbers - 1) / rate,
        user=np.ones(n, dtype=np.int64),
        pos=pos,
        orient=orient,
        conf=conf,
        labels=labels,
    )


def read_activity_labels(path: str | Path) -> dict[str, str]:
    """CAD-60 ``activityLabel.txt``: recording id -> activity name."""
    labels: dict[str, str] = {}
    with open(path, encoding="utf-8", errors="replace") as stream:
        for line in stream:
            fields = [f.strip() for f in line.strip().split(",")]
            if len(fields) >= 2 and fields[0] and fields[1]:
                labels[fields[0]] = fields[1]
    return labels


__all__ = [
    "CAD60_JOINTS",
    "SIDES",
    "matrices_to_quaternions",
    "read_activity_labels",
    "read_cad60",
]
