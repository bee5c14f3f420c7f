"""One session clock: monotonic seconds since the session started, shared by every live input.

Live frame sources (stdin, UDP, OSC, camera) stamp each frame with ``clock.now()`` on
arrival, and the microphone path stamps its audio on the same clock (from the time of its
first sample, via ``clock.at(monotonic_reading)``), so a label spoken at session time T
labels the frames from T + settle. Files keep their own ``t``.

A front end makes one ``SessionClock`` per session and hands it to the frame source and the
audio capture; code that is given none uses ``shared_clock()``, one per process.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable


class SessionClock:
    """Seconds since ``origin`` on a monotonic time source (``time.monotonic`` by default)."""

    __slots__ = ("origin", "_time")

    def __init__(
        self, origin: float | None = None, time_fn: Callable[[], float] = time.monotonic
    ) -> None:
        self._time = time_fn
        self.origin = time_fn() if origin is None else float(origin)

    def now(self) -> float:
        """Session seconds now."""
        return self._time() - self.origin

    def at(self, monotonic_t: float) -> float:
        """Session seconds of a reading of the same time source (e.g. a device timestamp)."""
        return float(monotonic_t) - self.origin

    def monotonic(self, session_t: float) -> float:
        """The time-source reading of a session time (for sleeping until it)."""
        return float(session_t) + self.origin

    def __repr__(self) -> str:
        return f"SessionClock(now={self.now():.3f})"


_shared: SessionClock | None = None
_lock = threading.Lock()


def shared_clock() -> SessionClock:
    """The process's default session clock, started on first use."""
    global _shared
    with _lock:
        if _shared is None:
            _shared = SessionClock()
        return _shared


__all__ = ["SessionClock", "shared_clock"]
