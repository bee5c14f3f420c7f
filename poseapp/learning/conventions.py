"""Joint-orientation conventions: recognise a source's, convert it to NITE's, say so in a line.

poseapp's frames use NITE's convention (``poseapp.sim.body``): a joint's quaternion is the
rotation ``R`` of its local frame in the camera frame; the identity is the T-pose facing the
sensor; the torso's local x is the person's left and y is up; an arm's bone lies along local
+x (left) or -x (right), a leg's along -y. Other sources differ. A convention is written here
as ``R' = W R D_j``: ``W`` acts on the world side (a mirrored world, another world frame),
``D_j`` on joint j's local axes (another bone axis):

``nite``           the reference (``W = D = I``).
``nite-mirrored``  NITE's mirror mode seen through un-mirrored positions: ``S R S``,
                   ``S = diag(-1, 1, 1)``.
``kinect-sdk``     every bone along its local +y (the Kinect SDK's bone orientations):
                   ``D`` turns the arms' x and the legs' -y onto +y.
``facing-180``     a person facing the sensor reads 180 degrees of yaw: ``R R_y(180)``.

:func:`check_convention` compares, over a stretch of frames, each oriented joint's axes with
the bones the positions show (the test of ``tests/unit/test_sim.py``): for every candidate it
undoes the candidate and scores how well the bone axes then point along the bones (mean
cosine, 1 = perfect). A mirror is seen when the arms are away from the body's midline (it
leaves a hanging arm's direction alone), so the check wants a few seconds of movement.
:func:`to_nite` converts. Hands and feet carry no orientation in NITE and are left alone.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from poseapp.sim.body import BONE_AXES, NO_ORIENTATION, matrix_to_quat, quat_to_matrix
from poseapp.skeleton import JOINT_INDEX, N_JOINTS, Frame, FrameBatch

_J = JOINT_INDEX
_S = np.diag([-1.0, 1.0, 1.0])
_RZ_M90 = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # e_y -> e_x
_RZ_P90 = _RZ_M90.T  # e_y -> -e_x
_RZ_180 = np.diag([-1.0, -1.0, 1.0])  # e_y -> -e_y
_RY_180 = np.diag([-1.0, 1.0, -1.0])


def _local(per_joint: dict[str, np.ndarray]) -> np.ndarray:
    d = np.tile(np.eye(3), (N_JOINTS, 1, 1))
    for name, m in per_joint.items():
        d[_J[name]] = m
    return d


#: name -> (W, D per joint (15, 3, 3)): the source's R' = W R D_j.
CONVENTIONS: dict[str, tuple[np.ndarray, np.ndarray]] = {
    "nite": (np.eye(3), _local({})),
    "nite-mirrored": (_S, np.tile(_S, (N_JOINTS, 1, 1))),
    "kinect-sdk": (np.eye(3), _local({
        "left_shoulder": _RZ_M90, "left_elbow": _RZ_M90,
        "right_shoulder": _RZ_P90, "right_elbow": _RZ_P90,
        "left_hip": _RZ_180, "left_knee": _RZ_180, "right_hip": _RZ_180, "right_knee": _RZ_180,
    })),
    "facing-180": (np.eye(3), np.tile(_RY_180, (N_JOINTS, 1, 1))),
}
for _w, _d in CONVENTIONS.values():
    _d[list(NO_ORIENTATION)] = np.eye(3)

#: Below this agreement no convention is recognised.
MIN_AGREEMENT = 0.8
#: The best convention must beat NITE's own agreement by this to be called another one.
MIN_LEAD = 0.05


def from_nite(batch: FrameBatch, convention: str) -> FrameBatch:
    """The batch's NITE orientations written in ``convention`` (what such a source sends)."""
    return _transform(batch, *CONVENTIONS[convention], inverse=False)


def to_nite(batch: FrameBatch, convention: str) -> FrameBatch:
    """Orientations of a ``convention`` source converted to NITE's."""
    return _transform(batch, *CONVENTIONS[convention], inverse=True)


def _transform(batch: FrameBatch, w: np.ndarray, d: np.ndarray, inverse: bool) -> FrameBatch:
    orient = batch.orient.copy()
    have = np.isfinite(orient).all(axis=(1, 2))
    if have.any():
        r = quat_to_matrix(orient[have])
        if inverse:  # R = W^T R' D^T (all of them orthogonal)
            w, d = w.T, d.transpose(0, 2, 1)
        r = np.einsum("ij,nljk,lkm->nlim", w, r, d, optimize=True)
        q = matrix_to_quat(r)
        q[:, list(NO_ORIENTATION)] = orient[have][:, list(NO_ORIENTATION)]
        orient[have] = q
    return FrameBatch(t=batch.t, user=batch.user, pos=batch.pos, orient=orient, conf=batch.conf,
                      labels=batch.labels)


