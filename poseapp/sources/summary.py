"""What a frame file or source holds (``poseapp frames info``), read in a stream.

``summarise`` never holds all frames in memory: a file is read batch by batch, a live
source in chunks until it ends (or Ctrl+C). The summary is plain JSON-ready data.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from poseapp.learning.conventions import check_convention
from poseapp.skeleton import FrameBatch
from poseapp.sources import open_source, source_stats

#: Oriented frames the orientation convention is checked on.
CONVENTION_SAMPLE = 600
#: Frames of a live source gathered into one batch.
LIVE_CHUNK = 256


class _Tally:
    """Running counts over the batches of one file or source."""

    def __init__(self) -> None:
        self.frames = 0
        self.tracked = 0
        self.unlabelled = 0
        self.labels: dict[str, int] = {}
        self.users: dict[int, list[np.ndarray]] = {}
        self.sample: list[FrameBatch] = []  # the first oriented frames

    def add(self, batch: FrameBatch) -> None:
        have = sum(map(len, self.sample))
        if have < CONVENTION_SAMPLE:  # at most CONVENTION_SAMPLE frames (batches can be 65k)
            oriented = np.flatnonzero(batch.tracked & batch.has_orient)
            self.sample.append(batch.select(oriented[: CONVENTION_SAMPLE - have]))
        self.frames += len(batch)
        self.tracked += int(batch.tracked.sum())
        for user in np.unique(batch.user):
            self.users.setdefault(int(user), []).append(batch.t[batch.user == user])
        named = batch.labels[np.not_equal(batch.labels, None)]
        self.unlabelled += len(batch) - len(named)
        for label, count in zip(*np.unique(named.astype(str), return_counts=True), strict=True):
            self.labels[str(label)] = self.labels.get(str(label), 0) + int(count)


def _is_csv(path: Path) -> bool:
    return path.name.lower().endswith((".csv", ".csv.gz"))


def _user_times(t: np.ndarray) -> dict[str, Any]:
    steps = np.diff(t)
    steps = steps[steps > 0]
    rate = None
    if len(steps):
        # Mean of the regular steps: robust to pauses and to the rounding of t.
        median = np.median(steps)
        regular = steps[(steps > 0.5 * median) & (steps < 1.5 * median)]
        rate = float(1.0 / regular.mean())
    return {"frames": len(t), "start": float(t[0]), "end": float(t[-1]), "rate": rate}


def _read_live(source: Any, tally: _Tally) -> None:
    pending: list[Any] = []
    try:
        for frame in source:
            pending.append(frame)
            if len(pending) >= LIVE_CHUNK:
                tally.add(FrameBatch.from_frames(pending))
                pending = []
    except KeyboardInterrupt:
        pass
    tally.add(FrameBatch.from_frames(pending))


def summarise(
    path: Path | str, notice: Callable[[str], None] | None = None
) -> dict[str, Any]:
    """Frames, users, duration, rate, labels, skipped lines and orientation convention of a
    frame file (.jsonl, .jsonl.gz, .parquet, .npz, .csv) or a ``--frames`` source.

    ``notice`` is told when a network source starts listening (the wait may be long).
    Raises a one-line ``PoseappError`` for a source that cannot be opened or read.
    """
    tally = _Tally()
    header: dict[str, Any] = {}
    skipped: list[tuple[int, str]] = []
    stats: dict[str, int] | None = None
    if _is_csv(Path(path)):
        from poseapp.formats.csv import read_csv

        tally.add(read_csv(path))
        kind = "csv"
    else:
        source = open_source(str(path))
        header = source.header
        kind = getattr(source, "format", None) or source.kind
        try:
            if hasattr(source, "batches"):
                for batch in source.batches():
                    tally.add(batch)
            else:  # a live source: summarised in chunks until it ends (or Ctrl+C)
                if notice is not None and source.kind in ("udp", "osc"):
                    notice(f"listening on {source.description} (Ctrl+C to stop)")
                _read_live(source, tally)
        finally:
            source.close()
        skipped = source.skipped
        if source.live:
            stats = source_stats(source)

    per_user = {str(user): _user_times(np.concatenate(parts))
                for user, parts in sorted(tally.users.items())}
    starts = [info["start"] for info in per_user.values()]
    ends = [info["end"] for info in per_user.values()]
    rates = [info["rate"] for info in per_user.values() if info["rate"] is not None]
    summary: dict[str, Any] = {
        "path": str(path),
        "kind": kind,
        "header": header,
        "frames": tally.frames,
        "tracked": tally.tracked,
        "lost": tally.frames - tally.tracked,
        "users": per_user,
        "start": min(starts) if starts else None,
        "end": max(ends) if ends else None,
        "duration": (max(ends) - min(starts)) if starts else 0.0,
        "rate": float(np.median(rates)) if rates else None,
        "labels": dict(sorted(tally.labels.items())),
        "unlabelled": tally.unlabelled,
        "skipped": len(skipped),
        "skipped_lines": [[line, reason] for line, reason in skipped],
        "orientations": check_convention(FrameBatch.concat(tally.sample)).message,
    }
    if stats is not None:
        summary["source"] = stats
    return summary


__all__ = ["CONVENTION_SAMPLE", "summarise"]
