"""One home for the label timing: batch fusion, the streaming trainer and the session's
segment records give the same labels, also with UNDO and explicit drops."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from poseapp import records
from poseapp.events import ALL_LABELS, Command
from poseapp.learning.segments import Drop, SegmentTimeline, fuse, labels_from_records
from poseapp.learning.trainer import StreamingTrainer
from poseapp.skeleton import N_JOINTS, Frame, FrameBatch

RATE = 30.0
SETTLE = 0.5


def frames_at(times, lost=()) -> list[Frame]:
    rng = np.random.default_rng(0)
    out = []
    for i, t in enumerate(times):
        conf = np.zeros(N_JOINTS) if i in lost else np.ones(N_JOINTS)
        out.append(Frame(t=float(t), user=1, pos=rng.normal(size=(N_JOINTS, 3)),
                         orient=np.tile([0.0, 0.0, 0.0, 1.0], (N_JOINTS, 1)), conf=conf))
    return out


class RetainingSink:
    """Like dataset.arff: rows appended, rewritten without the rows an UNDO took back."""

    def __init__(self) -> None:
        self.rows: list[tuple[float, str]] = []

    def write(self, frame: Frame, label: str) -> None:
        self.rows.append((frame.t, label))

    def retain(self, keep) -> None:
        self.rows = [(t, label) for t, label in self.rows if keep(t, label)]


@st.composite
def sessions(draw):
    t = draw(st.floats(0.0, 2.0))
    commands = []
    for _ in range(draw(st.integers(0, 9))):
        start = t + draw(st.floats(0.05, 3.0))
        end = start + draw(st.floats(0.2, 1.5))
        kind = draw(st.sampled_from(["LABEL"] * 4 + ["CHANGE", "REJECT", "UNDO", "UNDO", "STOP"]))
        lab = draw(st.sampled_from(ALL_LABELS[:4])) if kind == "LABEL" else None
        commands.append(Command(kind, start, end, kind.lower(), label=lab, reason="?"))
        t = end
    times = np.arange(0.0, t + draw(st.floats(0.0, 3.0)), 1 / RATE)
    lost = set(draw(st.lists(st.integers(0, max(0, len(times) - 1)), max_size=10)))
    delays = [draw(st.floats(0.0, 0.8)) for _ in commands]
    return frames_at(times, lost), commands, delays


def session_records(commands: list[Command], end: float) -> list[records.Record]:
    """The segment and rejection records a TeachSession writes for these commands."""
    timeline = SegmentTimeline(SETTLE)
    out: list[records.Record] = []
    for cmd in commands:
        if cmd.kind == "REJECT":
            out.append(records.Rejected(t=cmd.end, start=cmd.start, reason=cmd.reason))
        out += timeline.add(cmd)
    out += timeline.add(Command("STOP", end, end, ""))  # the session's finish
    return out


def streamed(frames, commands, delays) -> list[tuple[float, str]]:
    sink = RetainingSink()
    trainer = StreamingTrainer(settle=SETTLE, sink=sink, horizon=1.0)
    events = [(f.t, 1, f) for f in frames]
    delivered = -np.inf
    for cmd, delay in zip(commands, delays, strict=True):
        events.append((cmd.start, 0, cmd.start))  # speech start
        delivered = max(delivered, cmd.end + delay)
        events.append((delivered, 2, cmd))
    for now, kind, item in sorted(events, key=lambda e: (e[0], e[1])):
        if kind == 1:
            trainer.add_frame(item)
        elif kind == 0:
            trainer.speech_started(item)
        else:
            trainer.add_command(item)
        trainer.advance(now)
    counts = trainer.close()
    assert sum(counts.values()) == len(sink.rows)
    return sink.rows


@settings(max_examples=80, deadline=None)
@given(sessions())
def test_streaming_batch_and_records_give_the_same_labels(session):
    frames, commands, delays = session
    batch = FrameBatch.from_frames(frames)
    batch_labels = fuse(batch, commands, SETTLE)
    expected = [(f.t, lab) for f, lab in zip(frames, batch_labels, strict=True) if lab]
    assert streamed(frames, commands, delays) == expected
    end = float(batch.t.max()) + 1.0 if len(batch) else 1.0
    shown = labels_from_records(batch.t, session_records(commands, end), SETTLE)
    shown[~batch.tracked] = None
    assert list(shown) == list(batch_labels)


def test_undo_drops_the_last_run_and_a_second_undo_the_one_before():
    a, b = ALL_LABELS[0], ALL_LABELS[1]
    commands = [Command("LABEL", 1.0, 1.5, "a", label=a), Command("LABEL", 4.0, 4.5, "b", label=b),
                Command("UNDO", 7.0, 7.5, "borra eso")]
    times = np.arange(0.0, 10.0, 0.5)
    batch = FrameBatch.from_frames(frames_at(times))
    labels = fuse(batch, commands, SETTLE)
    assert set(labels[(times >= 2.0) & (times < 4.0)]) == {a}
    assert set(labels) == {a, None}
    again = fuse(batch, [*commands, Command("UNDO", 8.0, 8.5, "borra eso")], SETTLE)
    assert set(again) == {None}
    recs = session_records(commands, 10.0)
    dropped = [r for r in recs if isinstance(r, records.SegmentDropped)]
    assert [(d.label, d.start, d.end, d.why) for d in dropped] == [(b, 5.0, 7.0, "undo")]


def test_an_explicit_drop_takes_one_label_out_everywhere():
    a, b = ALL_LABELS[0], ALL_LABELS[1]
    commands = [Command("LABEL", 1.0, 1.5, "a", label=a), Command("LABEL", 4.0, 4.5, "b", label=b),
                Command("LABEL", 7.0, 7.5, "a", label=a)]
    times = np.arange(0.0, 10.0, 0.25)
    batch = FrameBatch.from_frames(frames_at(times))
    drop = Drop(a, -np.inf, 8.0)
    labels = fuse(batch, commands, SETTLE, [drop])
    assert set(labels[times < 8.0]) == {b, None} and set(labels[times >= 8.0]) == {a}
    timeline = SegmentTimeline(SETTLE)
    recs = [r for c in commands for r in timeline.add(c)] + timeline.drop(drop)
    shown = labels_from_records(times, recs, SETTLE)
    assert list(shown) == list(labels)


def test_resume_reopens_what_stop_closed():
    a, b = ALL_LABELS[0], ALL_LABELS[1]
    commands = [Command("LABEL", 1.0, 1.5, "a", label=a), Command("STOP", 4.0, 4.5, "para"),
                Command("RESUME", 6.0, 6.0, ""), Command("LABEL", 7.0, 7.5, "b", label=b)]
    times = np.arange(0.0, 10.0, 0.5)
    labels = fuse(FrameBatch.from_frames(frames_at(times)), commands, SETTLE)
    assert set(labels[(times >= 4.0) & (times < 8.0)]) == {None}
    assert set(labels[times >= 8.0]) == {b} and set(labels[(times >= 2) & (times < 4)]) == {a}
