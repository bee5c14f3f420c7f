"""The endpoint delays setting reaches Vosk: the same commands end sooner with shorter rules."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import require_program

from poseapp import defaults
from poseapp.events import SpeechStart, Utterance
from poseapp.speech.asr import EndpointDelays, SpeechModel, VoskRecognizer
from poseapp.speech.grammar import Grammar
from poseapp.speech.labeler import Labeler
from poseapp.speech.synth import render_timeline, sequence_timeline, synthesize_phrase

TEXTS = ["일어서 돌아서 왼쪽", "변경", "앉아 가리켜 전방", "정지"]


def finals(model: SpeechModel, pcm: bytes) -> list[tuple[float, str]]:
    """(audio time fed when each final result came, its text)."""
    recognizer = VoskRecognizer(model, Grammar.load("ko"))
    step, out = 1600, []
    for offset in range(0, len(pcm), step):
        for event in recognizer.feed(pcm[offset : offset + step]):
            if isinstance(event, Utterance) and event.text:
                out.append((recognizer.time, event.text))
    return out


def test_shorter_endpoint_delays_end_the_utterances_sooner(korean_model, korean_speech_model):
    require_program("espeak-ng")
    samples, truth = render_timeline(sequence_timeline(TEXTS, "ko", pause=1.5), "ko")
    pcm = samples.tobytes()
    slow = finals(SpeechModel.load(korean_model, endpoint=None), pcm)  # the model's 0.5/1/2
    fast = finals(korean_speech_model, pcm)  # poseapp's default delays
    assert [text for _, text in slow] == [text for _, text in fast] == TEXTS
    ends = np.array([u.end for u in truth])
    slow_lag = np.array([t for t, _ in slow]) - ends
    fast_lag = np.array([t for t, _ in fast]) - ends
    assert np.all(fast_lag > 0) and np.all(fast_lag <= slow_lag)
    assert np.median(slow_lag) - np.median(fast_lag) >= 0.2, (slow_lag, fast_lag)


def stream(model: SpeechModel, pcm: bytes, labeler: Labeler, tell_speech: bool = True):
    """Feed 0.1 s pieces as a session does (``flush(now)`` after each); returns the
    utterances and (audio time fed when decided, command)."""
    recognizer = VoskRecognizer(model, labeler.grammar)
    heard, decided = [], []
    for offset in range(0, len(pcm), 3200):
        for event in recognizer.feed(pcm[offset : offset + 3200]):
            if isinstance(event, SpeechStart) and tell_speech:
                labeler.speech_started(event.t)
            elif isinstance(event, Utterance):
                heard.append(event)
                decided += [(recognizer.time, c) for c in labeler.feed(event)]
        decided += [(recognizer.time, c) for c in labeler.flush(recognizer.time)]
    for event in recognizer.finish():
        if isinstance(event, Utterance):
            decided += [(recognizer.time, c) for c in labeler.feed(event)]
    return heard, decided + [(recognizer.time, c) for c in labeler.flush()]


def test_a_command_cut_in_two_joins_with_the_default_window(korean_speech_model):
    """0.3 s between words: the default endpointer cuts commands in two ("앉아 가리켜 |
    전방"), and the result of the second part comes 0.6-0.8 s after its last word, past the
    join window measured from the first part's end; the labeler holds the first part while
    speech is in progress, and joins."""
    require_program("espeak-ng")
    grammar = Grammar.load("ko")
    script = [
        ("일어서 돌아서 왼쪽", "LABEL", "STAND_TURNED_LEFT"), ("변경", "CHANGE", None),
        ("돌아서 오른쪽", "LABEL", "STAND_TURNED_RIGHT"), ("변경", "CHANGE", None),
        ("앉아 가리켜 전방", "LABEL", "SIT_POINTING_FORWARD"),
        ("봐 왼쪽", "LABEL", "SIT_LOOKING_LEFT"), ("오른쪽 봐", "LABEL", "SIT_LOOKING_RIGHT"),
        ("일어서 왼쪽 돌아서", "LABEL", "STAND_TURNED_LEFT"),
        ("가리켜 오른쪽", "LABEL", "STAND_POINTING_RIGHT"), ("정지", "STOP", None),
    ]
    timeline = sequence_timeline([t for t, _, _ in script], "ko", pause=1.5, word_gap=0.3)
    samples, truth = render_timeline(timeline, "ko", word_gap=0.3)
    assert korean_speech_model.endpoint == EndpointDelays(*defaults.ENDPOINT_DELAYS)
    window = korean_speech_model.endpoint.join_window
    assert window == defaults.JOIN_WINDOW_SECONDS
    heard, decided = stream(korean_speech_model, samples.tobytes(), Labeler(grammar, window))
    assert len(heard) >= len(script) + 3  # really cut: the test exercises the join
    assert [(c.kind, c.label) for _, c in decided] == [(k, lab) for _, k, lab in script]
    for (at, command), said in zip(decided, truth, strict=True):
        assert abs(command.start - said.start) < 0.3 and abs(command.end - said.end) < 0.3
        assert said.end < at < said.end + window + 0.8  # decided soon after the end
    # Without the hold a first part is given out alone before its rest's result.
    _, unheld = stream(korean_speech_model, samples.tobytes(), Labeler(grammar, window),
                       tell_speech=False)
    assert sum(c.kind == "REJECT" for _, c in unheld) >= 2


@pytest.mark.parametrize("pause", [0.6, 1.0])
def test_a_pause_mid_command_joins_within_the_default_window(korean_speech_model, pause):
    """A person stops mid-command ("일어서 돌아서 ... 왼쪽"): the endpointer ends the first
    part, the default join window (rule 4 + 0.3 s) joins the second, streamed as live."""
    require_program("espeak-ng")
    first, _ = synthesize_phrase("일어서 돌아서", "ko")
    second = 0.5 + len(first) / 16000 + pause
    samples, truth = render_timeline([(0.5, "일어서 돌아서"), (second, "왼쪽")], "ko")
    grammar = Grammar.load("ko")
    heard, decided = stream(korean_speech_model, samples.tobytes(),
                            Labeler(grammar, defaults.JOIN_WINDOW_SECONDS))
    assert [u.text for u in heard] == ["일어서 돌아서", "왼쪽"]
    assert [(c.kind, c.label) for _, c in decided] == [("LABEL", "STAND_TURNED_LEFT")]
    (at, command), = decided
    assert abs(command.start - truth[0].start) < 0.3 and abs(command.end - truth[1].end) < 0.3
    assert at < truth[1].end + 1.0  # decided when the second part's result came


def test_teach_takes_the_endpoint_delays_option(korean_model, tmp_path):
    """--endpoint-delays reaches the model: the session is taught through a view of the
    model whose conf carries them (in the cache), with every command still right."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    require_program("espeak-ng")
    data = Path(__file__).resolve().parents[1] / "data"
    run = [sys.executable, "-m", "poseapp"]
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache")}
    rendered = subprocess.run([*run, "script", "render", str(data / "ko-teach.script"), "-o",
                               str(tmp_path / "r"), "--audio", "--word-by-word"],
                              capture_output=True, text=True, timeout=300, env=env)
    assert rendered.returncode == 0, rendered.stderr
    taught = subprocess.run(
        [*run, "teach", "--headless", "--frames", str(tmp_path / "r" / "frames.jsonl"),
         "--audio", str(tmp_path / "r" / "audio.wav"), "--asr-model", korean_model,
         "--grammar", "ko", "--endpoint-delays", "0.3,0.8,1.3", "-o", str(tmp_path / "s")],
        capture_output=True, text=True, timeout=300, env=env, stdin=subprocess.DEVNULL)
    assert taught.returncode == 0, taught.stderr
    kinds = [json.loads(line)["kind"] for line in taught.stdout.splitlines()
             if '"event": "command"' in line]
    assert kinds == ["LABEL", "CHANGE", "LABEL", "CHANGE", "LABEL", "STOP"]
    (view,) = (tmp_path / "cache" / "poseapp" / "vosk").iterdir()
    conf = (view / "conf" / "model.conf").read_text()
    assert "--endpoint.rule3.min-trailing-silence=0.8" in conf
    bad = subprocess.run([*run, "teach", "--endpoint-delays", "1,0.5,2"], capture_output=True,
                         text=True, timeout=60)
    assert bad.returncode == 2 and "increasing" in bad.stderr and "Traceback" not in bad.stderr