def _agreement(batch: FrameBatch) -> float:
    """Mean cosine between NITE bone axes (from the orientations) and the bones (positions)."""
    r = quat_to_matrix(batch.orient)
    cosines = []
    for joint, child, axis in BONE_AXES:
        bone = batch.pos[:, child] - batch.pos[:, joint]
        bone = bone / np.linalg.norm(bone, axis=1, keepdims=True)
        along = r[:, joint] @ np.asarray(axis)
        cosines.append(np.einsum("ni,ni->n", along, bone))
    # the torso's local x is the person's left: from the right shoulder to the left one
    lateral = batch.pos[:, _J["left_shoulder"]] - batch.pos[:, _J["right_shoulder"]]
    lateral = lateral / np.linalg.norm(lateral, axis=1, keepdims=True)
    cosines.append(np.einsum("ni,ni->n", r[:, _J["torso"], :, 0], lateral))
    values = np.concatenate(cosines)
    values = values[np.isfinite(values)]
    return float(values.mean()) if len(values) else float("nan")


@dataclass(frozen=True)
class ConventionCheck:
    """The verdict on a stretch of frames: ``convention`` (None: unknown or no orientations),
    each candidate's agreement, and the one-line ``message`` to show."""

    convention: str | None
    agreement: dict[str, float] = field(default_factory=dict)
    message: str = ""

    @property
    def needs_fix(self) -> bool:
        return self.convention not in (None, "nite")


def check_convention(batch: FrameBatch) -> ConventionCheck:
    """Recognise the orientation convention of a stretch of frames (tracked, oriented ones)."""
    use = batch.select(batch.tracked & batch.has_orient)
    if len(use) == 0:
        return ConventionCheck(None, {}, "positions only: no joint orientations to check")
    scores = {name: _agreement(to_nite(use, name)) for name in CONVENTIONS}
    best = max(scores, key=lambda k: scores[k])
    shown = ", ".join(f"{k} {v:.2f}" for k, v in scores.items())
    if not scores[best] >= MIN_AGREEMENT:
        return ConventionCheck(None, scores, "joint orientations follow no known convention "
                               f"(agreement {shown}): the head's yaw is not used")
    if best == "nite" or scores[best] < scores["nite"] + MIN_LEAD:
        return ConventionCheck("nite", scores, "joint orientations follow NITE's convention")
    return ConventionCheck(best, scores, f"joint orientations follow the {best} convention "
                           f"(agreement {scores[best]:.2f}, NITE {scores['nite']:.2f}): "
                           "converted to NITE's")


def normalise(batch: FrameBatch) -> tuple[FrameBatch, ConventionCheck]:
    """Check a batch's convention and return it in NITE's (orientations dropped when no
    convention is recognised, so that no feature reads them the wrong way round)."""
    verdict = check_convention(batch)
    if verdict.needs_fix:
        return to_nite(batch, verdict.convention), verdict  # type: ignore[arg-type]
    if verdict.convention is None and batch.has_orient.any():
        return FrameBatch(t=batch.t, user=batch.user, pos=batch.pos, orient=None,
                          conf=batch.conf, labels=batch.labels), verdict
    return batch, verdict


class ConventionGuard:
    """A live source's convention check (the sessions use ``poseapp.learning.source_check``,
    which also levels and holds the first frames back): frames pass through unchanged
    (NITE assumed) until
    ``window`` tracked frames with orientations were seen; then the convention is decided
    once, ``verdict`` is set (its ``message`` is the line to show) and every later frame is
    converted to NITE's (or loses its orientations when no convention fits)."""

    def __init__(self, window: int = 60) -> None:
        self.window = window
        self.verdict: ConventionCheck | None = None
        self._seen: list[Frame] = []

    @property
    def worth_saying(self) -> bool:
        """True once the verdict is something other than "NITE" or "positions only"."""
        v = self.verdict
        return v is not None and (v.needs_fix or (v.convention is None and bool(v.agreement)))

    def __call__(self, frame: Frame) -> Frame:
        if self.verdict is None:
            if frame.orient is not None and frame.tracked:
                self._seen.append(frame)
                if len(self._seen) >= self.window:
                    self.verdict = check_convention(FrameBatch.from_frames(self._seen))
                    self._seen = []
            return frame
        if frame.orient is None or self.verdict.convention == "nite":
            return frame
        if self.verdict.convention is None:
            return Frame(frame.t, frame.user, frame.pos, None, frame.conf, frame.label)
        return to_nite(FrameBatch.from_frames([frame]), self.verdict.convention).frame(0)


__all__ = ["CONVENTIONS", "ConventionCheck", "ConventionGuard", "check_convention", "from_nite",
           "normalise", "to_nite"]
