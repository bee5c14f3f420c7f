"""The headless front end: drive the session objects from files on one shared clock.

Frames come from a file, a script or the simulator; speech comes from a WAV file through
Vosk, a timed transcript, or the microphone. Before each frame at time ``t`` the speech
feed is asked for everything it produced up to ``t``, so frames and speech share the
session's clock exactly as they would live.
"""

from __future__ import annotations

import contextlib
import json
import queue
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, Protocol, TextIO

from poseapp.events import AudioStarted, SpeechStart, Utterance
from poseapp.skeleton import Frame

SpeechEvent = SpeechStart | Utterance | AudioStarted


class SpeechFeed(Protocol):
    """Anything that hands over recognizer events up to a session time."""

    def poll(self, now: float) -> list[SpeechEvent]: ...

    def finish(self) -> list[SpeechEvent]: ...


class NoSpeech:
    """A feed that never hears anything (recognition runs, or frames-only teaching)."""

    def poll(self, now: float) -> list[SpeechEvent]:
        return []

    def finish(self) -> list[SpeechEvent]:
        return []


class TranscriptFeed:
    """Timed transcript lines replayed as recognizer events."""

    def __init__(self, utterances: Iterable[Utterance]) -> None:
        from poseapp.speech.transcript import TranscriptSource

        self._source = TranscriptSource(list(utterances))

    @classmethod
    def from_file(cls, path: str | Path) -> TranscriptFeed:
        from poseapp.speech.transcript import read_transcript

        return cls(read_transcript(path))

    def poll(self, now: float) -> list[SpeechEvent]:
        return self._source.poll(now)

    def finish(self) -> list[SpeechEvent]:
        return self._source.poll(float("inf"))


class AudioFeed:
    """Audio samples (16 kHz mono int16) decoded by a Vosk recognizer as the clock advances."""

    def __init__(self, recognizer: Any, samples: Any, chunk_seconds: float = 0.1) -> None:
        self.recognizer = recognizer
        self.samples = samples
        self.rate = int(recognizer.sample_rate)
        self._fed = 0
        self._step = max(1, int(self.rate * chunk_seconds))

    @classmethod
    def from_wav(cls, path: str | Path, model_path: str | Path, grammar: Any) -> AudioFeed:
        from poseapp.speech.asr import VoskRecognizer
        from poseapp.speech.audio import read_wav

        return cls(VoskRecognizer(model_path, grammar), read_wav(path))

    def poll(self, now: float) -> list[SpeechEvent]:
        events: list[SpeechEvent] = []
        target = min(len(self.samples), int(now * self.rate))
        while self._fed < target:
            end = min(target, self._fed + self._step)
            events += self.recognizer.feed(self.samples[self._fed : end].tobytes())
            self._fed = end
        return events

    def finish(self) -> list[SpeechEvent]:
        events = self.poll(len(self.samples) / self.rate)
        return events + self.recognizer.finish()


