"""Plain data passed between pipeline stages. No behaviour beyond naming.

Times are seconds on the session clock: frames, audio (sample count / rate) and
transcripts all share t = 0 at the start of the session.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

POSITIONS = ("SIT", "STAND")
ACTIONS = ("TURNED", "LOOKING", "POINTING")
DIRECTIONS = ("LEFT", "FORWARD", "RIGHT")
ALL_LABELS: tuple[str, ...] = tuple(
    f"{p}_{a}_{d}" for p in POSITIONS for a in ACTIONS for d in DIRECTIONS
)
UNKNOWN = "UNKNOWN"


def label_name(position: str, action: str, direction: str) -> str:
    """``("STAND", "TURNED", "RIGHT")`` -> ``"STAND_TURNED_RIGHT"``."""
    return f"{position}_{action}_{direction}"


def label_words(label: str) -> str:
    """A label as words for people: ``"ARMS_UP"`` -> ``"arms up"``."""
    return " ".join(part for part in label.lower().split("_") if part)


def is_composed(label: str) -> bool:
    """True for the 18 position/action/direction labels (``split_label`` works)."""
    return label in ALL_LABELS


def split_label(label: str) -> tuple[str, str, str]:
    """``"STAND_TURNED_RIGHT"`` -> ``("STAND", "TURNED", "RIGHT")``."""
    position, action, direction = label.split("_")
    return position, action, direction


@dataclass(frozen=True, slots=True)
class SpeechStart:
    """The recognizer heard speech begin at ``t`` (before the utterance is complete)."""

    t: float


@dataclass(frozen=True, slots=True)
class Hypothesis:
    """The recognizer's partial result ``text`` has not changed since ``since`` and it is
    now ``t`` (reported once per text, after the recognizer's ``stable_partial`` seconds).

    A partial result has no word times: ``since`` (the audio time it last changed) stands
    for the end of its last word. The final result (an ``Utterance``) follows.
    """

    t: float
    text: str
    since: float


@dataclass(frozen=True, slots=True)
class AudioStarted:
    """The microphone delivered its first audio at ``t``: speech from here on is heard."""

    t: float
    device: str | None = None


@dataclass(frozen=True, slots=True)
class Utterance:
    """One recognized stretch of speech: raw text with its start and end times."""

    start: float
    end: float
    text: str
    words: tuple[tuple[str, float, float], ...] = ()  # (word, start, end)


CommandKind = Literal["LABEL", "CHANGE", "STOP", "UNDO", "RESUME", "REJECT"]


@dataclass(frozen=True, slots=True)
class Command:
    """The labeler's reading of an utterance (after joining fragments).

    ``label`` is the full 18-way name for LABEL (position already filled in from the
    session's last position when the speaker left it out); ``reason`` explains REJECT in
    words, ``reason_code`` and ``reason_args`` say it as data (``poseapp.speech.reasons``
    renders them in the interface language).
    """

    kind: CommandKind
    start: float
    end: float
    text: str
    label: str | None = None
    reason: str = ""
    position_inferred: bool = False
    # derived data of ``reason`` (which equality compares): not compared again
    reason_code: str = field(default="", compare=False)
    reason_args: dict = field(default_factory=dict, hash=False, compare=False)


@dataclass(frozen=True, slots=True)
class PoseEvent:
    """The classifier's stable opinion about one user changed.

    ``label`` is a pose name, ``UNKNOWN`` when nothing is confident, or None when
    the user was lost (left the scene or tracking failed).
    """

    t: float
    user: int
    label: str | None
    confidence: float
    probabilities: dict[str, float] = field(default_factory=dict)
