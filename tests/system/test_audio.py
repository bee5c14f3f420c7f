"""Audio sources: WAV files of any common format resampled to 16 kHz mono int16,
real-time replay, and the microphone's clear errors when there is no input."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from builders import ManualTime
from conftest import require
from scipy.io import wavfile

from poseapp.speech.audio import (
    TARGET_RATE,
    WavError,
    WavSource,
    read_wav,
    to_int16_mono,
)


def dominant_frequency(samples: np.ndarray, rate: int = TARGET_RATE) -> float:
    spectrum = np.abs(np.fft.rfft(samples.astype(np.float64) * np.hanning(len(samples))))
    return float(np.fft.rfftfreq(len(samples), 1 / rate)[np.argmax(spectrum)])


def sine(rate: int, seconds: float, freq: float = 440.0, amplitude: float = 0.5) -> np.ndarray:
    t = np.arange(int(rate * seconds)) / rate
    return amplitude * np.sin(2 * np.pi * freq * t)


@pytest.mark.parametrize(
    ("rate", "channels", "dtype"),
    [
        (16000, 1, np.int16),
        (44100, 2, np.int16),
        (48000, 1, np.float32),
        (22050, 2, np.int32),
        (8000, 1, np.uint8),
        (11025, 1, np.float64),
    ],
)
def test_wav_formats_become_16k_mono_int16(tmp_path, rate, channels, dtype):
    wave = sine(rate, 0.5)
    if np.issubdtype(dtype, np.floating):
        data = wave.astype(dtype)
    elif dtype == np.uint8:
        data = np.round(wave * 127 + 128).astype(np.uint8)
    else:
        data = np.round(wave * np.iinfo(dtype).max).astype(dtype)
    if channels == 2:
        data = np.stack([data, data], axis=1)
    path = tmp_path / "in.wav"
    wavfile.write(path, rate, data)
    samples = read_wav(path)
    assert samples.dtype == np.int16 and samples.ndim == 1
    assert abs(len(samples) - 8000) <= 1
    assert dominant_frequency(samples) == pytest.approx(440.0, abs=4.0)
    peak = np.abs(samples[500:-500]).max() / 32768
    assert peak == pytest.approx(0.5, abs=0.03)


def test_sox_made_24_bit_stereo_file(tmp_path, sox):
    path = tmp_path / "s24.wav"
    subprocess.run(
        [sox, "-n", "-r", "44100", "-b", "24", "-c", "2", str(path), *["synth", "0.4", "sine", "1k"]],
        check=True,
    )
    samples = read_wav(path)
    assert abs(len(samples) - 6400) <= 1
    assert dominant_frequency(samples) == pytest.approx(1000.0, abs=5.0)


def test_stereo_is_mixed_not_one_channel_taken():
    left = np.full(1600, 10000, dtype=np.int16)
    right = np.full(1600, -2000, dtype=np.int16)
    mono = to_int16_mono(np.stack([left, right], axis=1), TARGET_RATE)
    assert np.all(mono == 4000)


def test_chunks_cover_the_file_exactly(tmp_path):
    data = (np.arange(16000 * 2 + 123) % 1000).astype(np.int16)
    path = tmp_path / "ramp.wav"
    wavfile.write(path, TARGET_RATE, data)
    source = WavSource(path, chunk=0.1)
    chunks = list(source)
    assert [len(c) for c in chunks[:-1]] == [3200] * (len(chunks) - 1)
    assert b"".join(chunks) == data.tobytes() == source.pcm()
    assert source.duration == pytest.approx(len(data) / 16000)


def test_realtime_replay_follows_the_audio_clock(tmp_path, monkeypatch):
    """Each chunk comes when its audio has ended on the audio clock, counted from the start
    (a consumer's own work does not push the schedule back); without realtime, no waiting.
    On a manual clock (builders.ManualTime), so the schedule is checked exactly, at any load."""
    import poseapp.speech.audio as audio_module

    path = tmp_path / "half.wav"
    wavfile.write(path, TARGET_RATE, np.zeros(8000, dtype=np.int16))
    clock = ManualTime()
    monkeypatch.setattr(audio_module, "time", clock)
    started = clock.now
    arrivals = []
    for index, _chunk in enumerate(WavSource(path, realtime=True, chunk=0.1)):
        arrivals.append(round(clock.now - started, 9))
        clock.spend(0.03 if index != 2 else 0.15)  # the consumer's work; once slower than audio
    # a chunk arrives when it has ended; after the slow consumer the next is due at once,
    # and the one after that is back on the audio clock
    assert arrivals == [0.1, 0.2, 0.3, 0.45, 0.5]
    clock.sleeps.clear()
    assert len(list(WavSource(path))) == 5
    assert clock.sleeps == []


def test_bad_wav_files_give_one_line(tmp_path):
    with pytest.raises(WavError, match="no such file"):
        WavSource(tmp_path / "absent.wav")
    text = tmp_path / "notes.wav"
    text.write_text("this is not audio")
    with pytest.raises(WavError) as error:
        read_wav(text)
    assert "not a readable WAV file" in str(error.value) and "\n" not in str(error.value)


def test_no_sound_server_and_no_card_is_one_clear_line(tmp_path):
    """No sound card here: without a sound server PortAudio has no input device, and the
    microphone says so in one line (the working path: tests/system/test_audio_devices.py)."""
    script = textwrap.dedent(
        """
        from poseapp.speech.audio import AudioUnavailable, MicSource
        try:
            MicSource().open().close()
            print("opened")
        except AudioUnavailable as exc:
            print(exc)
        """
    )
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "PULSE_RUNTIME_PATH": str(tmp_path)}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          env=env, timeout=60)
    require(done.stdout.strip() != "opened", "this machine has a sound card")
    assert done.stderr == ""  # no ALSA lines
    lines = done.stdout.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("no audio input device")
    assert "WAV file" in lines[0]


def test_missing_portaudio_is_one_line(tmp_path):
    """sounddevice raises OSError at import when PortAudio is missing; we say so in one line.

    PortAudio is installed here, so a stand-in module raises the same OSError the real
    one raises (sounddevice.py: ``raise OSError('PortAudio library not found')``).
    """
    (tmp_path / "sounddevice.py").write_text("raise OSError('PortAudio library not found')\n")
    script = textwrap.dedent(
        """
        from poseapp.speech.audio import AudioUnavailable, MicSource
        try:
            MicSource().open()
        except AudioUnavailable as exc:
            print(exc)
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        env={"PYTHONPATH": str(tmp_path), "PATH": ""},
        timeout=60,
    )
    assert done.stderr == ""
    lines = done.stdout.strip().splitlines()
    assert len(lines) == 1 and "PortAudio is missing" in lines[0] and "libportaudio2" in lines[0]
