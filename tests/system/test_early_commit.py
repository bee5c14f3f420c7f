"""Early commit with the real Korean Vosk model and espeak-ng speech: commands taken from
stable partial results before the endpointer ends the utterance, reconciled with the final
results; the session's dataset is the same with and without it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import require_program

from poseapp.events import Command, Hypothesis, SpeechStart, Utterance
from poseapp.speech.asr import SpeechModel, VoskRecognizer
from poseapp.speech.grammar import Grammar
from poseapp.speech.labeler import Labeler, Reconciled
from poseapp.speech.synth import render_timeline, sequence_timeline, synthesize_phrase

#: (text, kind, label, given out early): complete commands are; position-less ones wait
#: (more words could still give them a position).
SESSION = [
    ("일어서 돌아서 왼쪽", "LABEL", "STAND_TURNED_LEFT", True),
    ("변경", "CHANGE", None, True),
    ("돌아서 오른쪽", "LABEL", "STAND_TURNED_RIGHT", False),
    ("변경", "CHANGE", None, True),
    ("앉아 가리켜 전방", "LABEL", "SIT_POINTING_FORWARD", True),
    ("봐 왼쪽", "LABEL", "SIT_LOOKING_LEFT", False),
    ("오른쪽 봐", "LABEL", "SIT_LOOKING_RIGHT", False),
    ("일어서 왼쪽 돌아서", "LABEL", "STAND_TURNED_LEFT", True),
    ("가리켜 오른쪽", "LABEL", "STAND_POINTING_RIGHT", False),
    ("정지", "STOP", None, True),
]


def stream(model: SpeechModel, pcm: bytes, stable: float | None):
    """Feed 0.1 s pieces as a session does; returns [(audio time, command, early)] and the
    reconciliations."""
    grammar = Grammar.load("ko")
    recognizer = VoskRecognizer(model, grammar, stable_partial=stable)
    labeler = Labeler(grammar, join_window=model.endpoint.join_window)
    decided: list[tuple[float, Command, bool]] = []
    reconciled: list[Reconciled] = []

    def take(events: list, final: bool = False) -> None:
        for event in events:
            if isinstance(event, SpeechStart):
                labeler.speech_started(event.t)
            elif isinstance(event, Hypothesis):
                decided.extend((recognizer.time, c, True) for c in labeler.hypothesis(event))
            elif isinstance(event, Utterance):
                decided.extend((recognizer.time, c, False) for c in labeler.feed(event))
        now = None if final else recognizer.time
        decided.extend((recognizer.time, c, False) for c in labeler.flush(now))
        reconciled.extend(labeler.take_reconciled())

    for offset in range(0, len(pcm), 3200):
        take(recognizer.feed(pcm[offset : offset + 3200]))
    take(recognizer.finish(), final=True)
    return decided, reconciled


@pytest.fixture(scope="module")
def session_audio():
    require_program("espeak-ng")
    timeline = sequence_timeline([text for text, *_ in SESSION], "ko", pause=1.5)
    return render_timeline(timeline, "ko")


def test_complete_commands_are_given_out_early_and_confirmed(korean_speech_model,
                                                             session_audio):
    samples, truth = session_audio
    decided, reconciled = stream(korean_speech_model, samples.tobytes(), stable=0.2)
    early = [(at, c) for at, c, is_early in decided if is_early]
    final = [(at, c) for at, c, is_early in decided if not is_early]
    assert [(c.kind, c.label) for _, c in final] == [(k, lab) for _, k, lab, _ in SESSION]
    wanted = [(k, lab) for _, k, lab, soon in SESSION if soon]
    assert [(c.kind, c.label) for _, c in early] == wanted
    assert len(reconciled) == len(wanted) and all(r.agreed for r in reconciled)
    said = {t.text: t for t in truth}  # repeated texts: times checked through the finals
    finals_of_early = [r.final for r in reconciled]
    gains = []
    for (at, command), done in zip(early, finals_of_early, strict=True):
        assert done is not None
        final_at = next(t for t, c in final if c is done)
        assert at < final_at, (command, at, final_at)  # sooner than the endpointer
        gains.append(final_at - at)
        # Estimates: the end is the partial's last change, just after the last word; the
        # start is when speech was heard to begin (late). The final has the word times.
        assert done.end - 0.1 <= command.end <= done.end + 0.6, (command, done)
        assert done.start <= command.start <= command.end
    for (_, command), (text, *_) in zip(final, SESSION, strict=True):
        assert command.end == pytest.approx(said[text].end, abs=0.3) or text == "변경"
    # Latency from the true end of each early-given command to its label event.
    ends = [t.end for t, (*_, soon) in zip(truth, SESSION, strict=True) if soon]
    lags = sorted(at - end for (at, _), end in zip(early, ends, strict=True))
    assert lags[-1] < 0.65 and lags[len(lags) // 2] < 0.5, lags
    assert sorted(gains)[len(gains) // 2] >= 0.2, gains


def test_without_early_commit_nothing_is_given_out_early(korean_speech_model, session_audio):
    samples, _ = session_audio
    decided, reconciled = stream(korean_speech_model, samples.tobytes(), stable=None)
    assert not any(is_early for *_, is_early in decided) and reconciled == []
    assert [(c.kind, c.label) for _, c, _ in decided] == [(k, lab) for _, k, lab, _ in SESSION]


@pytest.mark.parametrize("gap", [0.3, 0.4])
def test_more_words_right_after_a_command_correct_the_early_commit(korean_speech_model, gap,
                                                                   tmp_path):
    """"앉아 가리켜 전방" then, after a short pause, "왼쪽": the partial holds the complete
    command long enough to be given out early, but the endpointer has not ended the utterance
    when "왼쪽" starts, so the final result is "앉아 가리켜 전방 왼쪽": two directions, a
    REJECT. The early command is corrected, and the session's records say so."""
    require_program("espeak-ng")
    first, _ = synthesize_phrase("앉아 가리켜 전방", "ko")
    samples, truth = render_timeline(
        [(0.5, "앉아 가리켜 전방"), (0.5 + len(first) / 16000 + gap, "왼쪽")], "ko")
    decided, reconciled = stream(korean_speech_model, samples.tobytes(), stable=0.2)
    assert [(c.kind, c.label, early) for _, c, early in decided] == [
        ("LABEL", "SIT_POINTING_FORWARD", True), ("REJECT", None, False)]
    (done,) = reconciled
    assert not done.agreed and done.final is not None and done.final.kind == "REJECT"
    assert done.final.text == "앉아 가리켜 전방 왼쪽"
    assert decided[0][0] < truth[1].start + 0.2  # given out before "왼쪽" was heard

    # The same speech through a teaching session: the correction is on record and nothing
    # is labelled by the early command.
    from poseapp.session.teach import TeachSession

    out: list[dict] = []
    grammar = Grammar.load("ko")
    session = TeachSession(tmp_path / "session", grammar, emit=out.append)
    try:
        recognizer = VoskRecognizer(korean_speech_model, grammar, stable_partial=0.2)
        pcm = samples.tobytes()
        for offset in range(0, len(pcm), 3200):
            for event in recognizer.feed(pcm[offset : offset + 3200]):
                session.on_speech(event)
            session.tick(recognizer.time)
        for event in recognizer.finish():
            session.on_speech(event)
        kinds = [r["event"] for r in out if r["event"] in (
            "early_command", "early_corrected", "command", "segment_open", "rejected")]
        assert kinds == ["early_command", "early_corrected", "command", "rejected"]
        fix = next(r for r in out if r["event"] == "early_corrected")
        assert (fix["early_kind"], fix["early_label"], fix["kind"]) == (
            "LABEL", "SIT_POINTING_FORWARD", "REJECT")
        assert session.timeline.commands[-1].kind == "REJECT"
        assert all(c.kind != "LABEL" for c in session.timeline.commands)
    finally:
        session.abandon()


