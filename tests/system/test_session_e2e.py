"""End to end: scripted sessions through the real CLI, real Vosk, real espeak-ng and real files."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import wave
from pathlib import Path

import numpy as np
import pytest

from poseapp.events import Utterance
from poseapp.formats.jsonl import FrameReader
from poseapp.session import store
from poseapp.session.script import iter_script_frames, load_script

DATA = Path(__file__).resolve().parents[1] / "data"


def poseapp(*args: str, timeout: float = 180) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "poseapp", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        stdin=subprocess.DEVNULL,
    )


def events(stdout: str) -> list[dict]:
    return [json.loads(line) for line in stdout.splitlines() if line.strip()]


def commands(records: list[dict]) -> list[tuple[str, str | None]]:
    return [(r["kind"], r["label"]) for r in records if r["event"] == "command"]


KOREAN_COMMANDS = [
    ("LABEL", "STAND_TURNED_LEFT"),
    ("CHANGE", None),
    ("LABEL", "STAND_TURNED_FORWARD"),
    ("CHANGE", None),
    ("LABEL", "STAND_TURNED_RIGHT"),
    ("STOP", None),
]


@pytest.fixture(scope="module")
def korean_session(tmp_path_factory, korean_model):
    """The Korean script rendered to frames + espeak-ng audio, taught through real Vosk."""
    from tests.conftest import require_program

    require_program("espeak-ng")
    work = tmp_path_factory.mktemp("ko")
    render = poseapp(
        "script", "render", str(DATA / "ko-teach.script"), "-o", str(work), "--audio",
        "--word-by-word",
    )
    assert render.returncode == 0, render.stderr
    taught = poseapp(
        "teach", "--headless", "--frames", str(work / "frames.jsonl"),
        "--audio", str(work / "audio.wav"), "--asr-model", korean_model, "--grammar", "ko",
        "-o", str(work / "session"),
    )
    assert taught.returncode == 0, taught.stderr
    return work, events(taught.stdout)


def test_korean_voice_teaching_trains_a_model(korean_session):
    work, records = korean_session
    assert commands(records) == KOREAN_COMMANDS
    inferred = [r["position_inferred"] for r in records if r["event"] == "command"]
    assert inferred[2] and inferred[4] and not inferred[0]
    trained = [r for r in records if r["event"] == "trained"]
    assert len(trained) == 1
    assert set(trained[0]["frames_per_label"]) == {
        "STAND_TURNED_LEFT", "STAND_TURNED_FORWARD", "STAND_TURNED_RIGHT"
    }
    assert min(trained[0]["frames_per_label"].values()) > 90  # about 4 s of each pose
    session = work / "session"
    for name in (store.FRAMES, store.EVENTS, store.DATASET, store.MODEL, store.SUMMARY):
        assert (session / name).stat().st_size > 0, name
    # the ARFF holds exactly the trained frames
    rows = [
        line for line in (session / store.DATASET).read_text().splitlines()
        if line and not line.startswith(("@", "%"))
    ]
    assert len(rows) == sum(trained[0]["frames_per_label"].values())


def test_korean_utterance_times_match_the_spoken_audio(korean_session):
    work, records = korean_session
    spoken = [line.split("\t") for line in (work / "transcript.tsv").read_text().splitlines()]
    heard = [r for r in records if r["event"] == "command"]
    assert len(heard) == len(spoken)
    for cmd, (start, end, _text) in zip(heard, spoken, strict=True):
        assert abs(cmd["start"] - float(start)) < 0.3
        assert abs(cmd["end"] - float(end)) < 0.3


def test_recognizing_another_person_writes_the_expected_announcements(korean_session, tmp_path):
    work, _ = korean_session
    voice = tmp_path / "voice"
    run = poseapp(
        "recognize", "--headless", "--model", str(work / "session" / store.MODEL),
        "--script", str(DATA / "ko-recognize.script"), "--voice-out", str(voice),
    )
    assert run.returncode == 0, run.stderr
    records = events(run.stdout)
    poses = [r["label"] for r in records if r["event"] == "pose"]
    assert poses == ["STAND_TURNED_RIGHT", "STAND_TURNED_LEFT", "STAND_TURNED_FORWARD"]
    summary = records[-1]
    assert summary["event"] == "summary"
    wavs = [Path(p) for p in summary["wavs"]]
    assert len(wavs) == 3
    for path in wavs:
        with wave.open(str(path)) as wav:
            assert wav.getnframes() > wav.getframerate() * 0.3  # a spoken sentence


def test_transcript_and_audio_give_the_same_dataset(korean_session, tmp_path):
    work, _ = korean_session
    by_text = poseapp(
        "teach", "--headless", "--frames", str(work / "frames.jsonl"),
        "--transcript", str(work / "transcript.tsv"), "--grammar", "ko", "-o", str(tmp_path / "s"),
    )
    assert by_text.returncode == 0, by_text.stderr
    assert commands(events(by_text.stdout)) == KOREAN_COMMANDS
    audio_batch, _ = store.load_session(work / "session")
    text_batch, _ = store.load_session(tmp_path / "s")
    audio = dict(zip(np.round(audio_batch.t, 4), audio_batch.labels, strict=True))
    text = dict(zip(np.round(text_batch.t, 4), text_batch.labels, strict=True))
    differing = {t for t in audio.keys() | text.keys() if audio.get(t) != text.get(t)}
    # only frames at segment edges may differ: Vosk's word times are within 0.3 s,
    # so at most 9 frames at each of the 6 edges (3 segment starts, 3 ends)
    assert len(differing) <= 6 * 9
    assert len(audio.keys() & text.keys()) > 300


def test_a_killed_session_can_still_be_trained(tmp_path):
    script = DATA / "es-quick.script"
    session = tmp_path / "killed"
    proc = subprocess.Popen(
        [sys.executable, "-m", "poseapp", "teach", "--headless", "--script", str(script),
         "-o", str(session), "--realtime"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 60
        # wait until the third label (SIT_POINTING_RIGHT) was heard, then some more
        while time.monotonic() < deadline:
            log = session / store.EVENTS
            if log.exists() and "SIT_POINTING_RIGHT" in log.read_text(encoding="utf-8"):
                break
            time.sleep(0.05)
        else:
            pytest.fail("the session never reached its third label")
        time.sleep(2.5)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    assert not (session / store.MODEL).exists()
    batch, _ = store.load_session(session)
    killed_at = max(frame.t for frame in FrameReader(session / store.FRAMES))
    parsed = load_script(script)
    truth = {round(f.t, 4): f.label for f in iter_script_frames(parsed)}
    labelled = dict(zip(np.round(batch.t, 4), batch.labels, strict=True))
    # The script's label utterances are numbers 0, 2 and 4 (CHANGE between them): each labels
    # from its end + 0.5 s settle to the start of the next utterance.
    said = parsed.transcript()
    segments = [(said[i].end + 0.5, said[i + 1].start) for i in (0, 2, 4)]
    expected = [
        t for t in truth
        if t < killed_at - 1.0 and any(a + 0.05 <= t < b - 0.05 for a, b in segments)
    ]
    assert len(expected) > 70
    for t in expected:
        assert labelled.get(t) is not None, t
    for t, label in labelled.items():
        assert truth[t] in (label, None)
    train = poseapp("train", str(session), "-o", str(tmp_path / "model.json"))
    assert train.returncode == 0, train.stderr
    assert (tmp_path / "model.json").exists()


def test_korean_undo_by_voice_takes_the_pose_back_and_train_agrees(tmp_path, korean_model):
    """Real espeak-ng audio of "취소" through real Vosk: UNDO drops the pose taught before
    it; the session's model and `poseapp train SESSION_DIR` know the same two poses."""
    from tests.conftest import require_program

    require_program("espeak-ng")
    render = poseapp("script", "render", str(DATA / "ko-undo.script"), "-o", str(tmp_path),
                     "--audio", "--word-by-word")
    assert render.returncode == 0, render.stderr
    taught = poseapp(
        "teach", "--headless", "--frames", str(tmp_path / "frames.jsonl"),
        "--audio", str(tmp_path / "audio.wav"), "--asr-model", korean_model, "--grammar", "ko",
        "-o", str(tmp_path / "session"),
    )
    assert taught.returncode == 0, taught.stderr
    records = events(taught.stdout)
    assert commands(records) == [
        ("LABEL", "STAND_TURNED_LEFT"), ("CHANGE", None), ("LABEL", "STAND_TURNED_RIGHT"),
        ("UNDO", None), ("LABEL", "SIT_POINTING_FORWARD"), ("STOP", None),
    ]
    dropped = [(r["label"], r["why"]) for r in records if r["event"] == "segment_dropped"]
    assert dropped == [("STAND_TURNED_RIGHT", "undo")]
    trained = [r for r in records if r["event"] == "trained"][0]
    assert set(trained["frames_per_label"]) == {"STAND_TURNED_LEFT", "SIT_POINTING_FORWARD"}
    retrained = poseapp("train", str(tmp_path / "session"), "-o", str(tmp_path / "m.json"))
    assert retrained.returncode == 0, retrained.stderr
    from poseapp.learning.model import PoseModel

    model = PoseModel.load(tmp_path / "m.json")
    assert set(model.classes_) == set(trained["frames_per_label"])


