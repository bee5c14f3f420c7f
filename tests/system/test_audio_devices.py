"""The real audio server: PortAudio sees it, a WAV played into the sink reaches the mic."""

from __future__ import annotations

import time

import numpy as np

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
