"""Teller: sentences, the non-blocking announcement queue, and real espeak-ng WAVs."""

from __future__ import annotations

import io
import threading
import wave
from pathlib import Path

import pytest
from builders import scenario_frames
from conftest import require_program

from poseapp.events import UNKNOWN, PoseEvent
from poseapp.live.teller import (
    PrintBackend,
    SpeakBackend,
    Teller,
    WavBackend,
    find_voice,
    make_backend,
    sentence,
)
from poseapp.live.tracker import PoseTracker


def ev(t: float, user: int, label: str | None) -> PoseEvent:
    return PoseEvent(t=t, user=user, label=label, confidence=0.9)


def wav_info(path: Path) -> tuple[int, float]:
    with wave.open(str(path)) as w:
        return w.getframerate(), w.getnframes() / w.getframerate()


# --- sentences ----------------------------------------------------------------------------


def test_spanish_sentences_follow_the_label_semantics():
    assert sentence("STAND_TURNED_LEFT", "es") == "Estás de pie y girado a la izquierda"
    assert sentence("SIT_POINTING_FORWARD", "es") == "Estás sentado y señalando al frente"
    assert sentence("SIT_LOOKING_RIGHT", "es") == "Estás sentado y mirando a la derecha"
    assert sentence(UNKNOWN, "es") == "No reconozco la postura"
    assert (sentence("SIT_TURNED_RIGHT", "es", user=2, several=True)
            == "La persona 2 está sentada y girada a la derecha")
    assert (sentence(UNKNOWN, "es-ES", user=3, several=True)
            == "No reconozco la postura de la persona 3")


def test_english_and_korean_sentences():
    assert sentence("STAND_TURNED_LEFT", "en") == "You are standing and turned to the left"
    assert (sentence("SIT_POINTING_FORWARD", "en", user=2, several=True)
            == "Person 2 is sitting and pointing forward")
    assert sentence("STAND_LOOKING_LEFT", "ko") == "서서 왼쪽을 보고 있어요"
    assert sentence("SIT_TURNED_RIGHT", "ko", user=2, several=True) == "2번 사람은 앉아서 오른쪽으로 돌아 있어요"
    with pytest.raises(ValueError, match="language"):
        sentence("SIT_TURNED_RIGHT", "fr")


def test_every_label_has_a_distinct_sentence_per_language():
    from poseapp.events import ALL_LABELS

    for lang in ("es", "en", "ko"):
        texts = {sentence(label, lang) for label in ALL_LABELS}
        assert len(texts) == len(ALL_LABELS)


# --- the queue (text backend) -------------------------------------------------------------


def test_simulated_stream_is_announced_exactly_once_per_change(pose_model):  # noqa: F811
    """Tracker + teller over the simulated scenario of test_classifier (real PoseModel):
    no flicker, nothing missed, nothing repeated."""
    tracker = PoseTracker(pose_model)
    out = io.StringIO()
    with Teller(PrintBackend(out), language="es") as teller:
        for frame in scenario_frames():
            for event in tracker.update(frame):
                teller.announce(event)
                # frames come faster than real time here: let the speaker keep up, as it
                # does live (the busy-speaker rule is tested below)
                assert teller.wait_idle(30)
    said = [s.text for s in teller.spoken]
    assert said == [
        "Estás de pie y girado a la izquierda",
        "La persona 2 está de pie y señalando a la derecha",
        "La persona 1 está sentada y señalando al frente",
        "No reconozco la postura de la persona 1",
        "La persona 1 está sentada y mirando a la derecha",
        "La persona 1 está de pie y girada a la izquierda",  # re-found after tracking loss
    ]
    assert out.getvalue().count("\n") == len(said)


def test_same_pose_is_said_again_only_after_it_was_left():
    teller = Teller(PrintBackend(io.StringIO()), language="en")
    assert teller.announce(ev(0.0, 1, "SIT_TURNED_LEFT")) == "You are sitting and turned to the left"
    assert teller.wait_idle(30)
    assert teller.announce(ev(1.0, 1, "SIT_TURNED_LEFT")) is None
    assert teller.announce(ev(2.0, 1, "SIT_TURNED_RIGHT")) is not None
    assert teller.wait_idle(30)
    assert teller.announce(ev(3.0, 1, "SIT_TURNED_LEFT")) is not None
    assert teller.wait_idle(30)
    assert teller.announce(ev(4.0, 1, None)) is None  # lost: silent by default
    assert teller.announce(ev(5.0, 1, "SIT_TURNED_LEFT")) is not None  # came back
    teller.close()
    assert [s.t for s in teller.spoken] == [0.0, 2.0, 3.0, 5.0]


