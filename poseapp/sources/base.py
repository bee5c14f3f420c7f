"""The frame source interface: an iterator of Frame plus counters, and the live-source engine.

Every source (file, stdin, UDP, OSC, camera, simulator) is iterated for its frames and says
what it saw in ``stats``: ``received`` (frames, lines or packets that arrived), ``malformed``
(lines or packets that were not a valid frame: skipped, never fatal), ``oversized``
(datagrams over 64 KiB) and ``dropped`` (valid frames thrown away because the consumer fell
behind: the newest frame wins). The first few reasons are kept in ``skipped`` as
``(number, reason)`` pairs (line number for a stream or file, packet number for a socket).

Live sources run a receiver thread that stamps each frame on arrival with the session clock
(:mod:`poseapp.clock`) and hands it over through a bounded queue; iteration waits at most
``POLL_SECONDS`` at a time, so Ctrl+C reaches the main thread at once, and ``close()`` (or
leaving the ``with`` block, or the end of the stream) stops the thread. ``due(now)`` returns
what has arrived without waiting (the TUI's frame pump).
"""

from __future__ import annotations

import contextlib
import queue
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from poseapp.clock import SessionClock, shared_clock
from poseapp.skeleton import Frame

#: Frames a live source holds for a slow consumer before the oldest is dropped (~10 s of 6
#: people at 30 frames/s).
QUEUE_FRAMES = 2048
#: The longest a live iteration waits for a frame before checking for Ctrl+C / close().
POLL_SECONDS = 0.1
#: Reasons kept in ``skipped`` (the counters go on counting).
KEEP_SKIPPED = 1000
#: The largest datagram a network source accepts.
MAX_DATAGRAM = 65536


@dataclass(slots=True)
class SourceStats:
    """What a source saw: counters for the screen, the JSON summary and the logs."""

    received: int = 0
    malformed: int = 0
    oversized: int = 0
    dropped: int = 0

    def as_dict(self) -> dict[str, int]:
        return {
            "received": self.received,
            "malformed": self.malformed,
            "oversized": self.oversized,
            "dropped": self.dropped,
        }

    def line(self) -> str:
        return (
            f"{self.received} received, {self.malformed} malformed, "
            f"{self.oversized} oversized, {self.dropped} dropped"
        )


class FrameSource:
    """Base of every source: iterate for frames; ``stats``, ``skipped``, ``header``, ``close``."""

    #: "file", "stdin", "udp", "osc", "camera", "video", "sim".
    kind = "file"
    #: Live sources stamp frames on the session clock; files keep their own t.
    live = False

    def __init__(self, description: str) -> None:
        self.description = description
        self.stats = SourceStats()
        self.skipped: list[tuple[int, str]] = []
        self.header: dict[str, Any] = {}

    def skip(self, number: int, reason: str, oversized: bool = False) -> None:
        """Count a malformed (or oversized) line or packet and keep its reason."""
        if oversized:
            self.stats.oversized += 1
        else:
            self.stats.malformed += 1
        if len(self.skipped) < KEEP_SKIPPED:
            self.skipped.append((number, reason))

    def __iter__(self) -> Iterator[Frame]:
        raise NotImplementedError

    def close(self) -> None:
        """Release the file, socket or thread (idempotent)."""

    def __enter__(self) -> FrameSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.description}: {self.stats.line()}>"


class LiveSource(FrameSource):
    """A source fed by a receiver thread; frames are stamped on arrival with ``clock``.

    Subclasses implement ``_receive()``: block for the next input, call ``self._deliver`` for
    every frame it holds, return False at the end of the stream. ``_wake()`` unblocks it for
    ``close()`` (closing a socket, say).
    """

    live = True

    def __init__(
        self, description: str, clock: SessionClock | None = None, queue_frames: int = QUEUE_FRAMES
    ) -> None:
        super().__init__(description)
        self.clock = clock or shared_clock()
        self.rate = 30.0  # for the TUI's pump; a live source releases frames as they come
        self.done = False
        self._queue: queue.Queue[Frame | None] = queue.Queue(maxsize=queue_frames)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: str | None = None

    # -- receiver side (its own thread) --

    def start(self) -> LiveSource:
        """Start receiving (called by ``open_source``; idempotent)."""
        if self._thread is None:
            self._thread = threading.Thread(
                target=self._run, name=f"poseapp-{self.kind}", daemon=True
            )
            self._thread.start()
        return self

    def _run(self) -> None:
        try:
            while not self._stop.is_set() and self._receive():
                pass
        except OSError as exc:
            if not self._stop.is_set():
                self.error = f"{self.description}: {exc.strerror or exc}"
        finally:
            self._put(None)

    def _receive(self) -> bool:
        raise NotImplementedError

    def _wake(self) -> None:
        """Unblock ``_receive`` so the thread sees the stop flag."""

    def _deliver(self, frame: Frame) -> None:
        """Hand a stamped frame over; a full queue drops its oldest frame (newest wins)."""
        self._put(frame)

    def _put(self, item: Frame | None) -> None:
        while True:
            try:
                self._queue.put_nowait(item)
                return
            except queue.Full:
                with contextlib.suppress(queue.Empty):
                    if self._queue.get_nowait() is not None:
                        self.stats.dropped += 1

    # -- consumer side --

    def __iter__(self) -> Iterator[Frame]:
        self.start()
        while not self.done:
            try:
                item = self._queue.get(timeout=POLL_SECONDS)
            except queue.Empty:
                continue
            if item is None:
                self.done = True
                break
            yield item

    def due(self, now: float | None = None, limit: int = 1000) -> list[Frame]:
        """The frames that have arrived, without waiting (``now`` is ignored: live frames are
        due when they come)."""
        self.start()
        out: list[Frame] = []
        while len(out) < limit and not self.done:
            try:
                item = self._queue.get_nowait()
            except queue.Empty:
                break
            if item is None:
                self.done = True
                break
            out.append(item)
        return out

    def close(self) -> None:
        if self._stop.is_set():
            return
        self._stop.set()
        self._wake()
        thread = self._thread
        if thread is not None and thread.is_alive() and thread is not threading.current_thread():
            thread.join(timeout=2.0)
        self.done = True
