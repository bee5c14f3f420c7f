"""espeak-ng synthesis: trimmed words, commands placed on a timeline, true timings back."""

from __future__ import annotations

import wave

import numpy as np
import pytest

from poseapp.speech.audio import read_wav
from poseapp.speech.synth import (
    WORD_GAP,
    SynthError,
    render_timeline,
    sequence_timeline,
    synthesize_phrase,
    synthesize_timeline,
    synthesize_word,
    trim_silence,
)

LOUD = 0.01 * 32768


def test_trim_silence_cuts_both_ends_only():
    samples = np.zeros(1000, dtype=np.int16)
    samples[100] = 5000
    samples[500] = 2  # quiet sample inside the word is kept
    samples[700] = -5000
    trimmed = trim_silence(samples)
    assert len(trimmed) == 601 and trimmed[0] == 5000 and trimmed[-1] == -5000
    assert trim_silence(np.zeros(10, dtype=np.int16)).size == 0


def test_words_are_trimmed_16k_audio(espeak):
    audio = synthesize_word("앉아", "ko")
    assert audio.dtype == np.int16
    assert 0.2 < len(audio) / 16000 < 1.0
    assert abs(int(audio[0])) > LOUD and abs(int(audio[-1])) > LOUD
    assert synthesize_word("앉아", "ko") is audio  # cached


def test_phrase_joins_words_with_the_gap(espeak):
    audio, spans = synthesize_phrase("일어서 돌아서 왼쪽", "ko")
    assert [w for w, _, _ in spans] == ["일어서", "돌아서", "왼쪽"]
    gap = int(WORD_GAP * 16000)
    assert spans[1][1] - spans[0][2] == gap and spans[2][1] - spans[1][2] == gap
    assert not audio[spans[0][2] : spans[1][1]].any()  # the gap is silence
    assert spans[-1][2] == len(audio)


def test_timeline_places_commands_and_returns_true_timings(espeak, tmp_path):
    path = tmp_path / "t.wav"
    truth = synthesize_timeline([(0.5, "일어서 봐 왼쪽"), (3.0, "변경")], "ko", path, tail=1.0)
    with wave.open(str(path)) as wav:
        assert (wav.getnchannels(), wav.getsampwidth(), wav.getframerate()) == (1, 2, 16000)
    samples = read_wav(path)
    assert [u.text for u in truth] == ["일어서 봐 왼쪽", "변경"]
    assert truth[0].start == 0.5 and truth[1].start == 3.0
    assert [w for w, _, _ in truth[0].words] == ["일어서", "봐", "왼쪽"]
    assert len(samples) == round((truth[1].end + 1.0) * 16000)
    loud = np.flatnonzero(np.abs(samples.astype(np.int32)) > LOUD) / 16000
    assert loud[0] == pytest.approx(0.5, abs=1e-3)
    assert loud[-1] == pytest.approx(truth[1].end, abs=1e-3)
    between = (loud > truth[0].end + 1e-3) & (loud < truth[1].start - 1e-3)
    assert not between.any()  # silence between the commands


def test_sequence_timeline_spaces_commands_by_the_pause(espeak):
    timeline = sequence_timeline(["정지", "변경", "정지"], "ko", pause=1.0, lead=0.25)
    _, truth = render_timeline(timeline, "ko")
    assert truth[0].start == 0.25
    for before, after in zip(truth, truth[1:], strict=False):
        assert after.start - before.end == pytest.approx(1.0, abs=1e-3)


def test_spanish_voice_works_the_same_way(espeak):
    _, truth = render_timeline([(0.2, "de pie girado a la derecha")], "es")
    assert len(truth[0].words) == 6
    _, whole = render_timeline([(0.2, "de pie")], "es", word_by_word=False)
    assert whole[0].words[0][0] == "de pie"


def test_impossible_timelines_and_voices_are_clear_errors(espeak):
    with pytest.raises(SynthError, match="overlaps the previous one"):
        render_timeline([(0.0, "일어서 돌아서 왼쪽"), (0.3, "변경")], "ko")
    with pytest.raises(SynthError, match="negative time"):
        render_timeline([(-1.0, "변경")], "ko")
    with pytest.raises(SynthError, match="espeak-ng -v xx failed"):
        synthesize_word("x", "xx")
    with pytest.raises(SynthError, match="empty text"):
        synthesize_phrase("  ", "ko")