class GatedWavBackend(WavBackend):
    """A real WAV backend that waits for the test to open a gate before each utterance:
    a deliberately slow speaker, so the test decides when it is busy."""

    def __init__(self, directory: Path) -> None:
        super().__init__(language="es", directory=directory)
        self.gate = threading.Event()
        self.started = threading.Event()
        self.rendered = 0  # utterances finished

    def render(self, text, seq, t, user):
        self.started.set()
        assert self.gate.wait(60), "gate never opened"
        try:
            return super().render(text, seq, t, user)
        finally:
            self.rendered += 1


def test_busy_speaker_keeps_only_the_newest_per_user(espeak, tmp_path):
    backend = GatedWavBackend(tmp_path)
    teller = Teller(backend, language="es", several=True)
    assert teller.notice is None
    teller.announce(ev(0.0, 1, "STAND_TURNED_LEFT"))
    assert backend.started.wait(30)  # the speaker is now busy with it
    teller.announce(ev(0.5, 1, "SIT_TURNED_LEFT"))  # dropped: replaced by 1.5
    teller.announce(ev(0.7, 2, "STAND_LOOKING_RIGHT"))  # dropped: replaced by 1.7
    teller.announce(ev(1.5, 1, "SIT_POINTING_FORWARD"))
    teller.announce(ev(1.7, 2, "STAND_POINTING_RIGHT"))
    teller.announce(ev(1.8, 3, "SIT_LOOKING_LEFT"))
    teller.announce(ev(1.9, 3, "STAND_TURNED_LEFT"))  # dropped: replaced by 2.0
    teller.announce(ev(2.0, 3, "SIT_LOOKING_LEFT"))  # replaces 1.9 again
    # the frame path never waited for the speaker: every announce returned while the first
    # sentence was still held at the gate (no clock: a wait would have blocked until it opened)
    assert backend.rendered == 0 and not backend.gate.is_set()
    backend.gate.set()
    teller.close()
    assert [(s.t, s.user) for s in teller.spoken] == [(0.0, 1), (1.5, 1), (1.7, 2), (2.0, 3)]
    assert [(t, u) for t, u, _ in teller.dropped] == [(0.5, 1), (0.7, 2), (1.8, 3), (1.9, 3)]
    for said in teller.spoken:
        assert said.path is not None and said.path.stat().st_size > 1000, said.text
        assert not said.played  # written to a file, not played
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "0001_t0000.000_u1.wav", "0004_t0001.500_u1.wav", "0005_t0001.700_u2.wav",
        "0008_t0002.000_u3.wav"]


def test_returning_to_the_pose_being_said_cancels_the_pending_change(espeak, tmp_path):
    backend = GatedWavBackend(tmp_path)
    teller = Teller(backend, language="es")
    teller.announce(ev(0.0, 1, "STAND_TURNED_LEFT"))
    assert backend.started.wait(30)
    teller.announce(ev(0.5, 1, "SIT_TURNED_LEFT"))
    assert teller.announce(ev(0.9, 1, "STAND_TURNED_LEFT")) is None
    backend.gate.set()
    teller.close()
    assert [s.t for s in teller.spoken] == [0.0]
    assert [t for t, *_ in teller.dropped] == [0.5]


def test_keep_all_renders_every_change_in_order(espeak, tmp_path):
    """For runs faster than real time: nothing dropped, still no repeats."""
    backend = GatedWavBackend(tmp_path)
    teller = Teller(backend, language="es", keep_all=True)
    teller.announce(ev(0.0, 1, "STAND_TURNED_LEFT"))
    assert backend.started.wait(30)
    teller.announce(ev(0.5, 1, "SIT_TURNED_LEFT"))
    assert teller.announce(ev(0.6, 1, "SIT_TURNED_LEFT")) is None  # a repeat
    teller.announce(ev(0.7, 2, "STAND_LOOKING_RIGHT"))
    teller.announce(ev(0.9, 1, "STAND_TURNED_LEFT"))
    assert teller.announce(ev(1.0, 2, None)) is None
    teller.announce(ev(1.1, 2, "STAND_LOOKING_RIGHT"))  # came back: said again
    backend.gate.set()
    teller.close()
    assert [(s.t, s.user) for s in teller.spoken] == [(0.0, 1), (0.5, 1), (0.7, 2), (0.9, 1),
                                                        (1.1, 2)]
    assert not teller.dropped and len(list(tmp_path.glob("*.wav"))) == 5


