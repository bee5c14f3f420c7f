"""The sessions' typed snapshots: what a screen reads instead of poking at attributes."""

from __future__ import annotations

from builders import scenario_frames, taught_pose_model

from poseapp.session.recognize import RecognizeSession, RecognizeSnapshot


def test_recognize_snapshot_follows_the_announcements():
    model = taught_pose_model()
    session = RecognizeSession(model)
    assert session.snapshot() == RecognizeSnapshot(labels=tuple(model.classes_))
    frames = scenario_frames()
    for frame in frames:
        session.on_frame(frame)
    snap = session.snapshot()
    assert snap.frames_seen == len(frames) and snap.now == max(f.t for f in frames)
    poses = [e for e in session.events if e["event"] == "pose"]
    last = {}
    for e in session.events:
        last[e["user"]] = e
    for view in snap.users:
        if view.user in last:
            assert view.label == last[view.user]["label"]
            assert view.sentence == last[view.user]["sentence"]
    assert poses and not snap.finished
    session.finish(snap.now)
    assert session.snapshot().finished
