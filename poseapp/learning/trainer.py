"""Trainer: fuse timestamped skeleton frames with the labeler's commands into a dataset.

Timing rules (DESIGN.md, made exact here; all intervals are half-open ``[a, b)``):

- A LABEL command ending at ``e`` labels the frames with ``e + settle <= t < s_next``, where
  ``s_next`` is the start of the next command of any kind (LABEL, CHANGE, STOP or REJECT).
- CHANGE ends the current segment at its start; the frames until the next LABEL are
  transition frames and are not used.
- STOP ends the segment at its start and closes the dataset: nothing after it is used,
  later commands are ignored.
- REJECT (an utterance the labeler could not read) is still speech: the frames during it
  are not used. The user did not change pose, so the segment **resumes** with the same
  label from the rejected utterance's ``end + settle`` until the next command. A REJECT
  before any label, or after a CHANGE, resumes nothing.
- Frames during an utterance (and during its settle time), frames whose tracking is lost
  (``Frame.tracked`` False) and frames before the first LABEL are not used.
- Overlapping commands are tolerated: a segment starts after the latest end seen so far.

A LABEL without a position was already completed by the Labeler (``Command.label`` is the
full 18-way name), so the trainer takes ``Command.label`` as it is. The rules are applied
to every user's frames alike (the teaching session normally shows one user).

``fuse`` is the whole-recording form (vectorised, ``np.searchsorted`` over the segment
bounds); ``StreamingTrainer`` applies the same rules live and writes committed frames to a
sink as soon as their label can no longer change.
"""

from __future__ import annotations

import dataclasses
from collections import Counter, deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from poseapp.events import Command
from poseapp.skeleton import TORSO, TRACKING_LOST_CONF, Frame, FrameBatch

DEFAULT_SETTLE = 0.5
DEFAULT_HORIZON = 1.0


@dataclass(frozen=True)
class Segments:
    """Labelled time intervals ``[starts[i], ends[i])`` (sorted, disjoint) and the STOP time."""

    starts: np.ndarray  # float64
    ends: np.ndarray  # float64
    labels: np.ndarray  # object: label str or None (an unlabelled gap)
    stop: float  # start of the STOP command, +inf without one

    def label_times(self, t: np.ndarray) -> np.ndarray:
        """Object array: the segment label for each time, None outside every labelled segment."""
        t = np.asarray(t, dtype=np.float64)
        out = np.full(t.shape, None, dtype=object)
        if len(self.starts) == 0 or t.size == 0:
            return out
        index = np.searchsorted(self.starts, t, side="right") - 1
        safe = np.clip(index, 0, None)
        inside = (index >= 0) & (t < self.ends[safe]) & (t < self.stop)
        out[inside] = self.labels[safe[inside]]
        return out


def segments(commands: Sequence[Command], settle: float = DEFAULT_SETTLE) -> Segments:
    """The labelled intervals that ``commands`` define under the timing rules (module doc)."""
    if settle < 0:
        raise ValueError(f"settle must be >= 0, got {settle}")
    ordered = sorted(commands, key=lambda c: (c.start, c.end))
    starts: list[float] = []
    ends: list[float] = []
    labels: list[str | None] = []
    current: str | None = None
    stop = float("inf")
    latest_end = -float("inf")
    for i, cmd in enumerate(ordered):
        if cmd.kind == "STOP":
            stop = cmd.start
            break
        if cmd.kind == "LABEL":
            current = cmd.label
        elif cmd.kind == "CHANGE":
            current = None
        # REJECT keeps ``current``: the segment resumes after the rejected speech.
        latest_end = max(latest_end, cmd.end)
        nxt = ordered[i + 1].start if i + 1 < len(ordered) else float("inf")
        start = latest_end + settle
        if current is not None and start < nxt:
            starts.append(start)
            ends.append(nxt)
            labels.append(current)
    return Segments(
        starts=np.array(starts, dtype=np.float64),
        ends=np.array(ends, dtype=np.float64),
        labels=np.array(labels, dtype=object),
        stop=stop,
    )


def fuse(
    batch: FrameBatch, commands: Sequence[Command], settle: float = DEFAULT_SETTLE
) -> np.ndarray:
    """Label per frame (object array: label str, or None = frame not used)."""
    labels = segments(commands, settle).label_times(batch.t)
    labels[~batch.tracked] = None
    return labels


@dataclass(frozen=True)
class FusionReport:
    """Where the frames of a recording went (for the teach summary)."""

    total: int
    labeled: int
    counts: dict[str, int]
    lost: int  # tracking lost (and otherwise in a labelled segment or not)
    before_first_label: int
    in_speech: int  # during an utterance or its settle time
    transition: int  # after CHANGE (or a REJECT with no label), before the next LABEL
    after_stop: int


def fusion_report(
    batch: FrameBatch, commands: Sequence[Command], settle: float = DEFAULT_SETTLE
) -> FusionReport:
    """Count labelled frames per label and why the other frames are unused."""
    segs = segments(commands, settle)
    t = batch.t
    labels = fuse(batch, commands, settle)
    tracked = batch.tracked
    unused = tracked & np.array([lab is None for lab in labels], dtype=bool)
    ordered = sorted(commands, key=lambda c: (c.start, c.end))
    speech = np.zeros(len(t), dtype=bool)
    for cmd in ordered:
        if cmd.kind == "STOP":
            break
        speech |= (t >= cmd.start) & (t < cmd.end + settle)
    first_label = next((c.start for c in ordered if c.kind == "LABEL"), float("inf"))
    after_stop = unused & (t >= segs.stop)
    before = unused & ~after_stop & (t < first_label)
    in_speech = unused & ~after_stop & ~before & speech
    transition = unused & ~after_stop & ~before & ~speech
    counts = Counter(lab for lab in labels if lab is not None)
    return FusionReport(
        total=len(t),
        labeled=int(sum(counts.values())),
        counts=dict(sorted(counts.items())),
        lost=int((~tracked).sum()),
        before_first_label=int(before.sum()),
        in_speech=int(in_speech.sum()),
        transition=int(transition.sum()),
        after_stop=int(after_stop.sum()),
    )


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
    one). The frame handed over is a copy with ``label`` set. ``counts`` holds the committed
    frames per label at any time; ``close()`` commits what is left and returns them.
    """

    settle: float = DEFAULT_SETTLE
    sink: SinkLike | None = None
    horizon: float = DEFAULT_HORIZON
    counts: Counter = field(default_factory=Counter, init=False)
    committed: int = field(default=0, init=False)  # frames decided (labelled or not)
    late_commands: list[Command] = field(default_factory=list, init=False)
    _pending: deque = field(default_factory=deque, init=False, repr=False)
    _commands: list[Command] = field(default_factory=list, init=False, repr=False)
    _segments: Segments = field(default=None, init=False, repr=False)  # type: ignore[assignment]
    _speech_starts: list[float] = field(default_factory=list, init=False, repr=False)
    _committed_until: float = field(default=-float("inf"), init=False, repr=False)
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
        self._segments = segments(self._commands, self.settle)
        # The speech of this command is over; speech that began after its end is a later one.
        self._speech_starts = [s for s in self._speech_starts if s > cmd.end]
        if cmd.kind == "STOP":
            self._commit_before(cmd.start)
            self._stopped = True
            self._pending.clear()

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
            written += 1
            if self.sink is not None:
                self._write(dataclasses.replace(frame, label=label), label)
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