def test_teach_gives_the_same_dataset_with_and_without_early_commit(korean_model, tmp_path):
    """`teach --headless` on a rendered Korean session: early commands come first, the
    command records (exact times), the dataset and the model's frames are identical with
    --early-commit 0 (train SESSION_DIR re-fuses the same commands)."""
    require_program("espeak-ng")
    data = Path(__file__).resolve().parents[1] / "data"
    run = [sys.executable, "-m", "poseapp"]
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache")}
    rendered = subprocess.run([*run, "script", "render", str(data / "ko-teach.script"), "-o",
                               str(tmp_path / "r"), "--audio", "--word-by-word"],
                              capture_output=True, text=True, timeout=300, env=env)
    assert rendered.returncode == 0, rendered.stderr
    logs = {}
    for name, option in (("on", []), ("off", ["--early-commit", "0"])):
        taught = subprocess.run(
            [*run, "teach", "--headless", "--frames", str(tmp_path / "r" / "frames.jsonl"),
             "--audio", str(tmp_path / "r" / "audio.wav"), "--asr-model", korean_model,
             "--grammar", "ko", *option, "-o", str(tmp_path / name)],
            capture_output=True, text=True, timeout=300, env=env, stdin=subprocess.DEVNULL)
        assert taught.returncode == 0, taught.stderr
        logs[name] = [json.loads(line) for line in taught.stdout.splitlines()
                      if line.startswith("{")]
    early = [r for r in logs["on"] if r["event"] == "early_command"]
    # The position-less labels wait for more words; here 정지 gets its final result before
    # its partial has held for 0.2 s.
    assert [(r["kind"], r["label"]) for r in early] == [
        ("LABEL", "STAND_TURNED_LEFT"), ("CHANGE", None), ("CHANGE", None)]
    assert not any(r["event"].startswith("early") for r in logs["off"])
    assert not any(r["event"] == "early_corrected" for r in logs["on"])

    def commands(log):
        return [(r["kind"], r["label"], r["start"], r["end"]) for r in log
                if r["event"] == "command"]

    assert commands(logs["on"]) == commands(logs["off"])
    assert len(commands(logs["on"])) == 6
    # Each early command comes before the final command it announced.
    order = [r["event"] for r in logs["on"] if r["event"] in ("early_command", "command")]
    assert order[:2] == ["early_command", "command"]
    on, off = tmp_path / "on", tmp_path / "off"
    assert (on / "dataset.arff").read_bytes() == (off / "dataset.arff").read_bytes()
    trained = [next(r for r in logs[k] if r["event"] == "trained") for k in ("on", "off")]
    assert trained[0]["frames_per_label"] == trained[1]["frames_per_label"]
    retrained = subprocess.run([*run, "train", str(on), "-o", str(tmp_path / "m.json")],
                               capture_output=True, text=True, timeout=300, env=env)
    assert retrained.returncode == 0, retrained.stderr