def test_microphone_feed_reports_listening_before_what_it_hears(tmp_path, korean_model):
    """A MicFeed over real audio blocks (a WAV read as the microphone would deliver it):
    the session writes `listening` once audio arrives, before any utterance."""
    from poseapp.session.runner import MicFeed, run_teach
    from poseapp.session.teach import TeachSession
    from poseapp.speech.asr import VoskRecognizer
    from poseapp.speech.audio import WavSource
    from poseapp.speech.grammar import Grammar
    from poseapp.speech.synth import render_timeline, sequence_timeline, write_wav
    from tests.conftest import require_program

    require_program("espeak-ng")
    ko = Grammar.load("ko")
    samples, _ = render_timeline(sequence_timeline(["일어서 돌아서 왼쪽", "정지"], "ko"), "ko")
    write_wav(tmp_path / "said.wav", samples)
    script = load_script(DATA / "ko-teach.script")
    feed = MicFeed(VoskRecognizer(korean_model, ko), WavSource(tmp_path / "said.wav"))
    feed._thread.join(timeout=30)  # the reader thread has queued every block
    session = TeachSession(tmp_path / "s", ko)
    run_teach(session, iter_script_frames(script), feed)
    log = [json.loads(x) for x in (tmp_path / "s" / "events.jsonl").read_text().splitlines()]
    kinds = [r["event"] for r in log]
    assert "listening" in kinds and "utterance" in kinds
    assert kinds.index("listening") < kinds.index("utterance")
    assert log[kinds.index("listening")]["t"] == 0.0


