"""JSON frame lines from a pipe (``-``: stdin) or UDP datagrams (``udp://HOST:PORT``).

Both carry the frame file's own lines (``poseapp.formats.jsonl``), validated by the same
code as a file. stdin starts with the header line (checked before the first frame, a bad one
is refused with one line); a UDP sender may send the header as a datagram (kept in
``header``, not counted as a frame) but need not. Each valid frame is stamped with the
session clock when its line or datagram arrived; the sender's own ``t`` is not used.
"""

from __future__ import annotations

import os
import socket
import sys
from typing import IO

from poseapp.clock import SessionClock
from poseapp.errors import DeviceUnavailable
from poseapp.formats.jsonl import FORMAT_NAME, FrameFileError, check_header, parse_lines
from poseapp.sources.base import MAX_DATAGRAM, LiveSource

#: Longest stdin line read at once; a longer one is counted as oversized and skipped.
MAX_LINE = MAX_DATAGRAM


class _LineFrames(LiveSource):
    """Shared by stdin and UDP: one raw frame line in, a stamped frame (or a count) out."""

    def _take(self, raw: bytes, number: int, arrived: float) -> None:
        self.stats.received += 1
        batch, skipped = parse_lines([raw], number)
        for line, reason in skipped:
            self.skip(line, reason)
        for i in range(len(batch)):
            frame = batch.frame(i)
            frame.t = arrived
            self._deliver(frame)


class _FdLines:
    """``readline(limit)`` over a file descriptor with ``os.read``: no buffered-object lock."""

    def __init__(self, fd: int) -> None:
        self._fd = fd
        self._buffer = bytearray()
        self._eof = False

    def readline(self, limit: int = -1) -> bytes:
        while True:
            end = self._buffer.find(b"\n")
            if end >= 0 and (limit < 0 or end < limit):
                return self._take(end + 1)
            if limit >= 0 and len(self._buffer) >= limit:
                return self._take(limit)
            if self._eof:
                return self._take(len(self._buffer))
            chunk = os.read(self._fd, 1 << 16)
            if not chunk:
                self._eof = True
            self._buffer += chunk

    def _take(self, n: int) -> bytes:
        line = bytes(self._buffer[:n])
        del self._buffer[:n]
        return line


class StdinSource(_LineFrames):
    """Frames as JSON lines on a binary stream (stdin by default), header first."""

    kind = "stdin"

    def __init__(self, stream: IO[bytes] | None = None, clock: SessionClock | None = None) -> None:
        super().__init__("stdin", clock)
        # Not sys.stdin.buffer: the receiver thread blocks in its readline, holding the
        # BufferedReader's lock, and an interpreter that exits then (STOP ends a session
        # while the tracker still writes) aborts with "could not acquire lock for <stdin>
        # at interpreter shutdown" (exit -6, measured). The file descriptor read without a
        # buffer object holds no lock.
        self._stream = stream if stream is not None else _FdLines(sys.stdin.fileno())
        self._number = 1
        first = self._stream.readline(MAX_LINE)
        try:
            self.header = check_header(first, "stdin")
        except FrameFileError as exc:
            raise FrameFileError(f"{exc} (the tracker must write the header line first)") from None

    def _receive(self) -> bool:
        raw = self._stream.readline(MAX_LINE)
        if not raw:
            return False
        arrived = self.clock.now()
        self._number += 1
        if len(raw) >= MAX_LINE and not raw.endswith(b"\n"):
            self.stats.received += 1
            self.skip(self._number, f"line longer than {MAX_LINE} bytes", oversized=True)
            while raw and not raw.endswith(b"\n"):  # discard the rest of that line
                raw = self._stream.readline(MAX_LINE)
            return bool(raw)
        if raw.strip():
            self._take(raw, self._number, arrived)
        return True


def bind_udp(host: str, port: int, what: str) -> socket.socket:
    """A UDP socket bound to (host, port) or a one-line DeviceUnavailable."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_DGRAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise DeviceUnavailable(f"cannot listen on {what}: {exc.strerror or exc}") from None
    return sock


class DatagramListener:
    """The UDP socket of a live source (``udp://``, ``osc://``): bound, read, woken to stop.

    Mixed into a :class:`LiveSource`: ``_next_datagram`` gives each datagram (one byte over
    ``max_datagram`` means oversized) with its arrival time on the session clock.
    """

    description: str
    clock: SessionClock

    def _listen(self, host: str, port: int, max_datagram: int) -> None:
        self.max_datagram = max_datagram
        self._sock = bind_udp(host, port, self.description)
        self.address = self._sock.getsockname()[:2]
        self._number = 0

    def _next_datagram(self) -> tuple[bytes, float] | None:
        """The next datagram and its arrival time, or None once the source is stopping."""
        data = self._sock.recv(self.max_datagram + 1)
        arrived = self.clock.now()
        if self._stop.is_set():  # type: ignore[attr-defined]
            return None
        self._number += 1
        return data, arrived

    def _wake(self) -> None:
        # A zero-length datagram to ourselves unblocks recv(); then the socket is closed.
        try:
            with socket.socket(self._sock.family, socket.SOCK_DGRAM) as poke:
                poke.sendto(b"", self.address)
        except OSError:
            pass

    def close(self) -> None:
        super().close()  # type: ignore[misc]
        self._sock.close()


class UdpSource(DatagramListener, _LineFrames):
    """One frame line per datagram on ``udp://HOST:PORT`` (loopback unless a host is given)."""

    kind = "udp"

    def __init__(
        self, host: str, port: int, clock: SessionClock | None = None,
        max_datagram: int = MAX_DATAGRAM,
    ) -> None:
        super().__init__(f"udp://{host}:{port}", clock)
        self._listen(host, port, max_datagram)

    def _receive(self) -> bool:
        got = self._next_datagram()
        if got is None:
            return False
        data, arrived = got
        if len(data) > self.max_datagram:
            self.stats.received += 1
            self.skip(self._number, f"datagram over {self.max_datagram} bytes", oversized=True)
            return True
        if data.lstrip().startswith(b'{"format"') and FORMAT_NAME.encode() in data:
            try:
                self.header = check_header(data, f"{self.description} packet {self._number}")
                return True
            except FrameFileError:
                pass  # not a header after all: counted as a malformed frame below
        for line in data.splitlines() or [b""]:
            self._take(line + b"\n", self._number, arrived)
        return True


__all__ = ["DatagramListener", "StdinSource", "UdpSource", "bind_udp"]
