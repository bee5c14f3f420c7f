"""The teaching screen shows the microphone's level once it delivers audio (real PulseAudio
null sink as the microphone, real Vosk model; sound played into the sink is what it hears)."""

from __future__ import annotations

import wave

import numpy as np
from tuikit import simulator, wait_for

from poseapp.tui.screens.teach import mic_meter


def test_the_meter_spans_silence_to_full_scale():
    assert mic_meter(-120.0) == "mic ········ -99 dB"
    assert mic_meter(0.0) == "mic ████████   0 dB"
    assert mic_meter(-30.0).startswith("mic ████····")


def _tone(path, seconds: float = 3.0, rate: int = 16000, amplitude: float = 0.3) -> None:
    t = np.arange(int(seconds * rate)) / rate
    samples = (amplitude * 32767 * np.sin(2 * np.pi * 440.0 * t)).astype("<i2")
    with wave.open(str(path), "wb") as out:
        out.setnchannels(1)
        out.setsampwidth(2)
        out.setframerate(rate)
        out.writeframes(samples.tobytes())


async def test_listening_shows_a_level_meter_that_rises_with_sound(
        tmp_path, audio_server, korean_model):
    from poseapp.speech.grammar import Grammar
    from poseapp.tui.app import teach_app, teach_driver
    from poseapp.tui.drivers import mic_speech

    ko = Grammar.load("ko")
    driver = teach_driver(tmp_path / "s", ko, simulator(), speech=mic_speech(ko, korean_model))
    app = teach_app(driver)
    async with app.run_test(size=(100, 30)) as pilot:
        screen = app.screen
        await wait_for(pilot, lambda: getattr(screen, "listening", False), timeout=60)
        panel = screen.query_one("#segment")
        await wait_for(pilot, lambda: str(panel.border_subtitle).startswith("mic "), timeout=10)
        tone = tmp_path / "tone.wav"
        _tone(tone)
        player = audio_server.play(tone)
        try:
            await wait_for(pilot, lambda: "████" in str(panel.border_subtitle), timeout=10)
        finally:
            player.wait(timeout=10)
