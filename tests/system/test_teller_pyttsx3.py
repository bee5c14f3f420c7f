"""The pyttsx3 voice (used where the espeak-ng program is absent), run for real through
pyttsx3's espeak driver (libespeak-ng): complete WAVs, nothing on stdout, played into the
PulseAudio null sink and heard there."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import time
import wave

from conftest import require

from poseapp.events import PoseEvent
from poseapp.live.teller import Pyttsx3Backend, SpeakBackend, Teller, make_backend

LABELS = ["SIT_LOOKING_RIGHT", "STAND_TURNED_LEFT", "SIT_POINTING_FORWARD"]


def pyttsx3_works() -> None:
    try:
        import pyttsx3  # noqa: F401
    except ImportError:
        require(False, "pyttsx3 is not installed (pip install -e '.[test]')")


def test_each_sentence_is_a_complete_wav_and_nothing_reaches_stdout(tmp_path):
    """In a child process (pyttsx3's espeak engine lives once per process), with the stdout
    a headless command prints its JSON lines to: only the script's own line comes out."""
    pyttsx3_works()
    script = textwrap.dedent(f"""
        import json, wave
        from pathlib import Path
        from poseapp.events import PoseEvent
        from poseapp.live.teller import Pyttsx3Backend, Teller
        out = Path({str(tmp_path)!r})
        with Teller(Pyttsx3Backend(language="es", directory=out), language="es",
                    keep_all=True) as teller:
            for i, label in enumerate({LABELS!r}):
                teller.announce(PoseEvent(t=float(i), user=1, label=label, confidence=0.9))
            assert teller.wait_idle(60)
        print(json.dumps([[s.text, str(s.path)] for s in teller.spoken]
                         + [teller.notice, teller.errors]))
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert len(lines) == 1 and "Audio saved" not in done.stdout, done.stdout
    import json

    *spoken, notice, errors = json.loads(lines[0])
    assert notice is None and not errors
    assert [text for text, _ in spoken] == [
        "Estás sentado y mirando a la derecha", "Estás de pie y girado a la izquierda",
        "Estás sentado y señalando al frente"]
    lengths = []
    for _, path in spoken:
        with wave.open(path) as wav:
            assert (wav.getframerate(), wav.getnchannels()) == (22050, 1)
            lengths.append(wav.getnframes() / wav.getframerate())
    assert all(1.0 < seconds < 5.0 for seconds in lengths), lengths


def test_the_pyttsx3_voice_is_played_into_the_sink(audio_server, tmp_path, monkeypatch):
    pyttsx3_works()
    import tempfile

    # The teller's temporary WAVs go to a folder of this test's own (not the shared /tmp,
    # where other processes' files would be counted as ours).
    spool = tmp_path / "spool"
    spool.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(spool))
    require(bool(__import__("shutil").which("aplay")), "aplay is missing (alsa-utils)")
    from test_voice_device import bursts, stop, wait_recording

    from poseapp.speech.audio import read_wav

    recording = tmp_path / "heard.wav"
    recorder = audio_server.record(recording)
    wait_recording(recording)
    said = []
    with Teller(Pyttsx3Backend(language="es"), language="es", on_spoken=said.append) as teller:
        for i, label in enumerate(LABELS):
            teller.announce(PoseEvent(t=float(i), user=1, label=label, confidence=0.9))
            assert teller.wait_idle(60)
            time.sleep(0.8)  # a clear silence between announcements
    stop(recorder)
    assert teller.notice is None and not teller.errors
    assert [s.played for s in said] == [True, True, True]
    heard = bursts(read_wav(recording))
    assert len(heard) == 3, heard
    assert all(end - start > 1.0 for start, end in heard), heard
    assert not list(spool.glob("poseapp-say-*.wav"))  # each removed once played


def test_pyttsx3_is_chosen_only_where_the_espeak_ng_program_is_absent(monkeypatch, tmp_path):
    assert isinstance(make_backend(language="es"), SpeakBackend)  # this machine: the program
    monkeypatch.setenv("PATH", str(tmp_path))  # a machine without it
    backend = make_backend(language="es")
    assert isinstance(backend, Pyttsx3Backend) and backend.plays
    wav = make_backend(language="es", voice_out=tmp_path / "w")
    assert isinstance(wav, Pyttsx3Backend) and not wav.plays
