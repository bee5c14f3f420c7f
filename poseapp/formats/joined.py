"""Several recordings of another format joined in time into one poseapp frame file.

Used by ``poseapp convert cad60`` and ``poseapp convert utkinect``: each input is read by
its format's reader (``read(path, label=, t0=, rate=, sides=, skipped=)``) and starts
``gap`` seconds after the previous one's last frame.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from poseapp.errors import InputError
from poseapp.formats.jsonl import FrameWriter
from poseapp.skeleton import FrameBatch

#: A text format's reader, as ``formats.cad60.read_cad60`` and ``formats.utkinect.read_utkinect``.
Reader = Callable[..., FrameBatch]


@dataclass(frozen=True, slots=True)
class JoinedInput:
    """What one input gave: its frames' time span (None when it gave none) and skipped lines."""

    path: Path
    label: str | None
    frames: int
    start: float | None
    end: float | None
    skipped: list[tuple[int, str]]


def write_joined(
    output: Path,
    inputs: Sequence[Path],
    labels: Sequence[str | None],
    read: Reader,
    *,
    rate: float,
    gap: float,
    sides: str,
    meta: dict[str, Any],
) -> list[JoinedInput]:
    """Write ``inputs`` (one label each) to the frame file ``output``, joined in time.

    An input that cannot be read raises ``InputError``; writing errors are ``OSError``.
    """
    t0 = 0.0
    parts: list[JoinedInput] = []
    with FrameWriter(output, meta=meta) as writer:
        for path, label in zip(inputs, labels, strict=True):
            skipped: list[tuple[int, str]] = []
            try:
                batch = read(path, label=label, t0=t0, rate=rate, sides=sides, skipped=skipped)
            except (OSError, UnicodeDecodeError) as exc:
                raise InputError(f"cannot read {path}: {exc}") from None
            writer.write_batch(batch)
            if len(batch):
                start, end = float(batch.t[0]), float(batch.t[-1])
                t0 = end + 1.0 / rate + gap
            else:
                start = end = None
            parts.append(JoinedInput(path, label, len(batch), start, end, skipped))
    return parts


__all__ = ["JoinedInput", "Reader", "write_joined"]
