"""Speech synthesis with espeak-ng, for test and demo audio with known timings.

Commands are synthesized word by word (espeak-ng's Korean is poor on whole phrases),
each word trimmed of its own leading and trailing silence, words joined by a short gap
(~0.1 s: longer gaps make Vosk's endpointer cut one command into several results),
and each command placed at its start time in one 16 kHz mono int16 signal. The actual
timings come back as ``Utterance`` objects (with per-word times), the same type the
recognizer produces, so a test can compare truth and recognition directly.

Trimming is numpy energy trimming, not sox: espeak-ng output is clean synthetic audio
(true digital silence around the word), so a 1 % amplitude threshold finds the word
edges to the sample; it runs in-process (no extra program or temporary file per word)
and the exact sample positions are what the returned timings are made of.
"""

from __future__ import annotations

import functools
import io
import shutil
import subprocess
import wave
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from poseapp.errors import DeviceUnavailable
from poseapp.events import Utterance
from poseapp.speech.audio import TARGET_RATE, to_int16_mono

WORD_GAP = 0.1
TRIM_THRESHOLD = 0.01  # fraction of full scale, like sox's "silence ... 1%"
NOISE_DBFS = -65.0  # noise floor of the rendered timeline (a quiet room); see render_timeline


class SynthError(DeviceUnavailable):
    """espeak-ng is missing or failed, or the timeline is impossible."""


def espeak_program() -> str:
    """Path of espeak-ng, or ``SynthError`` saying how to install it."""
    path = shutil.which("espeak-ng")
    if path is None:
        raise SynthError("espeak-ng is not installed (Debian/Ubuntu: sudo apt install espeak-ng)")
    return path


def trim_silence(samples: np.ndarray, threshold: float = TRIM_THRESHOLD) -> np.ndarray:
    """``samples`` without leading/trailing samples below ``threshold`` of full scale."""
    loud = np.flatnonzero(np.abs(samples.astype(np.int32)) > threshold * 32768)
    if loud.size == 0:
        return samples[:0]
    return samples[loud[0] : loud[-1] + 1]


