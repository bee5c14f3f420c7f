"""Skeletons as OSC messages on UDP (``osc://HOST:PORT``), parsed by python-osc.

Address ``/poseapp/frame``, arguments: the user (an integer), 45 position floats (the 15
joints' x, y, z in metres, in ``poseapp.skeleton.JOINTS`` order), then optionally 60
quaternion floats (x, y, z, w per joint) and 15 confidences. Accepted lengths: 46 (positions
only, confidence 1), 61 (positions and confidences), 106 (with orientations) and 121 (all).
Bundles (nested too) are unpacked; every message is stamped with the session clock when its
packet arrived (OSC time tags are not used). Packets that python-osc cannot parse, other
addresses and messages with wrong arguments are counted as malformed and skipped.
"""

from __future__ import annotations

import math

import numpy as np

from poseapp.clock import SessionClock
from poseapp.formats.jsonl import MIN_QUAT_NORM
from poseapp.skeleton import N_JOINTS, Frame
from poseapp.sources.base import MAX_DATAGRAM, LiveSource
from poseapp.sources.lines import DatagramListener

FRAME_ADDRESS = "/poseapp/frame"
_P, _Q, _C = 3 * N_JOINTS, 4 * N_JOINTS, N_JOINTS
#: Argument counts after the user: positions [+ orientations] [+ confidences].
_LAYOUTS = {_P: (False, False), _P + _C: (False, True), _P + _Q: (True, False),
            _P + _Q + _C: (True, True)}


def frame_from_args(args: list | tuple, t: float) -> Frame | str:
    """A Frame from ``/poseapp/frame`` arguments, or the reason it is not one."""
    if not args:
        return "no arguments (expected user, 45 positions, ...)"
    user, values = args[0], args[1:]
    if isinstance(user, float) and user.is_integer():
        user = int(user)
    if isinstance(user, bool) or not isinstance(user, int) or user < 0:
        return "the first argument (user) is not a non-negative integer"
    layout = _LAYOUTS.get(len(values))
    if layout is None:
        return f"{len(values)} values after the user; expected 45, 60, 105 or 120"
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return "non-numeric values"
    arr = np.asarray(values, dtype=np.float64)
    if not np.isfinite(arr).all():
        return "NaN or infinite values"
    has_orient, has_conf = layout
    pos = arr[:_P].reshape(N_JOINTS, 3)
    orient = None
    if has_orient:
        orient = arr[_P : _P + _Q].reshape(N_JOINTS, 4)
        norms = np.linalg.norm(orient, axis=1)
        if (norms < MIN_QUAT_NORM).any():
            return "a quaternion of zero norm"
        orient = orient / norms[:, None]
    conf = arr[-_C:] if has_conf else np.ones(N_JOINTS)
    if ((conf < 0) | (conf > 1)).any():
        return "confidences outside [0, 1]"
    return Frame(t=t, user=user, pos=pos, orient=orient, conf=conf)  # type: ignore[arg-type]


class OscSource(DatagramListener, LiveSource):
    """Listen for ``/poseapp/frame`` messages (and bundles of them) on a UDP port."""

    kind = "osc"

    def __init__(
        self, host: str, port: int, clock: SessionClock | None = None,
        max_datagram: int = MAX_DATAGRAM,
    ) -> None:
        from pythonosc.osc_packet import OscPacket, ParseError

        super().__init__(f"osc://{host}:{port}", clock)
        self._packet, self._parse_error = OscPacket, ParseError
        self._listen(host, port, max_datagram)

    def _receive(self) -> bool:
        got = self._next_datagram()
        if got is None:
            return False
        data, arrived = got
        self.stats.received += 1
        if len(data) > self.max_datagram:
            self.skip(self._number, f"packet over {self.max_datagram} bytes", oversized=True)
            return True
        try:
            messages = self._packet(data).messages
        except self._parse_error as exc:
            self.skip(self._number, f"not an OSC packet ({exc})")
            return True
        for timed in messages:
            message = timed.message
            if message.address != FRAME_ADDRESS:
                self.skip(self._number, f"address {message.address!r} is not {FRAME_ADDRESS}")
                continue
            frame = frame_from_args(message.params, arrived)
            if isinstance(frame, str):
                self.skip(self._number, frame)
            else:
                self._deliver(frame)
        return True


def frame_args(frame: Frame, orientations: bool = True) -> list:
    """The ``/poseapp/frame`` arguments of a frame (for senders and tests)."""
    values: list = [int(frame.user), *np.asarray(frame.pos, dtype=float).ravel().tolist()]
    orient = frame.orient
    if orientations and orient is not None and not math.isnan(float(np.asarray(orient).flat[3])):
        values += np.asarray(orient, dtype=float).ravel().tolist()
    values += np.asarray(frame.conf, dtype=float).ravel().tolist()
    return values


__all__ = ["FRAME_ADDRESS", "OscSource", "frame_args", "frame_from_args"]
