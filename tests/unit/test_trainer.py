"""Trainer timing rules: exact boundaries, and the streaming trainer agreeing with fuse()."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from poseapp.events import ALL_LABELS, Command
from poseapp.learning.trainer import StreamingTrainer, fuse, fusion_report
from poseapp.skeleton import N_JOINTS, TORSO, Frame, FrameBatch

RATE = 30.0


def make_frames(times, users=None, lost=()) -> list[Frame]:
    """Frames at the given times; indices in ``lost`` have tracking lost (torso conf 0)."""
    rng = np.random.default_rng(0)
    frames = []
    lost = set(lost)
    for i, t in enumerate(times):
        conf = np.ones(N_JOINTS)
        if i in lost:
            conf[:] = 0.0
        orient = np.tile([0.0, 0.0, 0.0, 1.0], (N_JOINTS, 1))
        frames.append(
            Frame(
                t=float(t),
                user=1 if users is None else int(users[i]),
                pos=rng.normal(size=(N_JOINTS, 3)),
                orient=orient,
                conf=conf,
            )
        )
    return frames


def label(start, end, name="STAND_TURNED_LEFT") -> Command:
    return Command("LABEL", start, end, name.lower(), label=name)


def cmd(kind, start, end) -> Command:
    return Command(kind, start, end, kind.lower(), reason="not understood" if kind == "REJECT" else "")


def fuse_times(times, commands, settle=0.5, lost=()):
    batch = FrameBatch.from_frames(make_frames(times, lost=lost))
    return list(fuse(batch, commands, settle))


# --- exact rules at the boundaries -------------------------------------------------------


def test_label_segment_is_half_open_from_end_plus_settle_to_next_start():
    commands = [label(1.0, 2.0), cmd("CHANGE", 4.0, 4.5)]
    times = [1.5, 2.0, 2.25, 2.4999, 2.5, 3.0, 3.9999, 4.0, 4.2, 5.0, 9.0]
    got = fuse_times(times, commands)
    lab = "STAND_TURNED_LEFT"
    assert got == [None, None, None, None, lab, lab, lab, None, None, None, None]


def test_frames_before_first_label_and_during_utterances_are_unused():
    commands = [label(2.0, 3.0, "SIT_LOOKING_RIGHT"), label(5.0, 6.0, "SIT_POINTING_FORWARD")]
    times = [0.0, 1.9, 2.5, 3.4, 3.5, 4.99, 5.0, 5.5, 6.49, 6.5, 100.0]
    got = fuse_times(times, commands)
    a, b = "SIT_LOOKING_RIGHT", "SIT_POINTING_FORWARD"
    assert got == [None, None, None, None, a, a, None, None, None, b, b]


def test_change_makes_transition_frames_until_next_label():
    commands = [label(0.0, 1.0, "SIT_TURNED_LEFT"), cmd("CHANGE", 3.0, 3.5),
                label(6.0, 7.0, "STAND_TURNED_RIGHT")]
    times = [2.0, 3.0, 4.5, 5.9, 7.4, 7.5, 8.0]
    got = fuse_times(times, commands)
    assert got == ["SIT_TURNED_LEFT", None, None, None, None, "STAND_TURNED_RIGHT",
                   "STAND_TURNED_RIGHT"]


def test_stop_closes_dataset_and_ignores_later_commands():
    commands = [label(0.0, 1.0), cmd("STOP", 3.0, 3.4), label(5.0, 6.0, "SIT_TURNED_LEFT")]
    times = [1.5, 2.9999, 3.0, 4.0, 7.0]
    got = fuse_times(times, commands)
    assert got == ["STAND_TURNED_LEFT", "STAND_TURNED_LEFT", None, None, None]


def test_reject_is_speech_and_segment_resumes_after_it():
    commands = [label(0.0, 1.0), cmd("REJECT", 3.0, 4.0), cmd("CHANGE", 8.0, 8.5)]
    times = [2.0, 2.9999, 3.0, 4.0, 4.4999, 4.5, 7.9999, 8.0]
    lab = "STAND_TURNED_LEFT"
    got = fuse_times(times, commands)
    assert got == [lab, lab, None, None, None, lab, lab, None]


def test_reject_after_change_or_before_any_label_labels_nothing():
    commands = [cmd("REJECT", 0.0, 1.0), label(3.0, 4.0), cmd("CHANGE", 6.0, 6.5),
                cmd("REJECT", 7.0, 7.5)]
    times = [2.0, 5.0, 7.0, 9.0]
    assert fuse_times(times, commands) == [None, "STAND_TURNED_LEFT", None, None]


def test_lost_frames_are_unused_and_settle_is_configurable():
    commands = [label(0.0, 1.0)]
    times = [1.0, 1.1, 1.2, 1.3]
    got = fuse_times(times, commands, settle=0.0, lost=[2])
    lab = "STAND_TURNED_LEFT"
    assert got == [lab, lab, None, lab]


def test_fusion_report_accounts_for_every_frame():
    commands = [label(1.0, 2.0), cmd("CHANGE", 4.0, 4.5), label(6.0, 7.0, "SIT_TURNED_LEFT"),
                cmd("STOP", 9.0, 9.5)]
    times = np.arange(330) / RATE
    batch = FrameBatch.from_frames(make_frames(times, lost=[100, 101]))
    report = fusion_report(batch, commands)
    assert report.total == len(times)
    assert (report.labeled + report.lost + report.before_first_label + report.in_speech
            + report.transition + report.after_stop) == report.total
    assert report.counts == {"STAND_TURNED_LEFT": 43, "SIT_TURNED_LEFT": 45}
    assert report.lost == 2
    assert report.after_stop == len(times) - int(9.0 * RATE)


# --- streaming trainer -------------------------------------------------------------------


class ListSink:
    """A sink with .write/.flush keeping what it got (like an append-only file)."""

    def __init__(self) -> None:
        self.rows: list[tuple[float, int, str]] = []
        self.flushes = 0

    def write(self, frame: Frame, label: str) -> None:
        assert frame.label == label
        self.rows.append((frame.t, frame.user, label))

    def flush(self) -> None:
        self.flushes += 1


def run_streaming(frames, commands, speech_delay, result_delay, settle=0.5, horizon=1.0):
    """Deliver frames, speech starts and commands in time order, advancing after each."""
    sink = ListSink()
    trainer = StreamingTrainer(settle=settle, sink=sink, horizon=horizon)
    events = [(f.t, 1, "frame", f) for f in frames]
    delivered = -np.inf
    for c, d1, d2 in zip(commands, speech_delay, result_delay, strict=True):
        events.append((c.start + d1, 0, "speech", c.start))
        # the labeler emits commands in the order they were said
        delivered = max(delivered, c.end + d2)
        events.append((delivered, 2, "command", c))
    events.sort(key=lambda e: (e[0], e[1]))
    for now, _, kind, item in events:
        if kind == "frame":
            trainer.add_frame(item)
        elif kind == "speech":
            trainer.speech_started(item)
        else:
            trainer.add_command(item)
        trainer.advance(now)
    trainer.close()
    return trainer, sink


@st.composite
def sessions(draw):
    n_commands = draw(st.integers(0, 8))
    t = draw(st.floats(0.0, 3.0))
    commands, d1s, d2s = [], [], []
    for _ in range(n_commands):
        start = t + draw(st.floats(0.05, 4.0))
        end = start + draw(st.floats(0.2, 2.0))
        kind = draw(st.sampled_from(["LABEL", "LABEL", "LABEL", "CHANGE", "REJECT", "STOP"]))
        if kind == "LABEL":
            commands.append(label(start, end, draw(st.sampled_from(ALL_LABELS))))
        else:
            commands.append(cmd(kind, start, end))
        d1s.append(draw(st.floats(0.0, 0.3)))  # speech-start report delay (< horizon)
        d2s.append(draw(st.floats(0.0, 0.8)))  # labeler result delay (join window)
        t = end
    duration = t + draw(st.floats(0.0, 3.0))
    times = np.arange(0.0, duration, 1 / RATE)
    two_users = draw(st.booleans())
    users = [1 + (i % 2 if two_users else 0) for i in range(len(times))]
    lost_runs = draw(st.lists(st.tuples(st.integers(0, max(0, len(times) - 1)),
                                        st.integers(1, 20)), max_size=4))
    lost = {i for s, n in lost_runs for i in range(s, s + n)}
    return make_frames(times, users, lost), commands, d1s, d2s


@settings(max_examples=60, deadline=None)
@given(sessions())
def test_streaming_agrees_with_fuse(session):
    frames, commands, d1s, d2s = session
    expected_labels = fuse(FrameBatch.from_frames(frames), commands)
    expected = [(f.t, f.user, lab) for f, lab in zip(frames, expected_labels, strict=True)
                if lab is not None]
    trainer, sink = run_streaming(frames, commands, d1s, d2s)
    assert sink.rows == expected
    assert sum(trainer.counts.values()) == len(expected)
    assert not trainer.late_commands


def test_streaming_commits_within_horizon_and_holds_back_during_speech():
    frames = make_frames(np.arange(300) / RATE)  # 0 .. 9.97 s
    sink = ListSink()
    trainer = StreamingTrainer(sink=sink)  # settle 0.5, horizon 1.0
    for i, f in enumerate(frames):
        trainer.add_frame(f)
        if i == 36:  # t = 1.2: the labeler's result for speech 0.5-1.0 arrives
            trainer.add_command(label(0.5, 1.0, "SIT_TURNED_RIGHT"))
        if i == 150:  # t = 5.0: a CHANGE is being spoken: hold frames from 5.0 on
            trainer.speech_started(5.0)
        trainer.advance(f.t)
        if 90 <= i < 150:
            # committed up to about now - horizon: a crash loses at most ~1 s
            assert sink.rows[-1][0] >= f.t - 1.0 - 1.5 / RATE
    assert sink.rows[-1][0] < 5.0
    assert trainer.speech_in_progress and trainer.pending == 150  # held since 5.0
    trainer.add_command(cmd("CHANGE", 5.0, 5.6))
    trainer.advance(10.0)
    trainer.close()
    assert sink.rows[-1][0] < 5.0
    assert trainer.counts["SIT_TURNED_RIGHT"] == len(sink.rows) == int((5.0 - 1.5) * RATE)
    assert sink.flushes > 0


def test_streaming_stop_closes_and_callable_sink():
    got = []
    trainer = StreamingTrainer(sink=lambda frame, lab: got.append((frame.t, lab)), horizon=0.5)
    trainer.add_command(label(0.0, 0.5))
    for f in make_frames(np.arange(0, 3, 1 / RATE)):
        trainer.add_frame(f)
    trainer.add_command(cmd("STOP", 2.0, 2.3))
    assert trainer.stopped and trainer.pending == 0
    trainer.add_frame(make_frames([2.9])[0])
    assert trainer.pending == 0
    assert len(got) == 30 and all(lab == "STAND_TURNED_LEFT" for _, lab in got)
    assert trainer.close()["STAND_TURNED_LEFT"] == 30


def test_streaming_reports_commands_that_arrive_too_late():
    trainer = StreamingTrainer(horizon=0.2)
    trainer.add_command(label(0.0, 0.5))
    for f in make_frames(np.arange(0.5, 3, 1 / RATE)):
        trainer.add_frame(f)
        trainer.advance(f.t)
    late = cmd("CHANGE", 2.0, 2.5)  # no speech_started: frames up to ~2.8 s already on disk
    trainer.add_command(late)
    assert trainer.late_commands == [late]


def test_negative_settle_refused():
    with pytest.raises(ValueError, match="settle"):
        fuse(FrameBatch.empty(), [], settle=-1)


def test_torso_index_matches_lost_convention():
    f = make_frames([0.0], lost=[0])[0]
    assert f.conf[TORSO] == 0 and not f.tracked


def test_fused_labels_match_what_the_simulated_person_did():
    """A teaching session with H2's simulator: the person takes a pose, says it when there
    (transition over), says "cambio", takes the next. Every fused label is the true pose."""
    from poseapp.sim.people import random_people
    from poseapp.sim.simulator import BodySimulator

    sim = BodySimulator(random_people(1, seed=4)[0], seed=1, user=1, glitch_rate=6.0)
    frames: list[Frame] = []
    commands = []
    for pose in ("SIT_LOOKING_LEFT", "STAND_POINTING_FORWARD", "STAND_TURNED_RIGHT"):
        duration = sim.set_pose(pose)
        frames += sim.run(int((duration + 0.2) * RATE))  # transition, then speaks
        start = sim.t
        frames += sim.run(int(1.0 * RATE))  # "de pie señalando al frente" takes 1 s
        commands.append(label(start, sim.t, pose))
        frames += sim.run(int(4.0 * RATE))
        start = sim.t
        frames += sim.run(int(0.6 * RATE))
        commands.append(cmd("CHANGE", start, sim.t))
    batch = FrameBatch.from_frames(frames)
    fused = fuse(batch, commands)
    used = np.array([lab is not None for lab in fused])
    assert used.sum() >= 3 * (4.0 - 0.5 - 0.1) * RATE * 0.9  # tracking glitches lose a few
    assert all(batch.labels[used] == fused[used])  # the simulator's ground truth
    assert all(batch.tracked[used])