@functools.lru_cache(maxsize=512)
def _word_audio(word: str, voice: str, speed: int | None) -> np.ndarray:
    command = [espeak_program(), "-v", voice, "--stdout"]
    if speed is not None:
        command += ["-s", str(speed)]
    done = subprocess.run(command + ["--", word], capture_output=True, timeout=30)
    if done.returncode != 0 or len(done.stdout) <= 44:
        reason = done.stderr.decode(errors="replace").strip() or f"exit status {done.returncode}"
        raise SynthError(f"espeak-ng -v {voice} failed on {word!r}: {reason}")
    # espeak-ng --stdout writes a streaming header (sizes 0x7ffff000): read what is there.
    with wave.open(io.BytesIO(done.stdout)) as wav:
        rate = wav.getframerate()
        raw = wav.readframes(wav.getnframes())
    samples = np.frombuffer(raw[: len(raw) // 2 * 2], dtype=np.int16)
    trimmed = trim_silence(to_int16_mono(samples, rate))
    if trimmed.size == 0:
        raise SynthError(f"espeak-ng -v {voice} produced only silence for {word!r}")
    trimmed.setflags(write=False)
    return trimmed


def synthesize_word(word: str, voice: str = "ko", speed: int | None = None) -> np.ndarray:
    """One word as trimmed 16 kHz mono int16 samples (cached, read-only)."""
    return _word_audio(word, voice, speed)


def synthesize_phrase(
    text: str,
    voice: str = "ko",
    word_gap: float = WORD_GAP,
    speed: int | None = None,
    word_by_word: bool = True,
) -> tuple[np.ndarray, list[tuple[str, int, int]]]:
    """Samples of ``text`` and each word's (word, first sample, end sample).

    ``word_by_word=False`` lets espeak-ng say the whole text at once (better for
    languages it speaks well); then the one "word" is the whole text.
    """
    words = text.split() if word_by_word else [" ".join(text.split())]
    if not words or not words[0]:
        raise SynthError("nothing to say: empty text")
    gap = np.zeros(int(round(word_gap * TARGET_RATE)), dtype=np.int16)
    pieces: list[np.ndarray] = []
    spans: list[tuple[str, int, int]] = []
    position = 0
    for index, word in enumerate(words):
        if index:
            pieces.append(gap)
            position += gap.size
        audio = synthesize_word(word, voice, speed)
        pieces.append(audio)
        spans.append((word, position, position + audio.size))
        position += audio.size
    return np.concatenate(pieces), spans


def render_timeline(
    timeline: Sequence[tuple[float, str]],
    voice: str = "ko",
    *,
    word_gap: float = WORD_GAP,
    tail: float = 1.5,
    duration: float | None = None,
    speed: int | None = None,
    word_by_word: bool = True,
    noise_dbfs: float | None = NOISE_DBFS,
    seed: int = 0,
) -> tuple[np.ndarray, list[Utterance]]:
    """Place each ``(start, text)`` command at ``start`` seconds in one signal.

    Returns the samples (16 kHz mono int16; silence between commands, ``tail`` seconds
    after the last, at least ``duration`` seconds long) and the actual timings as
    ``Utterance(start, end, text, words)``. Commands must not overlap.

    ``noise_dbfs`` adds a Gaussian noise floor (seeded: the same audio every time) like
    a quiet room; None leaves digital silence. Without it Vosk sees only its own random
    MFCC dither in the pauses and its endpointing becomes erratic (merged commands).
    Measured with the Korean model (10 commands, 1.5 s pauses, 16 seeds x 2 runs):
    -65 dBFS 32/32 exact, -60 dBFS 17/20, -50 dBFS 0/16 (noise heard as words).
    """
    rendered = []
    previous_end = 0.0
    for start, text in sorted(timeline, key=lambda item: item[0]):
        if start < 0:
            raise SynthError(f"command {text!r} starts at a negative time {start:g}")
        first = int(round(start * TARGET_RATE))
        if first < previous_end * TARGET_RATE:
            raise SynthError(
                f"command {text!r} at {start:g}s overlaps the previous one (ends {previous_end:.3f}s)"
            )
        audio, spans = synthesize_phrase(text, voice, word_gap, speed, word_by_word)
        rendered.append((first, audio, spans, text))
        previous_end = (first + audio.size) / TARGET_RATE
    length = int(round(max(previous_end + tail, duration or 0.0) * TARGET_RATE))
    signal = np.zeros(length, dtype=np.float64)
    truth: list[Utterance] = []
    for first, audio, spans, text in rendered:
        signal[first : first + audio.size] = audio
        words = tuple(
            (w, (first + a) / TARGET_RATE, (first + b) / TARGET_RATE) for w, a, b in spans
        )
        truth.append(Utterance(words[0][1], words[-1][2], " ".join(text.split()), words))
    if noise_dbfs is not None:
        sigma = 32768.0 * 10.0 ** (noise_dbfs / 20.0)
        signal += np.random.default_rng(seed).normal(0.0, sigma, signal.size)
    return np.clip(np.round(signal), -32768, 32767).astype(np.int16), truth


def write_wav(path: str | Path, samples: np.ndarray, rate: int = TARGET_RATE) -> None:
    """Write mono int16 samples as a PCM WAV file."""
    with wave.open(str(path), "wb") as wav:
        wav.setnchannels(1)
        wav.setsampwidth(2)
        wav.setframerate(rate)
        wav.writeframes(np.ascontiguousarray(samples, dtype=np.int16).tobytes())


def synthesize_timeline(
    timeline: Sequence[tuple[float, str]], voice: str, path: str | Path, **options: object
) -> list[Utterance]:
    """Render ``timeline`` (see ``render_timeline``) into the WAV file ``path``; return timings."""
    samples, truth = render_timeline(timeline, voice, **options)  # type: ignore[arg-type]
    write_wav(path, samples)
    return truth


def sequence_timeline(
    texts: Sequence[str],
    voice: str = "ko",
    *,
    pause: float = 2.0,
    lead: float = 0.5,
    word_gap: float = WORD_GAP,
    speed: int | None = None,
    word_by_word: bool = True,
) -> list[tuple[float, str]]:
    """Start times for ``texts`` said one after another, ``pause`` seconds apart."""
    timeline = []
    t = lead
    for text in texts:
        timeline.append((round(t, 4), text))
        audio, _ = synthesize_phrase(text, voice, word_gap, speed, word_by_word)
        t += audio.size / TARGET_RATE + pause
    return timeline
