"""The value checks every frame reader applies (JSON Lines, CSV, CAD-60, live sources).

A frame is refused (its line skipped with the reason, or the file refused) when a value
is not a plausible measurement: not finite, a time or position beyond any real session
or room, a user id that is no small integer, a confidence outside [0, 1], a quaternion of
(near) zero or absurd norm, or a label outside the label alphabet (``poseapp.text``).
"""

from __future__ import annotations

import numpy as np

from poseapp.skeleton import JOINTS
from poseapp.text import label_problem, normalize_label

#: Largest |t| in seconds (a Unix time in the year 2286 is 1e10).
MAX_ABS_TIME = 1e10
#: Largest |coordinate| in metres: no depth camera or room is larger.
MAX_ABS_POSITION = 1e3
#: User ids are small non-negative integers (trackers number people from 0 or 1).
MAX_USER = 2**31 - 1
#: A quaternion with a norm below this is no rotation at all.
MIN_QUAT_NORM = 1e-6
#: A quaternion with a norm above this is garbage, not an unnormalised rotation.
MAX_QUAT_NORM = 1e6
#: Quaternions whose norm is off by more than this are normalised on reading.
QUAT_NORM_TOLERANCE = 1e-3


def frame_problems(
    t: np.ndarray, user: np.ndarray, pos: np.ndarray, orient: np.ndarray, conf: np.ndarray,
    oriented: np.ndarray | None = None,
) -> list[str | None]:
    """Per frame (leading axis) the first reason it is invalid, or None.

    ``user`` may be float (CSV) or int; ``orient`` is not modified (see ``normalize_quats``).
    Frames where ``oriented`` is False are position-only: their orientation block (NaN) is
    not checked.
    """
    n = len(t)
    if oriented is None:
        oriented = np.ones(n, dtype=bool)
    reasons: list[str | None] = [None] * n
    if n == 0:
        return reasons
    with np.errstate(invalid="ignore", over="ignore"):
        finite_user = np.isfinite(user) if user.dtype.kind == "f" else np.ones(n, dtype=bool)
        user_int = finite_user & (user == np.round(user)) if user.dtype.kind == "f" else finite_user
        norms = np.sqrt(np.sum(np.square(orient), axis=2))
        checks = (
            (~np.isfinite(t), "'t' is not a finite number"),
            (np.abs(t) > MAX_ABS_TIME, f"'t' is beyond +-{MAX_ABS_TIME:g} s"),
            (~user_int | (user < 0) | (user > MAX_USER),
             f"'user' is not a non-negative integer (at most {MAX_USER})"),
            (~np.isfinite(pos).all(axis=(1, 2)), "'pos' has NaN or infinite values"),
            ((np.abs(pos) > MAX_ABS_POSITION).any(axis=(1, 2)),
             f"'pos' has a coordinate beyond +-{MAX_ABS_POSITION:g} m"),
            (oriented & ~np.isfinite(orient).all(axis=(1, 2)),
             "'orient' has NaN or infinite values"),
            (~np.isfinite(conf).all(axis=1), "'conf' has NaN or infinite values"),
            (~((conf >= 0.0) & (conf <= 1.0)).all(axis=1), "'conf' has values outside [0, 1]"),
        )
        for bad, reason in checks:
            for i in np.flatnonzero(bad):
                if reasons[i] is None:
                    reasons[i] = reason
        small = oriented & ~(norms >= MIN_QUAT_NORM).all(axis=1)
        large = oriented & ~(norms <= MAX_QUAT_NORM).all(axis=1)
    for i in np.flatnonzero(small | large):
        if reasons[i] is None:
            if small[i]:
                joint = JOINTS[int(np.nanargmin(np.where(np.isnan(norms[i]), np.inf, norms[i])))]
                reasons[i] = f"'orient' of {joint} is a quaternion of zero norm"
            else:
                joint = JOINTS[int(np.argmax(np.where(np.isnan(norms[i]), -np.inf, norms[i])))]
                reasons[i] = f"'orient' of {joint} has a norm above {MAX_QUAT_NORM:g}"
    return reasons


def normalize_quats(orient: np.ndarray) -> None:
    """Normalise in place every quaternion whose norm is off by more than the tolerance."""
    norms = np.linalg.norm(orient, axis=-1)
    with np.errstate(invalid="ignore"):
        off = np.abs(norms - 1.0) > QUAT_NORM_TOLERANCE  # NaN (position-only): False
    if off.any():
        orient[off] /= norms[off][..., None]


def label_or_reason(value: object) -> tuple[str | None, str | None]:
    """(normalised label, None) for a valid label or None; (None, reason) otherwise."""
    if value is None:
        return None, None
    if not isinstance(value, str):
        return None, "'label' is not a string or null"
    label = normalize_label(value)
    problem = label_problem(label)
    return (None, problem) if problem else (label, None)


__all__ = [
    "MAX_ABS_POSITION",
    "MAX_ABS_TIME",
    "MAX_QUAT_NORM",
    "MAX_USER",
    "MIN_QUAT_NORM",
    "QUAT_NORM_TOLERANCE",
    "frame_problems",
    "label_or_reason",
    "normalize_quats",
]
