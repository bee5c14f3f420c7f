"""Frame sources: where live and recorded skeleton frames come from.

One ``--frames SOURCE`` syntax for teach, recognize and ``frames info`` (``open_source``):

==================  ============================================================================
``PATH``            a recording: ``.jsonl``, ``.jsonl.gz``, ``.parquet``, ``.npz`` (own ``t``)
``-``               JSON lines on stdin, header first: ``tracker | poseapp recognize --frames -``
``udp://HOST:PORT`` listen; one frame line per datagram (``udp://:PORT``: loopback)
``osc://HOST:PORT`` listen; ``/poseapp/frame`` user, 45 positions [, 60 quaternions] [, 15 conf]
``camera:N``        camera N through MediaPipe (``poseapp[camera]``)
``video:PATH``      a video file through MediaPipe (its own clock)
``sim[:SEED]``      the built-in simulator (steered by the TUI's keys)
==================  ============================================================================

Every source is an iterator of ``Frame`` with ``stats`` (received, malformed, oversized,
dropped), ``skipped`` (the first reasons), ``header``, ``live`` and ``close()``. Live sources
stamp frames on arrival with the session clock (``poseapp.clock``). Network sources bind the
loopback address unless a host is given.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from poseapp.clock import SessionClock
from poseapp.errors import DeviceUnavailable, InputError
from poseapp.sources.base import FrameSource, LiveSource, SourceStats

LOOPBACK = "127.0.0.1"
SCHEMES = ("udp", "osc")


class SourceError(InputError):
    """A ``--frames`` value that names no source poseapp can open."""


@dataclass(frozen=True, slots=True)
class SourceSpec:
    """A parsed ``--frames`` value."""

    kind: str  # "file", "stdin", "udp", "osc", "camera", "video", "sim"
    path: str | None = None
    host: str | None = None
    port: int | None = None
    index: int | None = None


def _host_port(rest: str, spec: str) -> tuple[str, int]:
    rest = rest.rstrip("/")
    if rest.startswith("["):  # [IPv6]:PORT
        host, sep, port = rest[1:].partition("]:")
    elif ":" in rest:
        host, sep, port = rest.rpartition(":")
    else:
        host, port = "", rest
    if not port.isdigit() or not 0 < int(port) < 65536:
        raise SourceError(f"{spec!r}: give a port number 1-65535, as in udp://127.0.0.1:9000")
    return host or LOOPBACK, int(port)


def parse_spec(spec: str) -> SourceSpec:
    """Parse a ``--frames`` value (no I/O; ``SourceError`` for a malformed one)."""
    text = spec.strip()
    if not text:
        raise SourceError("empty --frames value")
    if text == "-":
        return SourceSpec("stdin")
    scheme, sep, rest = text.partition("://")
    if sep and scheme.lower() in SCHEMES:
        host, port = _host_port(rest, spec)
        return SourceSpec(scheme.lower(), host=host, port=port)
    if sep:
        raise SourceError(f"{spec!r}: unknown scheme {scheme!r} (udp:// or osc://)")
    head, colon, tail = text.partition(":")
    if head == "camera":
        if colon and not tail.isdigit():
            raise SourceError(f"{spec!r}: camera:N needs a camera number, as in camera:0")
        return SourceSpec("camera", index=int(tail) if tail else 0)
    if head == "video" and colon:
        return SourceSpec("video", path=tail)
    if head == "sim":
        if colon and not tail.isdigit():
            raise SourceError(f"{spec!r}: sim:SEED needs a whole number")
        return SourceSpec("sim", index=int(tail) if tail else 0)
    return SourceSpec("file", path=text)


def _camera_module() -> Any:
    try:
        from poseapp.sources import camera
    except ImportError as exc:
        raise DeviceUnavailable(
            f"camera and video input are not available in this poseapp ({exc.msg}); "
            "install the extra: pip install 'poseapp[camera]'"
        ) from None
    return camera


def open_source(
    spec: str | SourceSpec, clock: SessionClock | None = None, mirror: bool = False
) -> Any:
    """Open a frame source; raises a one-line ``PoseappError`` when it cannot.

    ``clock``: the session clock live sources stamp frames with (default: the process's).
    ``mirror``: un-mirror a selfie camera view (camera and video only).
    """
    parsed = parse_spec(spec) if isinstance(spec, str) else spec
    if parsed.kind == "file":
        from poseapp.sources.files import FileSource

        return FileSource(Path(parsed.path or ""))
    if parsed.kind == "stdin":
        from poseapp.sources.lines import StdinSource

        return StdinSource(clock=clock).start()
    if parsed.kind == "udp":
        from poseapp.sources.lines import UdpSource

        return UdpSource(parsed.host or LOOPBACK, parsed.port or 0, clock=clock).start()
    if parsed.kind == "osc":
        from poseapp.sources.osc import OscSource

        return OscSource(parsed.host or LOOPBACK, parsed.port or 0, clock=clock).start()
    if parsed.kind == "sim":
        from poseapp.sources.simulated import SimSource

        return SimSource(seed=parsed.index or 0, clock=clock)
    camera = _camera_module()
    if parsed.kind == "camera":
        return camera.open_camera(parsed.index or 0, mirror=mirror, clock=clock)
    if not Path(parsed.path or "").is_file():
        raise SourceError(f"no such video file: {parsed.path}")
    return camera.VideoSource(parsed.path, mirror=mirror)


def source_stats(source: Any) -> dict[str, int]:
    """The four counters of any source (a camera source's own counters mapped onto them)."""
    stats = getattr(source, "stats", None)
    if isinstance(stats, SourceStats):
        return stats.as_dict()
    if stats is not None and hasattr(stats, "captured"):
        return {"received": stats.captured, "malformed": 0, "oversized": 0,
                "dropped": stats.dropped}
    return SourceStats().as_dict()


__all__ = [
    "FrameSource",
    "LiveSource",
    "SourceError",
    "SourceSpec",
    "SourceStats",
    "open_source",
    "parse_spec",
    "source_stats",
]
