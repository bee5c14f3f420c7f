"""The voice on a real sound device: what the teller says is played into the PulseAudio null
sink and recorded from its monitor (parec); "spoken" is reported only when it was."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from builders import taught_pose_model
from conftest import require_program

from poseapp.events import PoseEvent
from poseapp.live.teller import SpeakBackend, Teller, spoken_record
from poseapp.speech.audio import read_wav

DATA = Path(__file__).resolve().parents[1] / "data"
RATE = 16000


def bursts(samples: np.ndarray, threshold: float = 0.01, gap: float = 0.2,
           rate: int = RATE) -> list[tuple[float, float]]:
    """(start, end) seconds of the stretches with sound (10 ms RMS over ``threshold``),
    joining stretches separated by less than ``gap`` seconds (the pauses between words:
    at most 0.09 s in espeak-ng's sentences of every label in es and ko, while each WAV
    ends in 0.3 s of silence, so sentences said back to back are >= 0.3 s apart however
    fast the machine; 0.35 s, as before, could join them)."""
    hop = rate // 100
    x = samples[: samples.size // hop * hop].astype(np.float64).reshape(-1, hop) / 32768
    loud = np.flatnonzero(np.sqrt((x**2).mean(axis=1)) > threshold)
    out: list[list[float]] = []
    for i in loud:
        t = i / 100
        if out and t - out[-1][1] <= gap:
            out[-1][1] = t + 0.01
        else:
            out.append([t, t + 0.01])
    return [(a, b) for a, b in out]


def wait_recording(path: Path, seconds: float = 10.0) -> None:
    """Wait until parec writes audio (the server can take a second or two to start it)."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if path.exists() and path.stat().st_size > 44 + RATE // 5:
            return
        time.sleep(0.05)
    raise AssertionError("parec recorded nothing")


def stop(recorder: subprocess.Popen) -> None:
    time.sleep(1.5)  # the sink's latency: let the end of the last sentence arrive
    recorder.terminate()
    recorder.wait(10)


def test_the_teller_plays_each_sentence_into_the_sink(audio_server, espeak, tmp_path):
    require_program("aplay")
    recording = tmp_path / "heard.wav"
    recorder = audio_server.record(recording)
    wait_recording(recording)
    said = []
    with Teller(SpeakBackend(language="es"), language="es", on_spoken=said.append) as teller:
        assert teller.notice is None
        for i, label in enumerate(["SIT_LOOKING_RIGHT", "STAND_TURNED_LEFT", "SIT_POINTING_FORWARD"]):
            teller.announce(PoseEvent(t=float(i), user=1, label=label, confidence=0.9))
            assert teller.wait_idle(30)
            time.sleep(0.8)  # a clear silence between announcements
    stop(recorder)
    assert [s.played for s in said] == [True, True, True] and not teller.errors
    heard = bursts(read_wav(recording))
    assert len(heard) == 3, heard
    for (start, end), s in zip(heard, said, strict=True):
        # each sound lasts as long as espeak-ng's rendering of that sentence
        path = tmp_path / "alone.wav"
        subprocess.run([espeak, "-v", "roa/es", "-w", str(path), s.text], check=True)
        ((a, b),) = bursts(read_wav(path))
        assert end - start == pytest.approx(b - a, abs=0.15), s.text
    # ... and each sound lies within its own announcement's rendering (``started`` before
    # espeak-ng, ``ended`` after aplay drained), on one clock: some single offset from the
    # recording's time to monotonic time puts every sound inside its window (how late in
    # its window a sound starts depends on the machine's load, not on the clock).
    latest_offset = min(s.ended - end for (_, end), s in zip(heard, said, strict=True))
    earliest_offset = max(s.started - start for (start, _), s in zip(heard, said, strict=True))
    assert earliest_offset <= latest_offset + 0.1, (heard, [(s.started, s.ended) for s in said])
    assert spoken_record(said[0])["event"] == "spoken"


@pytest.fixture(scope="module")
def recognize_inputs(tmp_path_factory):
    work = tmp_path_factory.mktemp("voice")
    model = work / "model.json"
    taught_pose_model().save(model)
    return model, DATA / "ko-recognize.script"


def recognize(model: Path, script: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "poseapp", "recognize", "--headless", "--model", str(model),
         "--script", str(script)],
        capture_output=True, text=True, env=env, timeout=300, stdin=subprocess.DEVNULL,
    )


def records(stdout: str) -> list[dict]:
    return [json.loads(line) for line in stdout.splitlines() if line.strip()]


def test_recognize_speaks_into_the_sink_and_says_so(audio_server, espeak, recognize_inputs,
                                                     tmp_path):
    require_program("aplay")
    recording = tmp_path / "heard.wav"
    recorder = audio_server.record(recording)
    wait_recording(recording)
    done = recognize(*recognize_inputs, audio_server.env)
    stop(recorder)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""  # nothing from ALSA, aplay or espeak-ng
    out = records(done.stdout)
    poses = [r for r in out if r["event"] == "pose"]
    spoken = [r for r in out if r["event"] == "spoken"]
    assert len(poses) == 3 and not any(r["event"] == "notice" for r in out)
    assert [r["sentence"] for r in spoken] == [r["sentence"] for r in poses]
    assert out[-1]["event"] == "summary" and out[-1]["spoken"] == [r["sentence"] for r in poses]
    heard = bursts(read_wav(recording))
    assert len(heard) == len(spoken), heard  # one sound per sentence said, none more
    for (start, end), r in zip(heard, spoken, strict=True):
        assert end - start > 1.0 and end - start < r["seconds"], r


def test_without_a_sound_device_nothing_is_called_spoken(espeak, recognize_inputs, tmp_path):
    """No server and no card: the notice is the first record, in JSON, and no record says
    "spoken"; ALSA's own messages do not reach stderr."""
    require_program("aplay")
    env = {**os.environ, "PULSE_RUNTIME_PATH": str(tmp_path), "HOME": str(tmp_path)}
    env.pop("PULSE_SERVER", None)
    done = recognize(*recognize_inputs, env)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
    out = records(done.stdout)
    assert out[0]["event"] == "notice" and "voice output unavailable" in out[0]["message"]
    assert "\n" not in out[0]["message"]
    assert not any(r["event"] == "spoken" for r in out)
    assert all(r["spoken"] is False for r in out if r["event"] == "pose")
    assert out[-1]["spoken"] == [] and len([r for r in out if r["event"] == "pose"]) == 3
