"""Typed session records: what goes to ``events.jsonl`` and to the headless JSON lines.

Every record a session reports is one frozen dataclass here, one class per kind. On the
wire a record is a JSON object ``{"event": KIND, "v": SCHEMA_VERSION, ...fields}``
(``to_json``); readers turn such objects back into records with :func:`from_json` and
read whole logs with :func:`read_records`, which skips and counts unknown kinds and
malformed lines instead of failing. The schema is documented in ``docs/records.md``.

Producers (the teaching and recognition sessions, the headless front ends, the demo,
the TUI drivers) build these classes; consumers (the TUI screens, the headless printer,
``poseapp train SESSION_DIR``, bench/) read them back through ``from_json``. Renaming a
field therefore breaks a test here, not a screen silently.

Standard library only (imported by the command line, which must start fast). The field
checks are hand-written (a few lines over ``dataclasses.fields``) rather than pydantic,
whose import costs more than the whole CLI start-up.
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar, Union

from poseapp.defaults import SETTLE_SECONDS
from poseapp.errors import InputError

#: Version of the record schema. Bumped when a field changes meaning or a required field
#: is added; new optional fields and new kinds keep the version (readers ignore what they
#: do not know). History: 1 = the first typed schema (poseapp 0.1).
SCHEMA_VERSION = 1

__all__ = [
    "SCHEMA_VERSION",
    "RECORD_TYPES",
    "Record",
    "RecordError",
    "RecordsRead",
    "from_json",
    "read_records",
    "read_records_file",
]


class RecordError(InputError):
    """A JSON object that is not a valid record of its kind."""


R = TypeVar("R", bound="Record")


@dataclass(frozen=True, kw_only=True)
class Record:
    """Base of all records: ``t`` is seconds on the session clock (0 when not timed)."""

    KIND: ClassVar[str] = ""
    t: float = 0.0

    def to_json(self) -> dict[str, Any]:
        """The record as a JSON-ready dict (``event`` and ``v`` first)."""
        out: dict[str, Any] = {"event": self.KIND, "v": SCHEMA_VERSION}
        for f in dataclasses.fields(self):
            out[f.name] = _plain(getattr(self, f.name))
        return out

    def dumps(self) -> str:
        """One JSON line (no newline)."""
        return json.dumps(self.to_json(), ensure_ascii=False)

    @classmethod
    def from_json(cls: type[R], data: Any) -> R:
        """Build from a JSON object; raises :class:`RecordError` when it does not fit."""
        if not isinstance(data, dict):
            raise RecordError(f"a {cls.KIND} record must be a JSON object")
        kind = data.get("event")
        if cls.KIND and kind != cls.KIND:
            raise RecordError(f"expected a {cls.KIND} record, got {kind!r}")
        values: dict[str, Any] = {}
        for f in dataclasses.fields(cls):
            if f.name not in data:
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                    raise RecordError(f"{cls.KIND} record without {f.name!r}")
                continue
            values[f.name] = _coerce(data[f.name], _hints(cls)[f.name], f"{cls.KIND}.{f.name}")
        return cls(**values)


def _plain(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, float) and value != value:  # NaN is not JSON
        return None
    return value


_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    hints = _HINTS.get(cls)
    if hints is None:
        hints = _HINTS[cls] = typing.get_type_hints(cls)
    return hints


def _coerce(value: Any, hint: Any, where: str) -> Any:
    """Check ``value`` (parsed JSON) against a field's type hint; lists become tuples."""
    origin = typing.get_origin(hint)
    if hint is Any:
        return value
    if origin in (Union, types.UnionType):
        options = typing.get_args(hint)
        if value is None and type(None) in options:
            return None
        for option in options:
            if option is type(None):
                continue
            try:
                return _coerce(value, option, where)
            except RecordError:
                continue
        raise RecordError(f"{where}: unexpected value {_short(value)}")
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise RecordError(f"{where}: expected a number, got {_short(value)}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise RecordError(f"{where}: expected an integer, got {_short(value)}")
        return value
    if hint in (str, bool):
        if not isinstance(value, hint):
            raise RecordError(f"{where}: expected {hint.__name__}, got {_short(value)}")
        return value
    if origin is tuple:
        if not isinstance(value, list):
            raise RecordError(f"{where}: expected a list, got {_short(value)}")
        args = typing.get_args(hint)
        item = args[0] if args else Any
        return tuple(_coerce(v, item, where) for v in value)
    if origin is dict or hint is dict:
        if not isinstance(value, dict):
            raise RecordError(f"{where}: expected an object, got {_short(value)}")
        args = typing.get_args(hint)
        item = args[1] if len(args) == 2 else Any
        return {k: _coerce(v, item, where) for k, v in value.items()}
    raise TypeError(f"records: unsupported field type {hint!r}")  # a bug here, not input


def _short(value: Any) -> str:
    text = json.dumps(value, ensure_ascii=False, default=str)
    return text if len(text) <= 40 else text[:37] + "..."


_TYPES: dict[str, type[Record]] = {}


def record(cls: type[R]) -> type[R]:
    """Register a record class under its ``KIND``."""
    assert cls.KIND and cls.KIND not in _TYPES, cls
    _TYPES[cls.KIND] = cls
    return cls


def _frozen(cls: type[R]) -> type[R]:
    return record(dataclass(frozen=True, kw_only=True)(cls))


# -- teaching: the session and its speech --------------------------------------------------


@_frozen
class Session(Record):
    """First record of a teaching session (or of a resumed part of one)."""

    KIND = "session"
    kind: str = "teach"
    grammar: str = "?"
    settle: float = SETTLE_SECONDS
    features: str = "body"
    frames: str | None = None  # where the frames come from
    speech: str | None = None  # where the speech comes from
    resumed: bool = False  # a continuation of a session already on disk
    offset: float = 0.0  # seconds added to this part's clock (resume: after the old frames)


@_frozen
class Listening(Record):
    """The microphone delivers audio: speech from here on is heard."""

    KIND = "listening"
    device: str | None = None


@_frozen
class Utterance(Record):
    """One recognized (or typed) stretch of speech and what the grammar read in it alone."""

    KIND = "utterance"
    start: float
    end: float
    text: str
    interpretation: dict[str, Any] = field(default_factory=dict)


@_frozen
class Command(Record):
    """The labeler's decision (after joining fragments): LABEL, CHANGE, STOP, UNDO or REJECT."""

    KIND = "command"
    kind: str
    start: float
    end: float
    text: str = ""
    label: str | None = None
    reason: str = ""
    position_inferred: bool = False
    #: REJECT's reason as data: a code of ``poseapp.speech.reasons`` and its parameters
    #: (``reason`` keeps the sentence for readers that do not know the codes).
    reason_code: str = ""
    reason_args: dict[str, Any] = field(default_factory=dict)

    def command(self) -> Any:
        """As the pipeline's :class:`poseapp.events.Command`."""
        from poseapp.events import Command as EventCommand

        return EventCommand(self.kind, self.start, self.end, self.text,  # type: ignore[arg-type]
                            label=self.label, reason=self.reason,
                            position_inferred=self.position_inferred,
                            reason_code=self.reason_code, reason_args=dict(self.reason_args))

    @classmethod
    def of(cls, cmd: Any) -> Command:
        return cls(t=cmd.end, kind=cmd.kind, start=cmd.start, end=cmd.end, text=cmd.text,
                   label=cmd.label, reason=cmd.reason, position_inferred=cmd.position_inferred,
                   reason_code=getattr(cmd, "reason_code", ""),
                   reason_args=dict(getattr(cmd, "reason_args", None) or {}))


@_frozen
class EarlyCommand(Record):
    """A command taken from the recognizer's stable partial result (early commit), before
    the endpointer ended the utterance: what the user is shown at once. ``t``: when it was
    decided; ``start``/``end``: estimates. The ``command`` record of the final result follows
    (exact times: the one training uses), and ``early_corrected`` when it differs."""

    KIND = "early_command"
    kind: str
    start: float
    end: float
    text: str = ""
    label: str | None = None
    position_inferred: bool = False


@_frozen
class EarlyCorrected(Record):
    """The final result did not confirm an early command: ``early_*`` is what was given out
    early, ``kind``/``label``/``text`` what the final result gave (``kind`` None: no command,
    the result was empty or joined into no command)."""

    KIND = "early_corrected"
    early_kind: str
    early_label: str | None = None
    early_text: str = ""
    kind: str | None = None
    label: str | None = None
    text: str = ""


@_frozen
class Rejected(Record):
    """An utterance that is not a command, and why (``reason_code`` and ``reason_args``
    as data, rendered by every front end in the interface language; ``reason`` in words)."""

    KIND = "rejected"
    text: str = ""
    reason: str = ""
    start: float | None = None  # when the rejected speech began (``t`` is its end)
    reason_code: str = ""
    reason_args: dict[str, Any] = field(default_factory=dict)


@_frozen
class SegmentOpen(Record):
    """From ``t`` on, frames are labelled ``label``."""

    KIND = "segment_open"
    label: str
    position_inferred: bool = False


@_frozen
class SegmentClose(Record):
    """The segment of ``label`` ended at ``t``; ``start`` is where it began."""

    KIND = "segment_close"
    label: str
    start: float | None = None
    frames: int | None = None


@_frozen
class Transition(Record):
    """CHANGE: frames from ``t`` until the next label are not used."""

    KIND = "transition"


@_frozen
class SegmentDropped(Record):
    """Frames of ``label`` in ``[start, end)`` are no longer used (UNDO, delete, re-record).

    The frames stay in frames.jsonl; training leaves them out. ``why``: undo | delete |
    rerecord.
    """

    KIND = "segment_dropped"
    label: str
    start: float
    end: float
    why: str = "undo"
    frames: int | None = None


@_frozen
class Warning(Record):
    KIND = "warning"
    message: str


@_frozen
class Notice(Record):
    """Something the user should know that is not a problem with the data."""

    KIND = "notice"
    message: str


@_frozen
class Error(Record):
    """A failure that stopped the session (shown, never a traceback)."""

    KIND = "error"
    message: str


@_frozen
class Trained(Record):
    KIND = "trained"
    model: str
    feature_set: str
    frames_per_label: dict[str, int] = field(default_factory=dict)
    cv_accuracy: float | None = None
    cv_grouping: str | None = None
    feature_set_cv_accuracy: dict[str, Any] | None = None
    tree: dict[str, Any] | None = None


@_frozen
class CrossValidated(Record):
    """The cross-validated model replaced the tree of the ``trained`` record in ``model``
    (pruned as the cross-validation chose; ``changed``: its tree differs from that one)."""

    KIND = "cross_validated"
    model: str
    feature_set: str
    frames_per_label: dict[str, int] = field(default_factory=dict)
    cv_accuracy: float | None = None
    cv_grouping: str | None = None
    feature_set_cv_accuracy: dict[str, Any] | None = None
    tree: dict[str, Any] | None = None
    changed: bool = True


@_frozen
class Abandoned(Record):
    """The session stopped without training (quit, Ctrl+C): the folder is still trainable."""

    KIND = "abandoned"
    reason: str = "quit"


# -- speech loading (TUI) ------------------------------------------------------------------


@_frozen
class SpeechLoading(Record):
    KIND = "speech_loading"


@_frozen
class SpeechReady(Record):
    KIND = "speech_ready"


@_frozen
class SpeechUnavailable(Record):
    KIND = "speech_unavailable"
    message: str


# -- recognition -----------------------------------------------------------------------------


@_frozen
class Pose(Record):
    """A user's stable pose changed; ``sentence`` is what is (or would be) said."""

    KIND = "pose"
    user: int
    label: str | None
    confidence: float = 0.0
    sentence: str = ""
    spoken: bool = False


@_frozen
class Spoken(Record):
    """A sentence the voice really played on a sound device (never for text or WAV files).

    ``t``: the time of its pose event; ``seconds``: how long synthesis and playback took.
    """

    KIND = "spoken"
    user: int
    label: str | None = None
    sentence: str = ""
    seconds: float = 0.0


@_frozen
class Lost(Record):
    """A user left (or tracking failed) after something was announced for them."""

    KIND = "lost"
    user: int
    label: str | None = None
    confidence: float = 0.0
    sentence: str = ""
    spoken: bool = False


@_frozen
class Ready(Record):
    """The recognition session is built (TUI)."""

    KIND = "ready"


@_frozen
class End(Record):
    """The frames ran out (TUI recognition); scores when the frames carried labels."""

    KIND = "end"
    scored_frames: int = 0
    stable_accuracy: float | None = None
    frame_accuracy: float | None = None


@_frozen
class Summary(Record):
    """Last line of ``recognize --headless``."""

    KIND = "summary"
    frames: int
    pose_events: int
    spoken: tuple[str, ...] | None = None
    wavs: tuple[str, ...] | None = None
    notice: str | None = None
    #: The frame source's counters (received, malformed, oversized, dropped).
    source: dict[str, int] | None = None
    #: True when Ctrl+C ended a live source.
    interrupted: bool = False


@_frozen
class DemoResult(Record):
    """Last line of ``demo --headless --json``; ``session`` is None when the demo ran in a
    temporary folder (removed at the end)."""

    KIND = "demo_result"
    session: str | None = None
    frame_accuracy: float | None = None
    stable_accuracy: float | None = None
    announcements: int = 0


RECORD_TYPES: dict[str, type[Record]] = _TYPES


def from_json(data: Any) -> Record | None:
    """The record for a parsed JSON object; None for an unknown kind.

    Raises :class:`RecordError` for something that is not a record (not an object, no
    ``event``, a known kind whose fields do not fit).
    """
    if not isinstance(data, dict):
        raise RecordError("a record must be a JSON object")
    kind = data.get("event")
    if not isinstance(kind, str):
        raise RecordError("a record needs an 'event' string")
    cls = _TYPES.get(kind)
    if cls is None:
        return None
    return cls.from_json(data)


@dataclass
class RecordsRead:
    """What :func:`read_records` found: the records, and what it skipped (never fatal)."""

    records: list[Record] = field(default_factory=list)
    unknown: Counter = field(default_factory=Counter)  # kind -> lines of kinds we do not know
    malformed: list[tuple[int, str]] = field(default_factory=list)  # (line number, why)

    def of(self, cls: type[R]) -> list[R]:
        return [r for r in self.records if isinstance(r, cls)]

    @property
    def skipped(self) -> int:
        return sum(self.unknown.values()) + len(self.malformed)


def read_records(lines: Iterable[str | bytes]) -> RecordsRead:
    """Parse event-log lines. Unknown kinds are counted in ``unknown``; lines that are not
    UTF-8, not JSON, not objects, or records whose fields do not fit go to ``malformed``;
    blank lines are ignored. Never raises for the content of a line."""
    out = RecordsRead()
    for number, line in enumerate(lines, 1):
        if isinstance(line, bytes):
            try:
                line = line.decode("utf-8")
            except UnicodeDecodeError:
                out.malformed.append((number, "not UTF-8 (a torn last line?)"))
                continue
        if not line.strip():
            continue
        try:
            data = json.loads(line)
        except (ValueError, RecursionError):
            out.malformed.append((number, "not JSON"))
            continue
        try:
            rec = from_json(data)
        except RecordError as exc:
            out.malformed.append((number, str(exc)))
            continue
        if rec is None:
            out.unknown[str(data.get("event"))] += 1
        else:
            out.records.append(rec)
    return out


#: Longest event-log line read (bytes); longer lines are skipped as malformed.
MAX_LINE_BYTES = 1 << 20


def _bounded_lines(file: Any, limit: int) -> Iterable[bytes]:
    """Lines of a binary file, each at most ``limit`` bytes (a longer one comes out as
    ``b"\xff"``, which reads as malformed) so one huge line never fills the memory."""
    while True:
        line = file.readline(limit + 1)
        if not line:
            return
        if len(line) > limit and not line.endswith(b"\n"):
            while True:  # skip the rest of the long line
                rest = file.readline(limit)
                if not rest or rest.endswith(b"\n"):
                    break
            yield b"\xff"
            continue
        yield line


def read_records_file(path: Any) -> RecordsRead:
    """:func:`read_records` over a file, read as bytes (a torn multi-byte character at the
    end of a killed session's log spoils only that line; lines over ``MAX_LINE_BYTES``
    are skipped)."""
    with open(path, "rb") as file:
        return read_records(_bounded_lines(file, MAX_LINE_BYTES))
