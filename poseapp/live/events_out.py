"""Pose events out to a robot controller or patch (``--events-out udp://HOST:PORT|osc://...``).

- ``udp://HOST:PORT``: one JSON record per datagram, the very ``pose`` / ``lost`` records the
  headless front end prints (``poseapp.records``), UTF-8, no newline.
- ``osc://HOST:PORT`` (Wekinator-style): ``/poseapp/pose`` with ``user`` (int), ``label``
  (str), ``confidence`` (float), ``t`` (float, session seconds); ``/poseapp/lost`` with
  ``user``. Built with python-osc.

``send()`` never blocks the frame path: it puts the record in a bounded queue that a sender
thread empties; when the queue is full the oldest record is dropped (the newest pose is the
one a controller wants) and counted in ``stats.dropped``. Send errors (nobody listening on a
host that answers with ICMP, a full socket buffer) are counted, never raised. The default
host is the loopback address.
"""

from __future__ import annotations

import contextlib
import json
import queue
import socket
import threading
from dataclasses import dataclass
from typing import Any

from poseapp.errors import InputError

POSE_ADDRESS = "/poseapp/pose"
LOST_ADDRESS = "/poseapp/lost"
#: Records waiting for the sender thread before the oldest is dropped.
QUEUE_RECORDS = 256
#: Record kinds sent out (everything else the session reports stays local).
KINDS = ("pose", "lost")


class EventsOutError(InputError):
    """An ``--events-out`` value that is not udp://HOST:PORT or osc://HOST:PORT."""


@dataclass(slots=True)
class SinkStats:
    sent: int = 0
    dropped: int = 0
    errors: int = 0

    def as_dict(self) -> dict[str, int]:
        return {"sent": self.sent, "dropped": self.dropped, "errors": self.errors}


def _encode_udp(record: dict[str, Any]) -> list[bytes]:
    return [json.dumps(record, ensure_ascii=False, separators=(",", ":")).encode("utf-8")]


def _encode_osc(record: dict[str, Any]) -> list[bytes]:
    from pythonosc.osc_message_builder import OscMessageBuilder

    if record.get("event") == "lost":
        msg = OscMessageBuilder(LOST_ADDRESS)
        msg.add_arg(int(record["user"]))
    else:
        msg = OscMessageBuilder(POSE_ADDRESS)
        msg.add_arg(int(record["user"]))
        msg.add_arg(str(record.get("label") or ""))
        msg.add_arg(float(record.get("confidence") or 0.0))
        msg.add_arg(float(record.get("t") or 0.0))
    return [msg.build().dgram]


class EventSink:
    """Sends pose records to ``(host, port)`` from its own thread; see the module docstring."""

    def __init__(self, scheme: str, host: str, port: int, queue_records: int = QUEUE_RECORDS):
        if scheme not in ("udp", "osc"):
            raise EventsOutError(f"unknown events-out scheme {scheme!r}")
        self.scheme = scheme
        self.description = f"{scheme}://{host}:{port}"
        self.stats = SinkStats()
        self._encode = _encode_osc if scheme == "osc" else _encode_udp
        try:
            info = socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)[0]
        except socket.gaierror as exc:
            raise EventsOutError(f"--events-out {self.description}: {exc.strerror}") from None
        self._target = info[4]
        self._sock = socket.socket(info[0], socket.SOCK_DGRAM)
        self._queue: queue.Queue[dict[str, Any] | None] = queue.Queue(maxsize=queue_records)
        self._thread = threading.Thread(target=self._run, name="poseapp-events-out", daemon=True)
        self._closed = False
        self._thread.start()

    def send(self, record: dict[str, Any]) -> None:
        """Queue a record (only ``pose`` and ``lost`` go out); never blocks."""
        if self._closed or record.get("event") not in KINDS:
            return
        while True:
            try:
                self._queue.put_nowait(record)
                return
            except queue.Full:
                with contextlib.suppress(queue.Empty):
                    if self._queue.get_nowait() is not None:
                        self.stats.dropped += 1

    __call__ = send

    def _run(self) -> None:
        while True:
            record = self._queue.get()
            if record is None:
                return
            try:
                for packet in self._encode(record):
                    self._sock.sendto(packet, self._target)
                self.stats.sent += 1
            except (OSError, ValueError, TypeError):
                self.stats.errors += 1

    def close(self, timeout: float = 2.0) -> None:
        """Send what is queued (waiting at most ``timeout``), then stop (idempotent)."""
        if self._closed:
            return
        self._closed = True
        while True:
            try:
                self._queue.put(None, timeout=timeout)
                break
            except queue.Full:  # the sender is stuck: drop the oldest to make room
                with contextlib.suppress(queue.Empty):
                    self._queue.get_nowait()
                    self.stats.dropped += 1
        self._thread.join(timeout=timeout)
        self._sock.close()

    def __enter__(self) -> EventSink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_events_out(spec: str, queue_records: int = QUEUE_RECORDS) -> EventSink:
    """An EventSink for ``udp://HOST:PORT`` or ``osc://HOST:PORT`` (host default: loopback)."""
    from poseapp.sources import LOOPBACK, SourceError, parse_spec

    try:
        parsed = parse_spec(spec)
    except SourceError as exc:
        raise EventsOutError(f"--events-out: {exc}") from None
    if parsed.kind not in ("udp", "osc"):
        raise EventsOutError(f"--events-out {spec!r}: give udp://HOST:PORT or osc://HOST:PORT")
    return EventSink(parsed.kind, parsed.host or LOOPBACK, parsed.port or 0, queue_records)


__all__ = ["EventSink", "EventsOutError", "LOST_ADDRESS", "POSE_ADDRESS", "open_events_out"]
