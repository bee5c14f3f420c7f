"""Timed transcripts: speech without a recognizer, for headless sessions and tests.

Format, one utterance per line::

    # comment
    1.20<TAB>2.35<TAB>de pie girado a la derecha

START and END are seconds on the session clock; the two numbers may also be separated
by spaces. Blank lines and ``#`` comment lines are ignored. Utterances must be in time
order and must not overlap. ``TranscriptSource`` replays them as the same
``SpeechStart`` (at START) / ``Utterance`` (at END) events the recognizer produces.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

from poseapp.errors import InputError
from poseapp.events import SpeechStart, Utterance

SpeechEvent = SpeechStart | Utterance
_FIELDS = re.compile(r"\s+")


class TranscriptError(InputError):
    """A malformed transcript: ``file:line: reason``."""


def _seconds(field: str, what: str, where: str) -> float:
    try:
        value = float(field)
    except ValueError:
        raise TranscriptError(f"{where}: {what} {field!r} is not a number of seconds") from None
    if not math.isfinite(value) or value < 0:
        raise TranscriptError(f"{where}: {what} {field!r} must be a finite time >= 0")
    return value


def parse_transcript(text: str, source: str = "<transcript>") -> list[Utterance]:
    """Parse transcript text; ``source`` names it in error messages."""
    utterances: list[Utterance] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        where = f"{source}:{number}"
        fields = _FIELDS.split(line, maxsplit=2)
        if len(fields) < 3 or not fields[2].strip():
            raise TranscriptError(f"{where}: expected START<TAB>END<TAB>TEXT, got {line!r}")
        start = _seconds(fields[0], "start", where)
        end = _seconds(fields[1], "end", where)
        if end < start:
            raise TranscriptError(f"{where}: end {end:g} is before start {start:g}")
        if utterances and start < utterances[-1].end:
            raise TranscriptError(
                f"{where}: starts at {start:g}, before the previous utterance ends "
                f"({utterances[-1].end:g}); utterances must be in time order"
            )
        utterances.append(Utterance(start, end, " ".join(fields[2].split())))
    return utterances


def read_transcript(path: str | Path) -> list[Utterance]:
    """Read a transcript file (UTF-8, BOM allowed). Raises ``TranscriptError``."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise TranscriptError(f"{path}: no such file") from None
    except UnicodeDecodeError as exc:
        raise TranscriptError(f"{path}: not UTF-8 text ({exc.reason})") from None
    except OSError as exc:
        raise TranscriptError(f"{path}: cannot read ({exc.strerror})") from None
    return parse_transcript(text, str(path))


def format_transcript(utterances: Iterable[Utterance]) -> str:
    """Transcript text for ``utterances`` (round-trips through ``parse_transcript``)."""
    return "".join(f"{u.start:.3f}\t{u.end:.3f}\t{u.text}\n" for u in utterances)


def write_transcript(path: str | Path, utterances: Iterable[Utterance]) -> None:
    """Write ``utterances`` as a transcript file."""
    Path(path).write_text(format_transcript(utterances), encoding="utf-8")


def transcript_events(utterances: Iterable[Utterance]) -> list[tuple[float, SpeechEvent]]:
    """``(due time, event)`` pairs in time order: SpeechStart at start, Utterance at end."""
    timed: list[tuple[float, SpeechEvent]] = []
    for u in utterances:
        timed.append((u.start, SpeechStart(u.start)))
        timed.append((u.end, u))
    timed.sort(key=lambda item: item[0])  # stable: a start stays before its own end
    return timed


class TranscriptSource:
    """Replays a transcript as recognizer events.

    ``poll(now)`` returns the events due up to session time ``now`` (for a loop driven by
    a frame clock); iterating yields all of them, sleeping to the clock when
    ``realtime`` is set.
    """

    def __init__(self, utterances: Iterable[Utterance], realtime: bool = False) -> None:
        self._timed = transcript_events(utterances)
        self._next = 0
        self.realtime = realtime

    @classmethod
    def from_file(cls, path: str | Path, realtime: bool = False) -> TranscriptSource:
        return cls(read_transcript(path), realtime)

    @property
    def done(self) -> bool:
        return self._next >= len(self._timed)

    @property
    def end_time(self) -> float:
        """Time of the last event (0 for an empty transcript)."""
        return self._timed[-1][0] if self._timed else 0.0

    def poll(self, now: float) -> list[SpeechEvent]:
        """Events due at or before ``now`` that were not returned yet."""
        events: list[SpeechEvent] = []
        while self._next < len(self._timed) and self._timed[self._next][0] <= now:
            events.append(self._timed[self._next][1])
            self._next += 1
        return events

    def __iter__(self) -> Iterator[SpeechEvent]:
        started = time.monotonic()
        while not self.done:
            due, event = self._timed[self._next]
            if self.realtime:
                delay = started + due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            self._next += 1
            yield event
