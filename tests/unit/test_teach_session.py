"""The teaching session: UNDO, deleting and re-recording poses, --resume, one label; the
session's records, its dataset and `poseapp train SESSION_DIR` always agree."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from poseapp import records
from poseapp.cli import main
from poseapp.events import Utterance
from poseapp.formats.jsonl import read_batch
from poseapp.learning.arff import read_arff
from poseapp.learning.segments import labels_from_records
from poseapp.session import store
from poseapp.session.runner import TranscriptFeed, run_teach
from poseapp.session.script import iter_script_frames, load_script
from poseapp.session.teach import TeachSession, TeachSettings
from poseapp.speech.grammar import Grammar
from poseapp.speech.transcript import write_transcript

DATA = Path(__file__).resolve().parents[1] / "data"
ES = Grammar.load("es")


def quick() -> tuple[list, list[Utterance]]:
    script = load_script(DATA / "es-quick.script")
    return list(iter_script_frames(script)), script.transcript()


def agree(folder: Path, counts: Counter) -> None:
    """What the records show == what training reads == the trainer's counts."""
    log = store.read_events(folder / store.EVENTS)
    assert not log.malformed
    frames, _ = read_batch(folder / store.FRAMES)
    fused = store.read_session(folder).frames.labels
    settle = log.of(records.Session)[0].settle
    shown = labels_from_records(frames.t, log.records, settle)
    shown[~frames.tracked] = None
    assert list(shown) == list(fused)
    assert Counter(x for x in fused if x is not None) == +counts


def test_undo_by_voice_drops_the_last_pose_and_everything_agrees(tmp_path):
    frames, said = quick()
    said.insert(2, Utterance(7.0, 7.6, "borra eso"))  # after "girado a la izquierda"
    session = TeachSession(tmp_path / "s", ES)
    result = run_teach(session, frames, TranscriptFeed(said))
    assert set(result.counts) == {"STAND_TURNED_FORWARD", "SIT_POINTING_RIGHT"}
    log = store.read_events(tmp_path / "s" / store.EVENTS)
    dropped = log.of(records.SegmentDropped)
    assert [(d.label, d.why) for d in dropped] == [("STAND_TURNED_LEFT", "undo")]
    assert [c.kind for c in log.of(records.Command)].count("UNDO") == 1
    agree(tmp_path / "s", result.counts)
    # the dropped frames are still on disk, only unused
    on_disk, _ = read_batch(tmp_path / "s" / store.FRAMES)
    kept = [f.t for f in frames if 6.5 <= f.t < 7.0]
    assert np.sum((on_disk.t >= 6.5) & (on_disk.t < 7.0)) == len(kept) == 15
    arff = read_arff(tmp_path / "s" / store.DATASET)
    assert Counter(arff.columns[-1].tolist()) == +result.counts
    assert result.model_path is not None


def test_delete_and_rerecord_a_pose(tmp_path):
    frames, said = quick()
    session = TeachSession(tmp_path / "s", ES)
    feed = TranscriptFeed(said)
    for frame in frames:
        for event in feed.poll(frame.t):
            session.on_speech(event)
        if frame.t >= 9.0 and "STAND_TURNED_LEFT" in session.trainer.counts:
            session.delete_pose("STAND_TURNED_LEFT")
        session.on_frame(frame)
        if session.finished:
            break
    snap = session.snapshot()
    assert snap.finished and "STAND_TURNED_LEFT" not in snap.counts
    assert [c.label for c in snap.cards] == ["STAND_TURNED_FORWARD", "SIT_POINTING_RIGHT"]
    agree(tmp_path / "s", session.result().counts)
    drops = store.read_events(tmp_path / "s" / store.EVENTS).of(records.SegmentDropped)
    assert [(d.label, d.why) for d in drops] == [("STAND_TURNED_LEFT", "delete")]


def test_rerecord_keeps_only_the_new_frames(tmp_path):
    session = TeachSession(tmp_path / "s", ES)
    frames, _ = quick()
    feed = TranscriptFeed([
        Utterance(0.5, 1.5, "de pie girado al frente"),
        Utterance(4.0, 4.5, "cambio"),
        Utterance(5.0, 6.0, "girado a la izquierda"),
        Utterance(8.5, 9.5, "de pie girado al frente"),  # taught again after re-record
    ])
    before = None
    for frame in frames:
        for event in feed.poll(frame.t):
            session.on_speech(event)
        if frame.t >= 8.0 and before is None:
            before = session.rerecord("STAND_TURNED_FORWARD")
            assert before > 0
        session.on_frame(frame)
    result = session.finish()
    agree(tmp_path / "s", result.counts)
    fused = store.read_session(tmp_path / "s").frames
    forward = fused.t[fused.labels == "STAND_TURNED_FORWARD"]
    assert forward.min() >= 9.5 + 0.5