# --- real espeak-ng -------------------------------------------------------


def test_wav_output_is_real_espeak_speech(espeak, tmp_path):
    with Teller(make_backend(voice_out=tmp_path, language="es"), language="es") as teller:
        assert teller.notice is None
        teller.announce(ev(1.0, 1, "SIT_LOOKING_RIGHT"))
        assert teller.wait_idle(30)
        teller.announce(ev(2.0, 1, UNKNOWN))
    short, long_ = teller.spoken[1].path, teller.spoken[0].path
    rate_long, dur_long = wav_info(long_)
    rate_short, dur_short = wav_info(short)
    assert rate_long == rate_short == 22050
    assert dur_short > 0.5
    assert dur_long > dur_short + 0.3  # "Estás sentado y mirando a la derecha" is longer
    assert not teller.errors


def test_spanish_and_korean_voices_are_found(espeak):
    import subprocess

    def listing(lang: str) -> str:
        return subprocess.run([espeak, f"--voices={lang}"], capture_output=True, text=True,
                              check=True).stdout

    assert find_voice(listing("es"), "es") == "roa/es"  # not the MBROLA voices listed first
    assert find_voice(listing("ko"), "ko") == "ko"
    assert find_voice(listing("en"), "en") is not None  # en-gb / en-us: a regional variant
    assert find_voice(listing("xx"), "xx") is None


def test_korean_wav(espeak, tmp_path):
    with Teller(WavBackend(language="ko", directory=tmp_path), language="ko") as teller:
        teller.announce(ev(0.0, 1, "STAND_LOOKING_LEFT"))
    (spoken,) = teller.spoken
    assert wav_info(spoken.path)[1] > 0.5


def test_speak_backend_plays_on_the_sound_server(espeak, audio_server):
    """Speaking aloud goes through aplay into the sound server: both sentences are played,
    with no notice (no device: tests/system/test_voice_device.py)."""
    require_program("aplay")
    notices = io.StringIO()
    with Teller(SpeakBackend(language="es"), language="es", notice_stream=notices) as teller:
        teller.announce(ev(0.0, 1, "SIT_LOOKING_RIGHT"))
        assert teller.wait_idle(30)
        teller.announce(ev(1.0, 1, "STAND_TURNED_LEFT"))
    assert [s.text for s in teller.played] == ["Estás sentado y mirando a la derecha",
                                               "Estás de pie y girado a la izquierda"]
    assert all(s.path is None for s in teller.spoken) and not teller.errors
    assert teller.notice is None and notices.getvalue() == ""


def test_unusable_voice_output_degrades_to_text(tmp_path):
    blocker = tmp_path / "not-a-dir"
    blocker.write_text("x")
    notices, out = io.StringIO(), io.StringIO()
    teller = Teller(WavBackend(language="es", directory=blocker / "wavs"), language="es",
                    notice_stream=notices)
    assert teller.notice is not None and "text" in teller.notice
    assert notices.getvalue().count("\n") == 1
    assert isinstance(teller.backend, PrintBackend)
    teller.backend.stream = out
    teller.announce(ev(0.0, 1, "SIT_LOOKING_RIGHT"))
    teller.close()
    assert "Estás sentado y mirando a la derecha" in out.getvalue()
    assert teller.spoken[0].path is None


def test_close_writes_everything_pending(espeak, tmp_path):
    teller = Teller(WavBackend(language="en", directory=tmp_path), language="en")
    for user in range(1, 5):
        teller.announce(ev(0.1 * user, user, "STAND_POINTING_RIGHT"))
    teller.close()
    assert len(teller.spoken) == 4 and not teller.dropped  # one per user: none replaced
    assert len(list(tmp_path.glob("*.wav"))) == len(teller.spoken)
    assert teller.announce(ev(9.0, 1, "SIT_TURNED_LEFT")) is None  # closed
