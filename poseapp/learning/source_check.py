"""What a session does when a frame source starts: the convention check, then levelling.

Teach and recognize sessions (headless and TUI alike) pass every incoming frame through one
:class:`SourceCheck`. It holds back the frames from the first tracked one until it has seen
``window`` tracked frames (or ``max_wait`` seconds of the stream's own clock), decides once:

1. the orientation convention (``poseapp.learning.conventions.check_convention``): another
   known one is converted to NITE's, none that fits drops the orientations;
2. where up is (``poseapp.learning.placement.estimate_up``: the floor the feet cover, else
   the body's own up within 25 degrees of the camera's y): a sensor tilted by at least
   ``min_tilt_deg`` is levelled (positions and orientations rotated so that up is y);

then releases the held frames, converted, and converts every later frame the same way. Each
decision worth knowing is one line in ``notices`` (the session shows and logs it); a NITE,
level or position-only source gives none. Frames before the first tracked one carry no
person and pass at once. The frames' order is kept.

Why hold frames back rather than pass them raw until the verdict: a mirrored convention
swaps LOOKING_LEFT and LOOKING_RIGHT, and the first seconds of a teaching session would be
taught the wrong way round. The wait is 2 s at 30 frames/s, less than the teach session's
commit delay (3 s), so no label timing changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from poseapp.learning.conventions import ConventionCheck, check_convention, to_nite
from poseapp.learning.placement import estimate_up, levelling_rotation
from poseapp.skeleton import Frame, FrameBatch

#: Tracked frames the decision is made from (2 s at 30 frames/s).
WINDOW = 60
#: Seconds (stream clock) after the first tracked frame when the decision is made anyway.
MAX_WAIT = 2.0
#: A smaller estimated tilt is left alone (a person's own lean, a level sensor).
MIN_TILT_DEG = 5.0


@dataclass(frozen=True)
class SourceVerdict:
    """The decision: the convention check, the up direction (sensor coordinates) and how it
    was found (``floor`` / ``body`` / ``camera``), the tilt (degrees; + = looking down) and
    sideways roll, and whether frames are levelled."""

    convention: ConventionCheck
    up: tuple[float, float, float]
    how: str
    tilt_deg: float
    roll_deg: float
    levelled: bool
    notices: tuple[str, ...] = field(default=())


def _angles(up: np.ndarray) -> tuple[float, float]:
    """Tilt (+ = the sensor looks down) and roll (+ = turned clockwise as it looks out) of a
    sensor that sees gravity's up as ``up``."""
    tilt = math.degrees(math.atan2(-up[2], up[1]))
    roll = math.degrees(math.atan2(up[0], up[1]))
    return tilt, roll


def decide(batch: FrameBatch, min_tilt_deg: float = MIN_TILT_DEG) -> SourceVerdict:
    """The verdict on a stretch of frames (what :class:`SourceCheck` decides once)."""
    check = check_convention(batch)
    fixed = batch
    if check.needs_fix:
        fixed = to_nite(batch, check.convention)  # type: ignore[arg-type]
    up, how = estimate_up(fixed)
    tilt, roll = _angles(up)
    off = math.degrees(math.acos(max(-1.0, min(1.0, float(up[1])))))
    levelled = how != "camera" and off >= min_tilt_deg
    notices = []
    if check.needs_fix or (check.convention is None and check.agreement):
        notices.append(check.message)
    if levelled:
        parts = []
        if abs(tilt) >= 1.0:
            parts.append(f"tilted {abs(tilt):.0f} degrees {'down' if tilt > 0 else 'up'}")
        if abs(roll) >= 1.0:
            parts.append(f"rolled {abs(roll):.0f} degrees")
        where = "from the floor the feet cover" if how == "floor" else "from the body's own up"
        notices.append(f"the sensor is {' and '.join(parts) or 'not level'} (found {where}): "
                       "frames are levelled")
    return SourceVerdict(check, tuple(float(v) for v in up), how, tilt, roll, levelled,
                         tuple(notices))


def _quat(rotation: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(rotation).as_quat()


def _left_multiply(q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """r * q for one quaternion r and quaternions q (..., 4), (x, y, z, w)."""
    rx, ry, rz, rw = r
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack((rw * x + rx * w + ry * z - rz * y,
                     rw * y - rx * z + ry * w + rz * x,
                     rw * z + rx * y - ry * x + rz * w,
                     rw * w - rx * x - ry * y - rz * z), axis=-1)


class SourceCheck:
    """A live source's start: hold, decide once, convert (see the module docstring).

    ``check(frame)`` returns the frames ready now (none while holding back, several when the
    decision releases them); ``flush()`` at the end of the stream decides on what was held
    and returns it. ``verdict`` is None until the decision; ``notices`` collects the lines
    to show (the caller takes them: ``take_notices()``).
    """

    def __init__(self, window: int = WINDOW, max_wait: float = MAX_WAIT,
                 min_tilt_deg: float = MIN_TILT_DEG) -> None:
        self.window = window
        self.max_wait = max_wait
        self.min_tilt_deg = min_tilt_deg
        self.verdict: SourceVerdict | None = None
        self._held: list[Frame] = []
        self._tracked = 0
        self._first_t: float | None = None
        self._notices: list[str] = []
        self._rotation: np.ndarray | None = None
        self._quat: np.ndarray | None = None

    def __call__(self, frame: Frame) -> list[Frame]:
        if self.verdict is not None:
            return [self._convert(frame)]
        if self._first_t is None and not frame.tracked:
            return [frame]
        if self._first_t is None:
            self._first_t = float(frame.t)
        self._held.append(frame)
        self._tracked += int(frame.tracked)
        if self._tracked >= self.window or float(frame.t) - self._first_t >= self.max_wait:
            return self._decide()
        return []

    def flush(self) -> list[Frame]:
        """The end of the stream: decide on what was held (if undecided) and release it."""
        return self._decide() if self.verdict is None and self._held else []

    def take_notices(self) -> list[str]:
        notices, self._notices = self._notices, []
        return notices

    @property
    def holding(self) -> int:
        """Frames held back, waiting for the decision."""
        return len(self._held)

    def _decide(self) -> list[Frame]:
        held, self._held = self._held, []
        batch = FrameBatch.from_frames(held)
        self.verdict = decide(batch, self.min_tilt_deg)
        if self.verdict.levelled:
            self._rotation = levelling_rotation(np.array(self.verdict.up))
            self._quat = _quat(self._rotation)
        self._notices.extend(self.verdict.notices)
        return [self._convert(frame) for frame in held]

    def _convert(self, frame: Frame) -> Frame:
        verdict = self.verdict
        assert verdict is not None
        orient = frame.orient
        check = verdict.convention
        if orient is not None and check.convention != "nite":
            if check.convention is None:
                orient = None  # (positions only: nothing to drop either)
            else:
                orient = to_nite(FrameBatch.from_frames([frame]), check.convention).orient[0]
        pos = frame.pos
        if self._rotation is not None:
            pos = pos @ self._rotation.T
            if orient is not None:
                orient = _left_multiply(orient, self._quat)
        if pos is frame.pos and orient is frame.orient:
            return frame
        return Frame(frame.t, frame.user, pos, orient, frame.conf, frame.label)


__all__ = ["MAX_WAIT", "MIN_TILT_DEG", "WINDOW", "SourceCheck", "SourceVerdict", "decide"]