def test_one_label_says_two_are_needed_and_resume_trains_both_parts(tmp_path, capsys):
    frames, said = quick()
    first = [u for u in said if u.start < 4.5] + [Utterance(4.6, 5.0, "para")]
    transcript = tmp_path / "one.tsv"
    write_transcript(transcript, first)
    script_frames = tmp_path / "frames.jsonl"
    from poseapp.formats.jsonl import write_frames

    write_frames(script_frames, frames)
    out = tmp_path / "s"
    code = main(["teach", "--headless", "--frames", str(script_frames), "--transcript",
                 str(transcript), "-o", str(out)])
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert code == 1
    warnings = [x["message"] for x in lines if x["event"] == "warning"]
    assert any("at least two poses" in w and f"--resume {out}" in w for w in warnings)
    old_frames = len(read_batch(out / store.FRAMES)[0])

    second = tmp_path / "two.tsv"
    write_transcript(second, [Utterance(5.0, 6.0, "girado a la izquierda"),
                              Utterance(8.0, 8.4, "para")])
    code = main(["teach", "--headless", "--frames", str(script_frames), "--transcript",
                 str(second), "--resume", str(out)])
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert code == 0
    session = lines[0]
    assert session["event"] == "session" and session["resumed"] and session["offset"] > 4.6
    trained = [x for x in lines if x["event"] == "trained"][0]
    assert set(trained["frames_per_label"]) == {"STAND_TURNED_FORWARD", "STAND_TURNED_LEFT"}
    all_frames, _ = read_batch(out / store.FRAMES)
    assert len(all_frames) > old_frames
    assert np.all(np.diff(all_frames.t) >= 0)  # the new part is on the clock after the old
    agree(out, Counter(trained["frames_per_label"]))
    code = main(["train", str(out), "-o", str(tmp_path / "m.json")])
    assert code == 0


def test_resume_needs_a_session_folder(tmp_path):
    with pytest.raises(store.SessionFolderError, match="not a session folder"):
        TeachSession(tmp_path / "nothing", ES, resume=True)


def test_settings_are_checked_before_any_work(tmp_path):
    with pytest.raises(ValueError, match="settle"):
        TeachSettings(settle=-1)


PHRASES = ["de pie girado al frente", "girado a la izquierda", "sentado y señalando a la derecha",
           "cambio", "borra eso", "girado", "mirando", "hola"]


@pytest.fixture(scope="module")
def quick_frames():
    return quick()[0]


@settings(max_examples=15, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.floats(0.1, 2.5), st.sampled_from(PHRASES)), min_size=1, max_size=7))
def test_a_real_session_records_what_it_trains_on(tmp_path_factory, quick_frames, said):
    """Random teachers (labels, CHANGE, UNDO, rejected words) through the real labeler and
    session: its segment records, its live counts and the folder's re-fusion agree."""
    utterances, t = [], 0.0
    for gap, text in said:
        start = t + gap
        utterances.append(Utterance(start, start + 0.3 * len(text.split()), text))
        t = utterances[-1].end
    folder = tmp_path_factory.mktemp("prop") / "s"
    session = TeachSession(folder, ES, TeachSettings(min_frames_per_label=10_000))  # no training
    result = run_teach(session, quick_frames, TranscriptFeed(utterances))
    agree(folder, result.counts)
    # what the session would train on (in memory) is exactly the folder read back
    kept, read = session.trainer.labelled_batch(), store.load_session(folder)[0]
    assert list(kept.labels) == list(read.labels)
    for name in ("t", "user", "pos", "orient", "conf"):
        np.testing.assert_array_equal(getattr(kept, name), getattr(read, name))


def test_segment_close_counts_the_frames_of_its_label(tmp_path):
    frames, said = quick()
    session = TeachSession(tmp_path / "s", ES)
    result = run_teach(session, frames, TranscriptFeed(said))
    closes = store.read_events(tmp_path / "s" / store.EVENTS).of(records.SegmentClose)
    assert {c.label: c.frames for c in closes} == dict(result.counts)
