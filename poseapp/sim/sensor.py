"""Where the simulated sensor stands, how it reports orientations: one scene, many sensors.

The simulator renders people for a level sensor 1 m above the floor at the origin
(``poseapp.sim.simulator``). :class:`Sensor` describes another placement and output and
:func:`observe` re-expresses frames in that sensor's coordinates:

- ``height`` (m above the floor), ``tilt_deg`` (+ = looking down), ``distance`` (m further
  back from the people, along the original line of sight) and ``offset`` (m to the original
  sensor's right): positions ``p' = T^T (p - s)`` and orientations ``R' = T^T R``, with the
  sensor at ``s`` and turned by ``T`` (a rotation about x);
- ``convention``: the joint-orientation convention it reports in
  (``poseapp.learning.conventions.CONVENTIONS``: nite, nite-mirrored, kinect-sdk, facing-180);
- ``orientations=False``: a position-only sensor (a camera, most public Kinect datasets).

Geometry only: the measurement noise, confidences and field of view stay those of the
original sensor (a tilted sensor that would lose the feet still reports them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from poseapp.skeleton import FrameBatch

#: The placement ``poseapp.sim.simulator`` renders for.
REFERENCE_HEIGHT = 1.0


@dataclass(frozen=True, slots=True)
class Sensor:
    """A sensor placement and output (defaults: the simulator's own sensor)."""

    height: float = REFERENCE_HEIGHT
    tilt_deg: float = 0.0
    distance: float = 0.0
    offset: float = 0.0
    convention: str = "nite"
    orientations: bool = True

    @property
    def is_reference(self) -> bool:
        return self == Sensor()

    def describe(self) -> str:
        parts = [f"height {self.height:.2f} m", f"tilt {self.tilt_deg:+.0f} deg"]
        if self.distance:
            parts.append(f"{self.distance:+.1f} m back")
        if self.offset:
            parts.append(f"{self.offset:+.1f} m aside")
        parts.append(self.convention if self.orientations else "no orientations")
        return ", ".join(parts)


def sensor_rotation(tilt_deg: float) -> np.ndarray:
    """The sensor's axes in the reference frame (columns), tilted down by ``tilt_deg``."""
    a = np.radians(tilt_deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def observe(batch: FrameBatch, sensor: Sensor) -> FrameBatch:
    """The frames as ``sensor`` reports them (see the module docstring)."""
    if sensor.is_reference:
        return batch
    from poseapp.learning.conventions import CONVENTIONS, from_nite
    from poseapp.learning.placement import rotate

    if sensor.convention not in CONVENTIONS:
        raise ValueError(f"unknown convention {sensor.convention!r}: one of "
                         f"{', '.join(CONVENTIONS)}")
    where = np.array([sensor.offset, sensor.height - REFERENCE_HEIGHT, -sensor.distance])
    moved = FrameBatch(t=batch.t, user=batch.user, pos=batch.pos - where, orient=batch.orient,
                       conf=batch.conf, labels=batch.labels)
    seen = rotate(moved, sensor_rotation(sensor.tilt_deg).T)
    if not sensor.orientations:
        return FrameBatch(t=seen.t, user=seen.user, pos=seen.pos, orient=None, conf=seen.conf,
                          labels=seen.labels)
    if sensor.convention != "nite":
        seen = from_nite(seen, sensor.convention)
    return seen


__all__ = ["REFERENCE_HEIGHT", "Sensor", "observe", "sensor_rotation"]
