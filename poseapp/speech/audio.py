"""Audio sources yielding 16 kHz mono int16 bytes: WAV files and the microphone.

``WavSource`` reads any common WAV (8/16/24/32-bit PCM or float, any rate, any number
of channels), mixes to mono and resamples to 16 kHz, then replays it in chunks either
as fast as possible or in real time (sleeping to the audio clock). ``MicSource`` reads
the microphone through sounddevice (PortAudio); when PortAudio or an input device is
missing it raises ``AudioUnavailable`` with one clear line.
"""

from __future__ import annotations

import collections
import queue
import time
from collections.abc import Iterator
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from poseapp.errors import DeviceUnavailable, InputError

TARGET_RATE = 16000
DEFAULT_CHUNK_SECONDS = 0.1
#: Seconds of block arrivals over which the microphone's first-sample time is re-estimated.
ALIGN_WINDOW = 5.0
#: The level reported for digital silence (dBFS).
SILENCE_DBFS = -120.0


def level_dbfs(block: bytes) -> float:
    """RMS level of int16 samples in dB relative to full scale (``SILENCE_DBFS`` for zeros)."""
    samples = np.frombuffer(block[: len(block) // 2 * 2], dtype=np.int16).astype(np.float64)
    if samples.size == 0:
        return SILENCE_DBFS
    rms = float(np.sqrt(np.mean(samples * samples))) / 32768.0
    return max(SILENCE_DBFS, 20.0 * float(np.log10(rms))) if rms > 0 else SILENCE_DBFS


class AudioUnavailable(DeviceUnavailable):
    """No usable audio input (PortAudio missing, no input device, device busy)."""


class WavError(InputError):
    """A WAV file that cannot be read, with a one-line reason."""


def to_int16_mono(samples: np.ndarray, rate: int, target_rate: int = TARGET_RATE) -> np.ndarray:
    """Mix ``samples`` (n,) or (n, channels), any numeric dtype, to mono int16 at ``target_rate``.

    Integer input is scaled from its full range (uint8 is offset binary); float input is
    taken as -1..1. Resampling is polyphase (scipy.signal.resample_poly), anti-aliased.
    """
    data = np.asarray(samples)
    if data.dtype == np.uint8:
        signal = (data.astype(np.float64) - 128.0) / 128.0
    elif np.issubdtype(data.dtype, np.integer):
        signal = data.astype(np.float64) / float(-np.iinfo(data.dtype).min)
    else:
        signal = data.astype(np.float64)
    if signal.ndim == 2:
        signal = signal.mean(axis=1)
    elif signal.ndim != 1:
        raise ValueError(f"expected (n,) or (n, channels) samples, got shape {data.shape}")
    if rate != target_rate and signal.size:
        from scipy.signal import resample_poly

        ratio = Fraction(target_rate, int(rate))
        signal = resample_poly(signal, ratio.numerator, ratio.denominator)
    return np.clip(np.round(signal * 32768.0), -32768, 32767).astype(np.int16)


def read_wav(path: str | Path) -> np.ndarray:
    """The whole WAV file as 16 kHz mono int16 samples. Raises ``WavError``."""
    from scipy.io import wavfile

    path = Path(path)
    if not path.is_file():
        raise WavError(f"{path}: no such file")
    try:
        rate, data = wavfile.read(path)
    except (ValueError, OSError, EOFError) as exc:
        raise WavError(f"{path}: not a readable WAV file ({exc})") from None
    if rate <= 0:
        raise WavError(f"{path}: invalid sample rate {rate}")
    return to_int16_mono(data, rate)


class WavSource:
    """Chunks of 16 kHz mono int16 bytes from a WAV file.

    ``realtime=True`` yields each chunk when its audio would have arrived from a
    microphone (its end on the audio clock), so a session runs at speaking speed;
    otherwise chunks come as fast as the consumer takes them.
    """

    sample_rate = TARGET_RATE

    def __init__(
        self, path: str | Path, realtime: bool = False, chunk: float = DEFAULT_CHUNK_SECONDS
    ) -> None:
        if chunk <= 0:
            raise ValueError("chunk must be positive seconds")
        self.path = Path(path)
        self.realtime = realtime
        self.chunk = chunk
        self.samples = read_wav(self.path)

    @property
    def duration(self) -> float:
        """Length in seconds."""
        return len(self.samples) / self.sample_rate

    def pcm(self) -> bytes:
        """All the audio as one bytes object."""
        return self.samples.tobytes()

    def __iter__(self) -> Iterator[bytes]:
        step = max(1, int(round(self.chunk * self.sample_rate)))
        started = time.monotonic()
        for offset in range(0, len(self.samples), step):
            piece = self.samples[offset : offset + step]
            if self.realtime:
                due = started + (offset + len(piece)) / self.sample_rate
                delay = due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            yield piece.tobytes()


def _import_sounddevice() -> Any:
    try:
        import sounddevice
    except OSError as exc:  # raised at import when the PortAudio library is missing
        raise AudioUnavailable(
            f"cannot use the microphone: PortAudio is missing ({exc}); "
            "install it (Debian/Ubuntu: sudo apt install libportaudio2)"
        ) from None
    return sounddevice


def input_devices() -> list[dict[str, Any]]:
    """The audio input devices PortAudio sees (may be empty). Raises ``AudioUnavailable``."""
    sd = _import_sounddevice()
    try:
        devices = sd.query_devices()
    except sd.PortAudioError as exc:
        raise AudioUnavailable(f"cannot list audio devices: {exc}") from None
    return [dict(d) for d in devices if d.get("max_input_channels", 0) > 0]


class MicSource:
    """Chunks of 16 kHz mono int16 bytes from the microphone (sounddevice RawInputStream).

    PortAudio's callback thread puts raw blocks into a queue; iterating takes them out
    (as in Vosk's test_microphone.py). When the device cannot run at 16 kHz it is opened
    at its default rate and each block is resampled. Use as a context manager or call
    ``open()`` / ``close()``; iteration ends after ``close()``.

    Timing: a device can take seconds to deliver its first block after ``open()`` (1.6-1.9 s
    measured through PulseAudio here), and what was said before that is not recorded.
    ``start_time`` is the ``time.monotonic()`` reading of the first sample delivered: the
    earliest, over the last 5 s of blocks, of (arrival - samples delivered / rate), so a
    block that arrived late does not shift it, while audio lost upstream (an overloaded
    sound server) moves it on instead of putting every later word early. ``level`` is the last block's RMS in dBFS (for a
    level meter), ``device_name`` the device PortAudio opened.
    """

    sample_rate = TARGET_RATE

    def __init__(self, device: int | str | None = None, chunk: float = DEFAULT_CHUNK_SECONDS):
        self.device = device
        self.chunk = chunk
        self.overflows = 0
        self.device_name: str | None = None
        self.start_time: float | None = None
        self.level = SILENCE_DBFS
        self._delivered = 0  # samples at the device rate
        self._estimates: collections.deque[tuple[float, float]] = collections.deque()
        self._queue: queue.Queue[bytes | None] = queue.Queue()
        self._stream: Any = None
        self._device_rate = TARGET_RATE

    def open(self) -> MicSource:
        """Start capturing. Raises ``AudioUnavailable`` with one clear line."""
        if self._stream is not None:
            return self
        sd = _import_sounddevice()
        try:
            info = sd.query_devices(self.device, kind="input")
        except (sd.PortAudioError, ValueError) as exc:
            which = "the default input device" if self.device is None else f"device {self.device!r}"
            raise AudioUnavailable(
                f"no audio input device: cannot use {which} ({exc}); connect a microphone, "
                "or use a WAV file or a timed transcript instead"
            ) from None
        last_error: Exception | None = None
        for rate in (TARGET_RATE, int(info["default_samplerate"])):
            self._device_rate, self._delivered, self.start_time = rate, 0, None
            self._estimates.clear()
            try:
                stream = sd.RawInputStream(
                    samplerate=rate,
                    blocksize=int(rate * self.chunk),
                    device=self.device,
                    dtype="int16",
                    channels=1,
                    callback=self._callback,
                )
                stream.start()
            except (sd.PortAudioError, ValueError) as exc:
                last_error = exc
                continue
            self._stream, self._device_rate = stream, rate
            self.device_name = str(info["name"])
            return self
        raise AudioUnavailable(f"cannot open the microphone {info['name']!r}: {last_error}")

    def _callback(self, indata: Any, frames: int, time_info: Any, status: Any) -> None:
        arrived = time.monotonic()
        if status and status.input_overflow:
            self.overflows += 1
        block = bytes(indata)
        self._delivered += frames
        # When sample 0 would have been taken if every sample since had arrived at once:
        # the earliest such estimate over the last ALIGN_WINDOW seconds (late blocks do not
        # move it; audio the device dropped moves it on, so the times stay on the clock).
        estimate = arrived - self._delivered / self._device_rate
        window = self._estimates
        window.append((arrived, estimate))
        while window and window[0][0] < arrived - ALIGN_WINDOW:
            window.popleft()
        self.start_time = min(e for _, e in window)
        self.level = level_dbfs(block)
        self._queue.put(block)

    def close(self) -> None:
        """Stop capturing and end iteration."""
        if self._stream is not None:
            self._stream.stop()
            self._stream.close()
            self._stream = None
        self._queue.put(None)

    def __enter__(self) -> MicSource:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __iter__(self) -> Iterator[bytes]:
        self.open()
        while True:
            block = self._queue.get()
            if block is None:
                return
            if self._device_rate != TARGET_RATE:
                samples = np.frombuffer(block, dtype=np.int16)
                block = to_int16_mono(samples, self._device_rate).tobytes()
            yield block
