"""The 15-joint skeleton model (OpenNI / ROS pi_tracker order), one frame and batches of frames.

Coordinates: camera frame in metres, x to the sensor's right as it looks out at the scene,
y up, z away from the sensor. "left"/"right" in joint names are the person's own sides.
Orientations are unit quaternions (x, y, z, w); confidences are in [0, 1].

Position-only frames. Most sources (cameras, most public Kinect datasets) give no joint
orientations. A :class:`Frame` then has ``orient = None``; in a :class:`FrameBatch` such a
frame's ``(15, 4)`` orientation block is all NaN (``FrameBatch.has_orient`` says which frames
have them). A NaN block rather than an optional array or a separate flag keeps every batch
computation one vectorised expression over the same shapes: features computed from a
missing orientation come out NaN, which the decision tree already routes as a missing
value, and concatenating or selecting mixed batches needs no special case.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

JOINTS: tuple[str, ...] = (
    "head",
    "neck",
    "torso",
    "left_shoulder",
    "left_elbow",
    "left_hand",
    "right_shoulder",
    "right_elbow",
    "right_hand",
    "left_hip",
    "left_knee",
    "left_foot",
    "right_hip",
    "right_knee",
    "right_foot",
)
N_JOINTS = len(JOINTS)
JOINT_INDEX: dict[str, int] = {name: i for i, name in enumerate(JOINTS)}
TORSO = JOINT_INDEX["torso"]

#: A frame whose torso confidence is at or below this is "tracking lost" and never used.
TRACKING_LOST_CONF = 0.0

IDENTITY_QUAT = np.array([0.0, 0.0, 0.0, 1.0])


def no_orientations(n: int) -> np.ndarray:
    """The orientation array ``(n, 15, 4)`` of ``n`` position-only frames (all NaN)."""
    return np.full((n, N_JOINTS, 4), np.nan)


_NO_ORIENT = no_orientations(1)[0]


@dataclass(slots=True)
class Frame:
    """One skeleton of one user at time ``t`` (seconds on the session clock)."""

    t: float
    user: int
    pos: np.ndarray  # (15, 3) metres
    orient: np.ndarray | None  # (15, 4) quaternions x, y, z, w; None: positions only
    conf: np.ndarray  # (15,) in [0, 1]
    label: str | None = None

    @property
    def tracked(self) -> bool:
        """False when the tracker has lost this user (torso confidence is zero)."""
        return bool(self.conf[TORSO] > TRACKING_LOST_CONF)


@dataclass(slots=True)
class FrameBatch:
    """Many frames as column arrays; the form every whole-file computation uses."""

    t: np.ndarray  # (n,) float64
    user: np.ndarray  # (n,) int64
    pos: np.ndarray  # (n, 15, 3) float64
    orient: np.ndarray  # (n, 15, 4) float64; all NaN for a frame without orientations
    conf: np.ndarray  # (n, 15) float64
    labels: np.ndarray = field(default=None)  # type: ignore[assignment]  # (n,) object: str or None

    def __post_init__(self) -> None:
        n = len(self.t)
        if self.orient is None:
            self.orient = no_orientations(n)
        if self.labels is None:
            self.labels = np.full(n, None, dtype=object)
        for name, arr, shape in (
            ("user", self.user, (n,)),
            ("pos", self.pos, (n, N_JOINTS, 3)),
            ("orient", self.orient, (n, N_JOINTS, 4)),
            ("conf", self.conf, (n, N_JOINTS)),
            ("labels", self.labels, (n,)),
        ):
            if arr.shape != shape:
                raise ValueError(f"FrameBatch.{name} has shape {arr.shape}, expected {shape}")

    def __len__(self) -> int:
        return len(self.t)

    @property
    def tracked(self) -> np.ndarray:
        """Boolean mask: frames where the tracker still has the user."""
        return self.conf[:, TORSO] > TRACKING_LOST_CONF

    @property
    def has_orient(self) -> np.ndarray:
        """Boolean mask: frames that carry joint orientations (not position-only)."""
        return ~np.isnan(self.orient[:, :, 3]).all(axis=1)

    @classmethod
    def empty(cls) -> FrameBatch:
        return cls(
            t=np.zeros(0),
            user=np.zeros(0, dtype=np.int64),
            pos=np.zeros((0, N_JOINTS, 3)),
            orient=np.zeros((0, N_JOINTS, 4)),
            conf=np.zeros((0, N_JOINTS)),
        )

    @classmethod
    def from_frames(cls, frames: Iterable[Frame]) -> FrameBatch:
        frames = list(frames)
        if not frames:
            return cls.empty()
        return cls(
            t=np.array([f.t for f in frames], dtype=np.float64),
            user=np.array([f.user for f in frames], dtype=np.int64),
            pos=np.stack([f.pos for f in frames]).astype(np.float64, copy=False),
            orient=np.stack([_NO_ORIENT if f.orient is None else f.orient for f in frames]
                            ).astype(np.float64, copy=False),
            conf=np.stack([f.conf for f in frames]).astype(np.float64, copy=False),
            labels=np.array([f.label for f in frames], dtype=object),
        )

    @classmethod
    def concat(cls, batches: Sequence[FrameBatch]) -> FrameBatch:
        batches = [b for b in batches if len(b)]
        if not batches:
            return cls.empty()
        return cls(
            t=np.concatenate([b.t for b in batches]),
            user=np.concatenate([b.user for b in batches]),
            pos=np.concatenate([b.pos for b in batches]),
            orient=np.concatenate([b.orient for b in batches]),
            conf=np.concatenate([b.conf for b in batches]),
            labels=np.concatenate([b.labels for b in batches]),
        )

    def select(self, index: np.ndarray | slice) -> FrameBatch:
        """A new batch of the frames picked by a boolean mask, index array or slice."""
        return FrameBatch(
            t=self.t[index],
            user=self.user[index],
            pos=self.pos[index],
            orient=self.orient[index],
            conf=self.conf[index],
            labels=self.labels[index],
        )

    def frame(self, i: int) -> Frame:
        orient = self.orient[i]
        return Frame(
            t=float(self.t[i]),
            user=int(self.user[i]),
            pos=self.pos[i],
            orient=None if np.isnan(orient[:, 3]).all() else orient,
            conf=self.conf[i],
            label=self.labels[i],
        )

    def __iter__(self):
        for i in range(len(self)):
            yield self.frame(i)
