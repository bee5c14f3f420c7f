"""The recognition session: frames -> stable pose events per user -> spoken sentences.

Front ends feed frames with ``on_frame`` and receive one dict per pose event through
``emit``; the teller speaks (or writes WAVs, or prints) without ever blocking the frames.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from poseapp import records
from poseapp.events import PoseEvent
from poseapp.skeleton import Frame

Emit = Callable[[dict[str, Any]], None]


@dataclass(frozen=True)
class UserView:
    """One person as the screen shows them: the announced pose (None before any, or
    UNKNOWN) and its confidence, and the sentence said for it."""

    user: int
    label: str | None
    confidence: float
    sentence: str
    lost: bool = False


@dataclass(frozen=True)
class RecognizeSnapshot:
    """What a screen shows of a recognition session (:meth:`RecognizeSession.snapshot`):
    ``now`` (the last frame's time), ``frames_seen``, the model's ``labels``, one
    :class:`UserView` per person seen, and ``finished``."""

    now: float = 0.0
    frames_seen: int = 0
    labels: tuple[str, ...] = ()
    users: tuple[UserView, ...] = ()
    finished: bool = False


class RecognizeSession:
    """Classifies every frame of every user with ``model`` and announces pose changes."""

    def __init__(
        self,
        model: Any,
        teller: Any | None = None,
        settings: Any | None = None,
        emit: Emit | None = None,
    ) -> None:
        from poseapp.live.tracker import PoseTracker, TrackerSettings

        self.model = model
        self.tracker = PoseTracker(model, settings or TrackerSettings())
        self.teller = teller
        self.language, notice = sentence_language(getattr(model, "language", "es"))
        self.phrases = label_phrases(model)
        self._emit = emit
        if notice and emit is not None:
            emit(records.Notice(message=notice).to_json())
        self.events: list[dict[str, Any]] = []
        self.frames_seen = 0
        self.now = 0.0
        self.finished = False
        self._users: dict[int, UserView] = {}
        self.checked = False
        from poseapp.learning.source_check import SourceCheck

        #: The source's start (convention check, levelling): learning/source_check.py.
        self.source_check = SourceCheck()
        #: Frame-level agreement with ground-truth labels, when the frames carry them.
        self.scored = Counter()

    def on_frame(self, frame: Frame) -> list[dict[str, Any]]:
        out: list[dict[str, Any]] = []
        self.frames_seen += 1  # (counted and timed as it arrives, also while held back)
        self.now = max(self.now, float(frame.t))
        ready = self.source_check(frame)  # held back for the first 2 s, then converted
        self._source_notices()  # (said before the frames it concerns)
        for held in ready:
            out += self._take_frame(held)
        return out

    def _source_notices(self) -> None:
        for message in self.source_check.take_notices():
            if self._emit is not None:
                self._emit(records.Notice(t=round(self.now, 3), message=message).to_json())

    def _take_frame(self, frame: Frame) -> list[dict[str, Any]]:
        if not self.checked:
            from poseapp.live.tracker import check_stream

            self.checked = bool(check_stream(self.model, frame))
        self._users.setdefault(int(frame.user), UserView(int(frame.user), None, 0.0, ""))
        records = [self._announce(event) for event in self.tracker.update(frame)]
        if frame.label is not None:
            current = self.tracker.users.get(frame.user)
            self.scored["frames"] += 1
            self.scored["agree"] += int(current == frame.label)
        return records

    def snapshot(self) -> RecognizeSnapshot:
        """A consistent, immutable view for a screen (cheap: call it every refresh)."""
        labels = tuple(str(c) for c in getattr(self.model, "classes_", ()))
        users = tuple(self._users[u] for u in sorted(self._users))
        return RecognizeSnapshot(self.now, self.frames_seen, labels, users, self.finished)

    def finish(self, now: float) -> None:
        """End of the stream: let the teller say what is pending, then stop it."""
        for ready in self.source_check.flush():  # the frames still held at the start
            self._take_frame(ready)
        self._source_notices()
        self.finished = True
        if self.teller is not None:
            self.teller.close()

    def _announce(self, event: PoseEvent) -> dict[str, Any]:
        from poseapp.live.teller import sentence

        spoken = self.teller.announce(event) if self.teller is not None else None
        several = self.teller.several if self.teller is not None else len(self.tracker.users) > 1
        text = spoken or (
            sentence(event.label, self.language, user=event.user, several=several,
                     phrases=self.phrases)
            if event.label is not None
            else ""
        )
        kind = records.Pose if event.label is not None else records.Lost
        record = kind(
            t=round(float(event.t), 3),
            user=int(event.user),
            label=event.label,
            confidence=round(float(event.confidence), 3),
            sentence=text,
            # Nothing is spoken yet when the pose changes: a "spoken" record follows once
            # the voice really played the sentence (live/teller.py: spoken_record).
            spoken=False,
        ).to_json()
        self._users[int(event.user)] = UserView(
            int(event.user), event.label, round(float(event.confidence), 3), text,
            lost=event.label is None)
        self.events.append(record)
        if self._emit is not None:
            self._emit(record)
        return record


def build_teller(model: Any, voice: str = "speak", voice_out: Any = None,
                 keep_all: bool = False, quiet: bool = True,
                 on_notice: Callable[[str], None] | None = None,
                 on_spoken: Callable[[Any], None] | None = None) -> Any:
    """The one place a Teller is built for a recognition session.

    ``voice``: ``speak`` (the sound device), ``wav`` (files in ``voice_out``) or ``none``
    (no Teller: the records carry the sentences). ``keep_all``: say every announcement
    (replay faster than real time). ``quiet``: the voice-unavailable notice and the
    fallback text go nowhere (the caller shows ``teller.notice`` and the records' sentences
    itself: JSON lines, the screen). ``on_notice(message)``: the notice as soon as it is
    known (before the first announcement when the device is missing); ``on_spoken(Spoken)``:
    after each rendering (``.played``: the audio really went to a sound device).
    """
    if voice == "none":
        return None
    import io
    import os

    from poseapp.live.teller import Teller, make_backend

    language, _ = sentence_language(getattr(model, "language", "es"))
    backend = make_backend(voice_out=voice_out if voice == "wav" else None, language=language)
    phrases = label_phrases(model)
    if not quiet:
        return Teller(backend, language=language, keep_all=keep_all, phrases=phrases,
                      on_notice=on_notice, on_spoken=on_spoken)
    return Teller(
        backend, language=language, keep_all=keep_all, notice_stream=io.StringIO(),
        fallback_stream=open(os.devnull, "w"),  # noqa: SIM115 - closed with the process
        phrases=phrases, on_notice=on_notice, on_spoken=on_spoken,
    )


def sentence_language(language: Any) -> tuple[str, str | None]:
    """The language announcements are said in, and a notice when the model's language has
    no sentences (``train --language fr``): English then, never an error mid-recognition."""
    from poseapp.live.teller import LANGUAGES

    code = str(language or "es").lower().replace("_", "-").split("-")[0]
    if code in LANGUAGES:
        return code, None
    return "en", (f"no sentences for the model's language {str(language)!r} "
                  f"({', '.join(LANGUAGES)} have them): announcing in English")


def label_phrases(model: Any) -> dict[str, str]:
    """The words a teaching session's grammar had for each label (kept in the model)."""
    summary = getattr(model, "training_summary", None) or {}
    phrases = summary.get("label_phrases") if isinstance(summary, dict) else None
    if not isinstance(phrases, dict):
        return {}
    return {str(k): str(v) for k, v in phrases.items() if isinstance(v, str)}


def frame_accuracy(model: Any, frames: Any) -> float | None:
    """Share of labelled, tracked frames the model classifies right, frame by frame (no
    smoothing); None when no frame carries a label. ``frames``: Frames or a FrameBatch."""
    import numpy as np

    from poseapp.skeleton import FrameBatch

    batch = frames if isinstance(frames, FrameBatch) else FrameBatch.from_frames(list(frames))
    if not len(batch):
        return None
    truth = np.array([label is not None for label in batch.labels], dtype=bool) & batch.tracked
    if not truth.any():
        return None
    scored = batch.select(truth)
    predicted = np.asarray(model.predict(scored)).astype(str)
    return float(np.mean(predicted == scored.labels.astype(str)))


def recognition_scores(session: RecognizeSession) -> dict[str, Any]:
    """Agreement of the announced poses with ground-truth frame labels, when there were any."""
    frames = int(session.scored.get("frames", 0))
    agree = int(session.scored.get("agree", 0))
    return {"scored_frames": frames, "stable_accuracy": (agree / frames) if frames else None}
