"""Label timing: the one home of the rules that turn spoken commands into labelled time.

Rules (DESIGN.md, made exact here; all intervals are half-open ``[a, b)``):

- A LABEL command ending at ``e`` labels the frames with ``e + settle <= t < s_next``, where
  ``s_next`` is the start of the next command of any kind.
- CHANGE ends the current segment at its start; the frames until the next LABEL are
  transition frames and are not used.
- UNDO ends the current segment at its start like CHANGE, and drops the last taught run
  (the frames from a LABEL to the next LABEL / CHANGE / UNDO / STOP, including the parts
  resumed after a REJECT). Each further UNDO drops the run before. Dropped frames are not
  used; they stay on disk.
- STOP ends the segment at its start and closes the dataset: nothing after it is used,
  later commands are ignored, until a RESUME (``teach --resume`` continuing the session
  folder): from there on commands count again, starting with no open segment.
- REJECT (an utterance the labeler could not read) is still speech: the frames during it
  are not used. The user did not change pose, so the segment **resumes** with the same
  label from the rejected utterance's ``end + settle`` until the next command. A REJECT
  before any label, or after a CHANGE, resumes nothing.
- Explicit drops (:class:`Drop`: a pose deleted or re-recorded from the screen) unlabel the
  frames of one label inside ``[start, end)``.
- Frames whose tracking is lost and frames before the first LABEL are not used.
- Overlapping commands are tolerated: a segment starts after the latest end seen so far.

:func:`segments` computes the intervals; :func:`fuse` applies them to a whole recording;
:class:`poseapp.learning.trainer.StreamingTrainer` applies the same :class:`Segments` live;
:class:`SegmentTimeline` turns the same intervals into the session's segment records as
commands arrive. One implementation, three views, equal by construction (and by a property
test).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from poseapp import records
from poseapp.defaults import SETTLE_SECONDS
from poseapp.events import Command
from poseapp.skeleton import FrameBatch

DEFAULT_SETTLE = SETTLE_SECONDS


@dataclass(frozen=True)
class Drop:
    """Frames of ``label`` with ``start <= t < end`` are not used (``why``: undo, delete,
    rerecord)."""

    label: str
    start: float
    end: float
    why: str = "delete"


@dataclass(frozen=True)
class Segments:
    """Labelled time intervals ``[starts[i], ends[i])`` (sorted, disjoint) and the STOP time.

    ``runs[i]`` numbers the taught run an interval belongs to (a LABEL and the parts resumed
    after REJECTs); ``dropped[i]`` is True for intervals of runs dropped by UNDO. ``drops``
    are the explicit drops (and one per UNDO-dropped run, ``why="undo"``).
    """

    starts: np.ndarray  # float64
    ends: np.ndarray  # float64
    labels: np.ndarray  # object: label str
    stop: float  # start of the last STOP not followed by a RESUME, +inf without one
    runs: np.ndarray  # int64
    dropped: np.ndarray  # bool
    drops: tuple[Drop, ...] = ()

    def label_times(self, t: np.ndarray) -> np.ndarray:
        """Object array: the segment label for each time, None outside every used segment."""
        t = np.asarray(t, dtype=np.float64)
        out = np.full(t.shape, None, dtype=object)
        if len(self.starts) == 0 or t.size == 0:
            return out
        index = np.searchsorted(self.starts, t, side="right") - 1
        safe = np.clip(index, 0, None)
        inside = (index >= 0) & (t < self.ends[safe]) & (t < self.stop) & ~self.dropped[safe]
        out[inside] = self.labels[safe[inside]]
        for drop in self.drops:
            if drop.why != "undo":  # UNDO runs are already out through ``dropped``
                out[(t >= drop.start) & (t < drop.end) & (out == drop.label)] = None
        return out

    def used(self) -> list[tuple[str, float, float]]:
        """(label, start, end) of the intervals still used, ends clipped at STOP."""
        return [
            (str(lab), float(s), float(min(e, self.stop)))
            for s, e, lab, gone in zip(self.starts, self.ends, self.labels, self.dropped,
                                       strict=True)
            if not gone and s < self.stop
        ]


def segments(
    commands: Sequence[Command], settle: float = DEFAULT_SETTLE, drops: Sequence[Drop] = ()
) -> Segments:
    """The labelled intervals that ``commands`` define under the timing rules (module doc)."""
    if settle < 0:
        raise ValueError(f"settle must be >= 0, got {settle}")
    ordered = sorted(commands, key=lambda c: (c.start, c.end))
    starts: list[float] = []
    ends: list[float] = []
    labels: list[str] = []
    runs: list[int] = []
    current: str | None = None
    run = -1
    run_label: dict[int, str] = {}
    run_dropped: set[int] = set()
    undo_drops: list[Drop] = []
    stop = float("inf")
    latest_end = -float("inf")
    stopped = False
    for i, cmd in enumerate(ordered):
        if cmd.kind == "STOP" and not stopped:
            stop, stopped, current = cmd.start, True, None
            continue
        if stopped and cmd.kind != "RESUME":
            continue
        if cmd.kind == "RESUME":
            stop, stopped, current = float("inf"), False, None
        elif cmd.kind == "LABEL" and cmd.label is not None:
            current = cmd.label
            run += 1
            run_label[run] = current
        elif cmd.kind == "CHANGE":
            current = None
        elif cmd.kind == "UNDO":
            current = None
            alive = [r for r in range(run, -1, -1) if r not in run_dropped]
            if alive:
                run_dropped.add(alive[0])
                mine = [k for k, r in enumerate(runs) if r == alive[0]]
                lo = starts[mine[0]] if mine else cmd.start
                hi = min(ends[mine[-1]], cmd.start) if mine else cmd.start
                undo_drops.append(Drop(run_label[alive[0]], lo, hi, "undo"))
        # REJECT keeps ``current``: the segment resumes after the rejected speech.
        latest_end = max(latest_end, cmd.end)
        nxt = ordered[i + 1].start if i + 1 < len(ordered) else float("inf")
        start = latest_end + settle
        if current is not None and start < nxt:
            starts.append(start)
            ends.append(nxt)
            labels.append(current)
            runs.append(run)
    return Segments(
        starts=np.array(starts, dtype=np.float64),
        ends=np.array(ends, dtype=np.float64),
        labels=np.array(labels, dtype=object),
        stop=stop,
        runs=np.array(runs, dtype=np.int64),
        dropped=np.array([r in run_dropped for r in runs], dtype=bool),
        drops=(*undo_drops, *drops),
    )


def fuse(
    batch: FrameBatch,
    commands: Sequence[Command],
    settle: float = DEFAULT_SETTLE,
    drops: Sequence[Drop] = (),
) -> np.ndarray:
    """Label per frame (object array: label str, or None = frame not used)."""
    labels = segments(commands, settle, drops).label_times(batch.t)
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


class SegmentTimeline:
    """The session's view of :func:`segments` as commands arrive: segment records.

    A *segment* on screen is one taught run: from a LABEL to the command that ends it
    (LABEL, CHANGE, UNDO, STOP); the speech of a REJECT inside it is a gap the ``rejected``
    record describes (``start`` to ``t`` + settle). ``add(cmd)`` / ``drop(drop)`` recompute
    the intervals with :func:`segments` and return the records for what changed:
    ``segment_open`` when a run gets its first interval, ``segment_close`` when its end is
    known, ``segment_dropped`` for a run UNDO took away or an explicit drop. Replaying the
    records (:func:`labels_from_records`) gives the labels :func:`fuse` gives.
    """

    def __init__(self, settle: float = DEFAULT_SETTLE) -> None:
        self.settle = settle
        self.commands: list[Command] = []
        self.drops: list[Drop] = []
        self.segments = segments([], settle)
        self._shown: dict[int, tuple[str, float, float]] = {}  # run -> (label, start, end)
        self._drops_shown: set[Drop] = set()

    @property
    def current(self) -> str | None:
        """The label of the open segment (its end not known yet), if any."""
        for label, _start, end in self._shown.values():
            if end == float("inf"):
                return label
        return None

    def runs(self) -> dict[int, tuple[str, float, float]]:
        """Runs still used: run -> (label, first start, last end clipped at STOP)."""
        segs = self.segments
        out: dict[int, tuple[str, float, float]] = {}
        for s, e, label, run, gone in zip(segs.starts, segs.ends, segs.labels, segs.runs,
                                          segs.dropped, strict=True):
            if gone or s >= segs.stop:
                continue
            end = float(min(e, segs.stop))
            first = out.get(int(run))
            out[int(run)] = (str(label), first[1] if first else float(s), end)
        return out

    def add(self, cmd: Command) -> list[records.Record]:
        self.commands.append(cmd)
        return self._update(cmd.start)

    def drop(self, drop: Drop) -> list[records.Record]:
        self.drops.append(drop)
        return self._update(drop.end)

    def _inferred(self, label: str, start: float) -> bool:
        """True when the LABEL that opened this run had its position filled in."""
        return any(
            c.kind == "LABEL" and c.label == label and c.position_inferred
            and abs(c.end + self.settle - start) < 1e-9
            for c in self.commands
        )

    def _update(self, now: float) -> list[records.Record]:
        self.segments = segments(self.commands, self.settle, self.drops)
        new = self.runs()
        out: list[records.Record] = []
        for run, (label, start, end) in self._shown.items():
            if end != float("inf"):
                continue
            close = new[run][2] if run in new else min(now, self.segments.stop)
            if close != float("inf"):
                out.append(records.SegmentClose(t=close, label=label, start=start))
        for run, (label, start, end) in new.items():
            if run in self._shown:
                continue
            out.append(records.SegmentOpen(t=start, label=label,
                                           position_inferred=self._inferred(label, start)))
            if end != float("inf"):
                out.append(records.SegmentClose(t=end, label=label, start=start))
        self._shown = {**{r: v for r, v in self._shown.items() if v[2] != float("inf")}, **new}
        for drop in self.segments.drops:
            if drop not in self._drops_shown:
                self._drops_shown.add(drop)
                out.append(records.SegmentDropped(t=now, label=drop.label, start=drop.start,
                                                  end=drop.end, why=drop.why))
        return out


def labels_from_records(t: np.ndarray, recs: Sequence[records.Record],
                        settle: float = DEFAULT_SETTLE) -> np.ndarray:
    """Per-time labels as a session's records describe them (what the session showed):
    ``segment_open`` to ``segment_close``, minus each ``rejected`` speech (from its
    ``start`` to ``t`` + settle) and each ``segment_dropped``. None outside every segment."""
    t = np.asarray(t, dtype=np.float64)
    out = np.full(t.shape, None, dtype=object)
    open_at: tuple[str, float] | None = None
    spans: list[tuple[str, float, float]] = []
    for rec in recs:
        if isinstance(rec, records.SegmentOpen):
            open_at = (rec.label, rec.t)
        elif isinstance(rec, records.SegmentClose) and open_at is not None:
            spans.append((open_at[0], open_at[1], rec.t))
            open_at = None
    if open_at is not None:
        spans.append((open_at[0], open_at[1], float("inf")))
    for label, start, end in spans:
        out[(t >= start) & (t < end)] = label
    for rec in recs:
        if isinstance(rec, records.Rejected) and rec.start is not None:
            out[(t >= rec.start) & (t < rec.t + settle)] = None
        elif isinstance(rec, records.SegmentDropped):
            out[(t >= rec.start) & (t < rec.end) & (out == rec.label)] = None
    return out