def test_microphone_speech_never_overtakes_the_frames(tmp_path, korean_model):
    """Audio that has arrived is decoded only up to the time asked for (the next frame's),
    as from a WAV file: a session that fell behind its frames (a loaded machine) does not
    hear "stop" before the frames that came before it, which it then never recorded."""
    from poseapp.session.runner import MicFeed
    from poseapp.speech.asr import VoskRecognizer
    from poseapp.speech.audio import WavSource
    from poseapp.speech.grammar import Grammar
    from poseapp.speech.synth import render_timeline, write_wav
    from tests.conftest import require_program

    require_program("espeak-ng")
    samples, truth = render_timeline([(0.5, "정지")], "ko")
    write_wav(tmp_path / "stop.wav", samples)
    feed = MicFeed(VoskRecognizer(korean_model, Grammar.load("ko")),
                   WavSource(tmp_path / "stop.wav"))
    feed._thread.join(timeout=30)  # all the audio has arrived: the consumer is behind it
    said = truth[0].end
    before = feed.poll(said)  # the frame at the end of the word: its result is not due
    assert feed.recognizer.time <= said
    assert not [e for e in before if isinstance(e, Utterance)]
    after = feed.poll(len(samples) / 16000) + feed.finish()
    assert [e.text for e in after if isinstance(e, Utterance)] == ["정지"]
