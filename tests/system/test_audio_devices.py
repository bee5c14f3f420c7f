"""The real audio server: PortAudio sees it, a WAV played into the sink reaches the mic."""

from __future__ import annotations

import time

import numpy as np
import pytest
from audio_server import PLAY_LEAD

from poseapp.speech.audio import MicSource, input_devices
from poseapp.speech.synth import write_wav


def test_portaudio_lists_pulse_and_default(audio_server):
    names = {d["name"] for d in input_devices()}
    assert {"pulse", "default"} <= names


def test_a_wav_played_into_the_sink_is_heard_by_the_microphone(audio_server, tmp_path):
    rate = 16000
    t = np.arange(rate) / rate
    tone = (0.4 * 32767 * np.sin(2 * np.pi * 440 * t)).astype(np.int16)
    wav = tmp_path / "tone.wav"
    write_wav(wav, tone)
    blocks = []
    with MicSource() as mic:
        for block in mic:
            blocks.append(block)
            if len(blocks) == 3:
                break
        player = audio_server.play(wav)
        deadline = time.monotonic() + 15
        for block in mic:
            blocks.append(block)
            if player.poll() is not None and len(blocks) > 30 or time.monotonic() > deadline:
                break
    heard = np.frombuffer(b"".join(blocks), dtype=np.int16).astype(np.float64)
    windows = heard[: heard.size // 160 * 160].reshape(-1, 160)  # 10 ms
    rms = np.sqrt((windows**2).mean(axis=1)) / 32767
    loud = rms > 0.2  # the tone's RMS is 0.28; silence is 0
    assert 95 <= loud.sum() <= 101  # the whole second of tone came through, once
    assert rms[:3].max() < 0.01  # and nothing before it


def test_the_microphone_knows_when_its_first_sample_was(audio_server, tmp_path):
    """start_time (monotonic) + samples / rate is when a sound arrived: a tone played at a
    known moment is found there, and the level meter sees it."""
    rate = 16000
    t = np.arange(rate // 2) / rate
    wav = tmp_path / "beep.wav"
    write_wav(wav, (0.4 * 32767 * np.sin(2 * np.pi * 880 * t)).astype(np.int16))
    blocks, levels = [], []
    with MicSource() as mic:
        for block in mic:
            blocks.append(block)
            if len(blocks) == 5:
                break
        quiet = mic.level
        launched = time.monotonic()
        player = audio_server.play(wav)
        for block in mic:
            blocks.append(block)
            levels.append(mic.level)
            if time.monotonic() - launched > 2.0 and player.poll() is not None:
                break
        start = mic.start_time
    heard = np.frombuffer(b"".join(blocks), dtype=np.int16)
    onset = np.flatnonzero(np.abs(heard.astype(np.int32)) > 0.1 * 32767)[0] / rate
    assert start + onset == pytest.approx(launched + PLAY_LEAD, abs=0.15)
    assert quiet < -60 and max(levels) > -15  # the tone's RMS is -11 dBFS