class MicFeed:
    """Live microphone audio decoded by a Vosk recognizer, on the session clock.

    A reader thread queues audio blocks as PortAudio delivers them; ``poll(now)`` decodes
    what arrived up to ``now`` (in the caller's thread) and never waits. The recognizer's times are put on
    ``clock`` (default: the process's session clock, the one live frame sources stamp
    with; anything with ``at(monotonic) -> session seconds``) from the time of the
    microphone's first sample (``MicSource.start_time``), so a word said at session time T
    is reported at T. ``level``: the last block's level in dBFS (a level meter).
    """

    def __init__(self, recognizer: Any, mic: Any, clock: Any = None) -> None:
        if clock is None:
            from poseapp.clock import shared_clock

            clock = shared_clock()
        self.recognizer = recognizer
        self.mic = mic
        self.clock = clock
        self._blocks: queue.SimpleQueue[bytes] = queue.SimpleQueue()
        self._held: bytes | None = None  # taken from the queue, not due yet
        self.listening = False  # the first audio block arrived
        self._thread = threading.Thread(target=self._read, name="poseapp-mic", daemon=True)
        self._thread.start()

    @property
    def level(self) -> float:
        return float(getattr(self.mic, "level", -120.0))

    def _read(self) -> None:
        for block in self.mic:
            self._blocks.put(block)

    def _stamp(self) -> None:
        """The recognizer's clock = the session clock at the first sample (refined while the
        first blocks arrive: the earliest estimate wins, see ``MicSource.start_time``)."""
        start = getattr(self.mic, "start_time", None)
        if start is not None:
            self.recognizer.t0 = self.clock.at(start)

    def poll(self, now: float) -> list[SpeechEvent]:
        """Decode the audio that arrived, up to session time ``now`` (as AudioFeed does): a
        block that ends later waits for a later call, so speech never overtakes the frames
        before it (a consumer that fell behind the frames, on a loaded machine, got "stop"
        before frames that came before it, and the session ended without them). The first
        block also gives an ``AudioStarted`` (the session's ``listening`` record: speech
        before it was not heard)."""
        events: list[SpeechEvent] = []
        with contextlib.suppress(queue.Empty):
            while True:
                if self._held is None:
                    self._held = self._blocks.get_nowait()
                block = self._held
                self._stamp()
                ends = self.recognizer.time + len(block) / (2 * self.recognizer.sample_rate)
                if ends > now:
                    break
                self._held = None
                if not self.listening:
                    self.listening = True
                    device = getattr(self.mic, "device_name", None) or getattr(
                        self.mic, "device", None)
                    events.append(AudioStarted(float(self.recognizer.time),
                                               None if device is None else str(device)))
                events += self.recognizer.feed(block)
        return events

    def finish(self) -> list[SpeechEvent]:
        self.close()
        return self.poll(float("inf")) + self.recognizer.finish()

    def close(self) -> None:
        """Stop capturing (idempotent)."""
        close = getattr(self.mic, "close", None)
        if close is not None:
            close()
        self._thread.join(timeout=2.0)


def json_printer(stream: TextIO | None = None) -> Callable[[dict[str, Any]], None]:
    """An ``emit`` callback that prints each event as one JSON line, flushed.

    Thread-safe: the teller reports what it said from its own thread.
    """
    out = stream or sys.stdout
    lock = threading.Lock()

    def emit(record: dict[str, Any]) -> None:
        line = json.dumps(record, ensure_ascii=False, default=str) + "\n"
        with lock:
            out.write(line)
            out.flush()

    return emit


def paced(frames: Iterable[Frame], realtime: bool) -> Iterator[Frame]:
    """Frames as fast as possible, or at the recording's own pace."""
    if not realtime:
        yield from frames
        return
    start = time.monotonic()
    first: float | None = None
    for frame in frames:
        if first is None:
            first = frame.t
        delay = start + (frame.t - first) - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        yield frame


def feed_frames(session: Any, frames: Iterable[Frame], feed: SpeechFeed | None,
                now: float | None = None) -> bool:
    """The one speech-before-frame interleave (headless runner and TUI driver alike).

    Before each frame at time ``t`` the session gets everything the speech feed produced up
    to ``t``, then the frame; with ``now``, the speech up to ``now`` and a clock tick
    follow. Stops as soon as the session finishes (STOP); returns ``session.finished``.
    """
    for frame in frames:
        if feed is not None and _hear(session, feed.poll(frame.t)):
            return True
        session.on_frame(frame)
        if session.finished:
            return True
    if now is not None:
        if feed is not None and _hear(session, feed.poll(now)):
            return True
        session.tick(now)
    return session.finished


def end_speech(session: Any, feed: SpeechFeed | None) -> bool:
    """The input ended: hand over what the feed still holds; returns ``session.finished``."""
    if feed is not None and not session.finished:
        _hear(session, feed.finish())
    return session.finished


def _hear(session: Any, events: Iterable[Any]) -> bool:
    """Give the session each speech event; True as soon as one finishes it (STOP)."""
    for event in events:
        session.on_speech(event)
        if session.finished:
            return True
    return False


def run_teach(session: Any, frames: Iterable[Frame], feed: SpeechFeed, realtime: bool = False):
    """Feed a whole recording through a TeachSession; returns its TeachResult."""
    for frame in paced(frames, realtime):
        if feed_frames(session, (frame,), feed):
            return session.result()
    if end_speech(session, feed):
        return session.result()
    return session.finish(reason="end")


def run_recognize(session: Any, frames: Iterable[Frame], realtime: bool = False) -> list[dict]:
    """Feed a whole recording through a RecognizeSession; returns the pose events."""
    last = 0.0
    for frame in paced(frames, realtime):
        session.on_frame(frame)
        last = frame.t
    session.finish(last)
    return session.events
