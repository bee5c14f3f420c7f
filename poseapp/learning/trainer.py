"""Trainer: fuse timestamped skeleton frames with the labeler's commands into a dataset.

The timing rules live in :mod:`poseapp.learning.segments` (one implementation, also used for
the session's segment records); this module applies them live: ``StreamingTrainer`` writes
committed frames to a sink as soon as their label can no longer change. ``fuse`` and
``segments`` are re-exported for the whole-recording form.
"""

from __future__ import annotations

import dataclasses
from collections import Counter, deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from poseapp.events import Command
from poseapp.learning.segments import (
    DEFAULT_SETTLE,
    Drop,
    FusionReport,
    Segments,
    fuse,
    fusion_report,
    segments,
)
from poseapp.skeleton import TORSO, TRACKING_LOST_CONF, Frame

DEFAULT_HORIZON = 1.0

__all__ = [
    "DEFAULT_SETTLE", "Drop", "FusionReport", "Segments", "StreamingTrainer", "fuse",
    "fusion_report", "segments",
]


class FrameSink(Protocol):
    def write(self, frame: Frame, label: str) -> object: ...


SinkLike = FrameSink | Callable[[Frame, str], object]


@dataclass
class StreamingTrainer:
    """The same rules as :func:`fuse`, applied live.

    Feed frames (``add_frame``), speech starts (``speech_started``) and the labeler's commands
    (``add_command``) as they happen, and call ``advance(now)`` regularly. A frame is
    committed once its label can no longer change: it is older than ``now - horizon`` and
    older than any speech in progress. ``horizon`` must exceed the recognizer's delay in
    reporting a speech start (default 1 s, so a crash loses at most about a second).
    From ``speech_started(t)`` on, frames from ``t`` are held back until the utterance's
    command arrives (``add_command``) or the speech is dropped (``speech_discarded``: the
    recognizer heard nothing, the frames are treated as if no one had spoken).

    Committed labelled frames go to ``sink``: a callable ``sink(frame, label)`` or an object
    with ``.write(frame, label)`` (its ``.flush()`` is called after each commit, if it has
    one). When an UNDO command or a :class:`Drop` (:meth:`drop`) takes back frames already
    committed, ``counts`` are recounted and the sink's ``retain(keep)`` is called, if it has
    one, with ``keep(t, label) -> bool`` for the rows to keep. The frame handed over is a copy with ``label`` set. ``counts`` holds the committed
    frames per label at any time; ``close()`` commits what is left and returns them.

    ``keep=True`` also keeps the committed labelled frames (and those of :meth:`preload`) in
    memory, recounted like ``counts``: :meth:`labelled_batch` is then the dataset without
    reading anything back (give it frames as stored, see ``formats.jsonl.stored_frame``, and
    it equals the fusion of the frames on disk).
    """

    settle: float = DEFAULT_SETTLE
    sink: SinkLike | None = None
    horizon: float = DEFAULT_HORIZON
    keep: bool = False
    counts: Counter = field(default_factory=Counter, init=False)
    committed: int = field(default=0, init=False)  # frames decided (labelled or not)
    late_commands: list[Command] = field(default_factory=list, init=False)
    _pending: deque = field(default_factory=deque, init=False, repr=False)
    _commands: list[Command] = field(default_factory=list, init=False, repr=False)
    _segments: Segments = field(default=None, init=False, repr=False)  # type: ignore[assignment]
    _speech_starts: list[float] = field(default_factory=list, init=False, repr=False)
    _drops: list[Drop] = field(default_factory=list, init=False, repr=False)
    _times: dict[str, list[float]] = field(default_factory=dict, init=False, repr=False)
    _committed_until: float = field(default=-float("inf"), init=False, repr=False)
    _kept: list[Frame] = field(default_factory=list, init=False, repr=False)
    _preloaded: Any = field(default=None, init=False, repr=False)  # FrameBatch
    _stopped: bool = field(default=False, init=False, repr=False)
    _closed: bool = field(default=False, init=False, repr=False)

    def __post_init__(self) -> None:
        self._segments = segments([], self.settle)

    @property
    def stopped(self) -> bool:
        """True once a STOP command arrived: the dataset is closed to new frames."""
        return self._stopped

    @property
    def pending(self) -> int:
        """Frames received but not decided yet."""
        return len(self._pending)

    def add_frame(self, frame: Frame) -> None:
        if self._stopped or self._closed:
            return
        self._pending.append(frame)

    @property
    def speech_in_progress(self) -> bool:
        return bool(self._speech_starts)

    def speech_started(self, t: float) -> None:
        if any(c.start <= t <= c.end for c in self._commands):
            return  # reported after its own command already arrived: nothing to hold back
        self._speech_starts.append(t)

    def speech_discarded(self, until: float | None = None) -> None:
        """Speech that began at or before ``until`` (default: all) produced no command."""
        self._speech_starts = [] if until is None else [s for s in self._speech_starts if s > until]

    def add_command(self, cmd: Command) -> None:
        if self._stopped or self._closed:
            return
        if cmd.start < self._committed_until:
            # Frames up to here are already on disk; horizon/speech_started came too late.
            self.late_commands.append(cmd)
        self._commands.append(cmd)
        self._segments = segments(self._commands, self.settle, self._drops)
        if cmd.kind == "UNDO":
            self._recount()
        # The speech of this command is over; speech that began after its end is a later one.
        self._speech_starts = [s for s in self._speech_starts if s > cmd.end]
        if cmd.kind == "STOP":
            self._commit_before(cmd.start)
            self._stopped = True
            self._pending.clear()

    def preload(self, commands: Sequence[Command], drops: Sequence[Drop], labelled: Any) -> None:
        """Continue a session on disk: its commands and drops, and its labelled frames
        (a FrameBatch) as already committed. A STOP among them does not stop this trainer
        (the session's RESUME command re-opens the dataset)."""
        self._commands = list(commands)
        self._drops = list(drops)
        self._segments = segments(self._commands, self.settle, self._drops)
        for t, label in zip(labelled.t.tolist(), labelled.labels, strict=True):
            self.counts[label] += 1
            self._times.setdefault(label, []).append(t)
        if len(labelled):
            self._committed_until = max(self._committed_until, float(labelled.t.max()))
        if self.keep:
            self._preloaded = labelled

    def drop(self, drop: Drop) -> None:
        """Stop using the frames of ``drop.label`` in ``[drop.start, drop.end)``."""
        if self._closed:
            return
        self._drops.append(drop)
        self._segments = segments(self._commands, self.settle, self._drops)
        self._recount()

    def labelled(self, label: str) -> int:
        """Frames of ``label`` so far: committed, plus pending ones the rules already give it
        (the count a screen shows; it can still drop if speech starts over them)."""
        n = self.counts.get(label, 0)
        if self._pending:
            frames = [f for f in self._pending if f.conf[TORSO] > TRACKING_LOST_CONF]
            times = np.fromiter((f.t for f in frames), dtype=np.float64, count=len(frames))
            n += int(np.sum(self._segments.label_times(times) == label))
        return n

    def pending_counts(self) -> Counter:
        """Per label, the pending frames the rules already give it (not committed yet: a
        screen shows them apart from ``counts``)."""
        if not self._pending:
            return Counter()
        frames = [f for f in self._pending if f.conf[TORSO] > TRACKING_LOST_CONF]
        times = np.fromiter((f.t for f in frames), dtype=np.float64, count=len(frames))
        return Counter(label for label in self._segments.label_times(times) if label is not None)

    @property
    def segments(self) -> Segments:
        """The labelled intervals as the commands and drops so far define them."""
        return self._segments

    def _recount(self) -> None:
        """Committed frames whose label was taken back no longer count (nor stay in the sink)."""
        changed = False
        for label, times in self._times.items():
            if not times:
                continue
            arr = np.asarray(times)
            keep = self._segments.label_times(arr) == label
            if not keep.all():
                changed = True
                self._times[label] = list(arr[keep])
                self.counts[label] = int(keep.sum())
                if not self.counts[label]:
                    del self.counts[label]
        if changed and self.keep:
            self._retain_kept()
        retain = getattr(self.sink, "retain", None)
        if changed and retain is not None:
            segs = self._segments

            def keep_row(t: float, label: str) -> bool:
                return segs.label_times(np.array([t]))[0] == label

            retain(keep_row)

    def _retain_kept(self) -> None:
        """Keep in memory only the frames whose label still holds (after an UNDO or drop)."""
        if self._kept:
            times = np.fromiter((f.t for f in self._kept), dtype=np.float64,
                                count=len(self._kept))
            still = self._segments.label_times(times)
            self._kept = [f for f, label in zip(self._kept, still, strict=True)
                          if label == f.label]
        old = self._preloaded
        if old is not None and len(old):
            self._preloaded = old.select(self._segments.label_times(old.t) == old.labels)

    def labelled_batch(self) -> Any:
        """The labelled frames committed so far, in the order they arrived (``keep=True``)."""
        from poseapp.skeleton import FrameBatch

        if not self.keep:
            raise RuntimeError("this StreamingTrainer does not keep its frames (keep=False)")
        parts = [] if self._preloaded is None else [self._preloaded]
        return FrameBatch.concat([*parts, FrameBatch.from_frames(self._kept)])

    def advance(self, now: float) -> int:
        """Commit the frames that can no longer change; returns how many were committed."""
        bound = min([now - self.horizon, *self._speech_starts])
        return self._commit_before(bound)

    def close(self) -> Counter:
        """End of session: decide every pending frame (those after unfinished speech are
        dropped as speech) and return the per-label counts."""
        if not self._closed:
            bound = min([float("inf"), *self._speech_starts])
            self._commit_before(bound)
            self._pending.clear()
            self._closed = True
        return self.counts

    def _commit_before(self, bound: float) -> int:
        ready: list[Frame] = []
        while self._pending and self._pending[0].t < bound:
            ready.append(self._pending.popleft())
        if not ready:
            return 0
        times = np.fromiter((f.t for f in ready), dtype=np.float64, count=len(ready))
        labels = self._segments.label_times(times)
        written = 0
        for frame, label in zip(ready, labels, strict=True):
            if label is None or frame.conf[TORSO] <= TRACKING_LOST_CONF:
                continue
            self.counts[label] += 1
            self._times.setdefault(label, []).append(frame.t)
            written += 1
            if self.sink is not None or self.keep:
                labelled = dataclasses.replace(frame, label=label)
                if self.keep:
                    self._kept.append(labelled)
                if self.sink is not None:
                    self._write(labelled, label)
        if written and self.sink is not None and hasattr(self.sink, "flush"):
            self.sink.flush()
        self.committed += len(ready)
        self._committed_until = max(self._committed_until, float(times.max()))
        return len(ready)

    def _write(self, frame: Frame, label: str) -> None:
        write = getattr(self.sink, "write", None)
        if write is not None:
            write(frame, label)
        else:
            self.sink(frame, label)  # type: ignore[operator, misc]
