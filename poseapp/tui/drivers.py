"""Glue between the TUI's timers and the session objects (no Textual here).

- a :class:`SessionClock` (wall time x speed, or manual for tests);
- frame sources stepped to the clock: :class:`SimulatorSource` (live simulated people) and
  :class:`ReplaySource` (a recording or a rendered script);
- :class:`SimulatorControl`: what the steering keys do to a ``BodySimulator``;
- drivers: :class:`TeachDriver` and :class:`RecognizeDriver` feed the session objects in one
  dedicated thread, so the screen's frame path never waits on speech recognition, disk,
  or training. The UI thread only steps the frame source, keeps the latest frame per user
  for drawing, and drains the session's event records from a queue.

Speech feeds follow ``poseapp.session.runner.SpeechFeed`` (``poll(now)``, ``finish()``).
A feed may be given as a factory (a callable) that is run in the session thread: loading
a Vosk model or synthesizing audio then does not delay the first screen.
"""

from __future__ import annotations

import contextlib
import queue
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from poseapp import records
from poseapp.clock import shared_clock
from poseapp.defaults import FRAME_RATE
from poseapp.events import ACTIONS, DIRECTIONS, Utterance, label_name, split_label
from poseapp.session.recognize import frame_accuracy, recognition_scores
from poseapp.session.runner import MicFeed, end_speech, feed_frames
from poseapp.skeleton import Frame

if TYPE_CHECKING:
    from poseapp.session.recognize import RecognizeSession
    from poseapp.session.teach import TeachSession

#: Typed phrases last this long per word on the session clock (as the script transcripts).
SECONDS_PER_WORD = 0.38
MIN_UTTERANCE_SECONDS = 0.45
#: A user whose last frame is older than this (session seconds) is no longer drawn.
STALE_AFTER = 0.7
#: The most frames a source hands over in one pump (a stalled UI catches up in steps).
MAX_FRAMES_PER_PUMP = 90


class SessionClock:
    """Session seconds: wall time since :meth:`start` times ``speed``, or manual (tests)."""

    def __init__(self, speed: float = 1.0, manual: bool = False) -> None:
        if speed <= 0:
            raise ValueError("speed must be positive")
        self.speed = float(speed)
        self.manual = manual
        self._start: float | None = None
        self._manual_now = 0.0

    @property
    def started(self) -> bool:
        return self.manual or self._start is not None

    def start(self) -> None:
        if self._start is None:
            # At normal speed the session's time is the process's session clock: the one live
            # frame sources (stdin, UDP, OSC, camera) and the microphone stamp on, so a word
            # heard at T labels the frames that arrived at T + settle.
            self._start = shared_clock().origin if self.speed == 1.0 else time.monotonic()

    def now(self) -> float:
        if self.manual:
            return self._manual_now
        if self._start is None:
            return 0.0
        return (time.monotonic() - self._start) * self.speed

    def advance(self, seconds: float) -> None:
        """Move a manual clock forward (tests and scripted stepping)."""
        if not self.manual:
            raise RuntimeError("only a manual clock can be advanced by hand")
        self._manual_now += float(seconds)


# -- frame sources ---------------------------------------------------------------------------


class SimulatorSource:
    """Live frames from one or more ``BodySimulator``s, stepped up to the clock's time."""

    def __init__(self, sims: Any | Sequence[Any]) -> None:
        self.sims = list(sims) if isinstance(sims, Sequence) else [sims]
        if not self.sims:
            raise ValueError("SimulatorSource needs at least one BodySimulator")
        self.rate = float(self.sims[0].rate)
        self.done = False

    def due(self, now: float) -> list[Frame]:
        frames: list[Frame] = []
        for sim in self.sims:
            n = int((now - sim.t) * sim.rate) + 1 if sim.t <= now else 0
            n = min(n, MAX_FRAMES_PER_PUMP)
            if n == 1:
                frames.append(sim.step())
            elif n > 1:
                batch = sim.run(n)
                frames.extend(batch.frame(i) for i in range(n))
        frames.sort(key=lambda f: f.t)
        return frames


class ReplaySource:
    """Frames of a recording (any iterable of Frame in time order), released by the clock."""

    def __init__(self, frames: Iterable[Frame], rate: float = FRAME_RATE) -> None:
        self._frames: Iterator[Frame] = iter(frames)
        self._next: Frame | None = None
        self.rate = rate
        self.done = False

    def due(self, now: float) -> list[Frame]:
        out: list[Frame] = []
        while len(out) < MAX_FRAMES_PER_PUMP:
            if self._next is None:
                self._next = next(self._frames, None)
                if self._next is None:
                    self.done = True
                    break
            if self._next.t > now:
                break
            out.append(self._next)
            self._next = None
        return out


FrameSource = SimulatorSource | ReplaySource


@dataclass
class SimulatorControl:
    """The steering keys' effect on one simulated body: pose parts and where it walks."""

    sim: Any
    step_m: float = 0.3

    @property
    def label(self) -> str:
        return self.sim.pose

    def _set(self, position: str | None = None, action: str | None = None,
             direction: str | None = None) -> str:
        p, a, d = split_label(self.sim.pose)
        label = label_name(position or p, action or a, direction or d)
        if label != self.sim.pose:
            self.sim.set_pose(label)
        return label

    def set_position(self, position: str) -> str:
        """``SIT`` or ``STAND``, keeping the action and direction."""
        if position not in ("SIT", "STAND"):
            raise ValueError(f"unknown position {position!r}")
        return self._set(position=position)

    def set_action(self, action: str) -> str:
        if action not in ACTIONS:
            raise ValueError(f"unknown action {action!r}")
        return self._set(action=action)

    def set_direction(self, direction: str) -> str:
        if direction not in DIRECTIONS:
            raise ValueError(f"unknown direction {direction!r}")
        return self._set(direction=direction)

    def walk(self, dx: float, dz: float) -> tuple[float, float]:
        """Walk ``step_m`` metres along (dx, dz) from the current target (clipped to the area)."""
        x, z = self.sim.position
        return self.sim.set_target_position(x + dx * self.step_m, z + dz * self.step_m)


# -- live speech -----------------------------------------------------------------------------


def mic_speech(grammar: Any, model_path: Any = None, device: int | str | None = None,
               **recognizer: Any) -> Callable[[], MicFeed]:
    """A factory of :class:`~poseapp.session.runner.MicFeed` for :class:`TeachDriver`: finding and loading the Vosk
    model (``model_path`` None: the installed one for the grammar's language) and opening the
    microphone happen in the session thread; a failure becomes a notice, typing still works.
    ``recognizer``: ``endpoint`` (EndpointDelays) and the recognizer's options (``stable_partial``)."""

    def make() -> MicFeed:
        from poseapp.speech.asr import VoskRecognizer
        from poseapp.speech.audio import MicSource
        from poseapp.speech.vosk_models import resolve_model

        path: Any = resolve_model(model_path, language=grammar.language)
        if recognizer.get("endpoint") is not None:  # teach --endpoint-delays
            from poseapp.speech.asr import SpeechModel

            path = SpeechModel.load(path, endpoint=recognizer["endpoint"])
        options = {k: v for k, v in recognizer.items() if k != "endpoint"}
        return MicFeed(VoskRecognizer(path, grammar, **options), MicSource(device).open())

    return make


# -- drivers ---------------------------------------------------------------------------------


def typed_utterance(text: str, now: float) -> Utterance:
    """A typed phrase as if spoken from ``now`` for a short, word-count based time."""
    seconds = max(MIN_UTTERANCE_SECONDS, SECONDS_PER_WORD * len(text.split()))
    return Utterance(start=round(now, 3), end=round(now + seconds, 3), text=text.strip())


@dataclass(frozen=True)
class Snapshot:
    """What the screen shows of the session, published by the session thread.

    ``segment``: the label being recorded, or None; ``state``: waiting | recording |
    transition | training | finished; ``scores``: per user, the tracker's smoothed
    probability of every pose (recognition).
    """

    now: float = 0.0
    frames_seen: int = 0
    counts: dict[str, int] = field(default_factory=dict)
    waiting: int = 0  # frames received, not yet committed to the dataset
    finished: bool = False
    segment: str | None = None
    state: str = "waiting"
    scores: dict[int, dict[str, float]] = field(default_factory=dict)
    current: dict[int, str | None] = field(default_factory=dict)
    cards: tuple[Any, ...] = ()  # teaching: the session's PoseCards, in teaching order


Listener = Callable[[dict[str, Any]], None]


class SessionDriver:
    """Runs a session object in one worker thread, fed from the UI's timer by :meth:`pump`.

    Subclasses say what a batch of frames does to the session (:meth:`_feed`). Every job
    runs in submission order in the same thread. The session's records go to the
    :meth:`subscribe` d listener (the screen posts them to itself as Textual messages, which
    is thread safe), or wait in a queue for :meth:`drain` when nobody listens.
    """

    def __init__(self, frames: FrameSource, clock: SessionClock | None = None) -> None:
        self.frames = frames
        self.clock = clock or SessionClock()
        self.records: queue.SimpleQueue[dict[str, Any]] = queue.SimpleQueue()
        self.latest: dict[int, Frame] = {}
        self.snapshot = Snapshot()
        #: The session's typed snapshot (TeachSnapshot / RecognizeSnapshot), or None yet.
        self.session_snapshot: Any = None
        self._listener: Listener | None = None
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="poseapp-session")
        self._last: Future | None = None
        self._lock = threading.Lock()
        self._closed = False
        self._ended = False  # the frame source ran out and the session was told
        self._idle_since: float | None = None

    # -- called from the UI thread ---------------------------------------------------------

    def subscribe(self, listener: Listener | None) -> None:
        """Deliver records to ``listener`` (from the session thread); queued ones first."""
        self._listener = listener
        if listener is not None:
            for record in self.drain():
                listener(record)

    def emit(self, record: dict[str, Any]) -> None:
        """The session's ``emit`` callback (any thread)."""
        listener = self._listener
        if listener is not None:
            listener(record)
        else:
            self.records.put(record)

    def start(self) -> None:
        """Prepare (in the session thread), then start the clock."""
        self._submit(self._prepare_and_start)

    def pump(self) -> list[Frame]:
        """Step the frame source to the clock and hand the frames to the session thread.

        With no frames due and nothing pending, no job is submitted (idle costs nothing
        but this check)."""
        if self._closed or not self.clock.started:
            return []
        now = self.clock.now()
        frames = self.frames.due(now)
        for frame in frames:
            self.latest[frame.user] = frame
        stale = [u for u, f in self.latest.items() if f.t < now - STALE_AFTER]
        for user in stale:
            del self.latest[user]
        if frames or self._needs_tick(now):
            self._submit(self._feed, frames, now)
        if self.frames.done and not frames and not self._ended:
            self._ended = True
            self._submit(self._end, now)
        return frames

    def _needs_tick(self, now: float) -> bool:
        """Without frames, time still matters while the session has something pending
        (a joining window, frames to commit); subclasses say when."""
        return False

    def drain(self) -> list[dict[str, Any]]:
        out = []
        with contextlib.suppress(queue.Empty):
            while True:
                out.append(self.records.get_nowait())
        return out

    def wait(self, timeout: float | None = 60.0) -> None:
        """Block until every job submitted so far has run (tests, shutdown)."""
        last = self._last
        if last is not None:
            last.result(timeout)

    def advance(self, seconds: float) -> None:
        """Manual clock: move time on, pump, and wait for the session (tests)."""
        step = 1.0 / self.frames.rate
        remaining = float(seconds)
        while remaining > 1e-9:
            dt = min(step, remaining)
            self.clock.advance(dt)
            remaining -= dt
            self.pump()
        self.wait()

    def advance_frames(self, n: int) -> None:
        self.advance(n / self.frames.rate)

    def close(self) -> None:
        """Run the session's last job (:meth:`_close_session`), then stop the thread.

        Does not wait: a training or teller in progress finishes in the background (the
        interpreter joins the thread at exit, so a model being saved is saved).
        """
        with self._lock:
            if self._closed:
                return
            self._last = self._pool.submit(self._guarded, self._close_session)
            self._closed = True
        self._pool.shutdown(wait=False, cancel_futures=False)

    @property
    def closed(self) -> bool:
        return self._closed

    def _close_session(self) -> None:
        """The UI is going away (subclasses close files, finish the session)."""

    # -- the session thread ----------------------------------------------------------------

    def _submit(self, fn: Callable[..., Any], *args: Any) -> None:
        with self._lock:
            if self._closed:
                return
            self._last = self._pool.submit(self._guarded, fn, *args)

    def _guarded(self, fn: Callable[..., Any], *args: Any) -> None:
        try:
            fn(*args)
        except Exception as exc:  # a broken source or session: tell the screen, stop feeding
            self._closed = True
            self.emit(records.Error(t=self.clock.now(),
                                    message=f"{type(exc).__name__}: {exc}").to_json())
        self._publish()

    def _prepare_and_start(self) -> None:
        try:
            self._prepare()
        finally:
            self.clock.start()

    def _prepare(self) -> None:
        """Slow set-up that must not delay the first screen (runs in the session thread)."""

    def _feed(self, frames: list[Frame], now: float) -> None:
        raise NotImplementedError

    def _end(self, now: float) -> None:
        """The frame source ran out."""

    def _publish(self) -> None:
        """Replace :attr:`snapshot` (subclasses: what their session shows)."""


SpeechFactory = Callable[[], Any]


class TeachDriver(SessionDriver):
    """Feeds a ``TeachSession``: frames, speech (a feed or a factory) and typed phrases.

    When the session finishes (STOP, or the end of a recording) it trains (in a child
    process when the session was made so: this thread only waits); a ``{"event":
    "result", ...}`` message then carries the tree text for the screen, and once the tree
    is cross-validated a ``{"event": "validated", ...}`` message the cross-validated model
    (``pending`` says whether a validated message is still to come). These two are the
    driver-to-screen messages that are not :mod:`poseapp.records` records: they hold the
    in-memory TeachResult.
    """

    def __init__(self, make_session: Callable[[Callable[[dict], None]], TeachSession],
                 frames: FrameSource, speech: Any | SpeechFactory | None = None,
                 clock: SessionClock | None = None) -> None:
        super().__init__(frames, clock)
        self.session: TeachSession = make_session(self.emit)
        self._speech = speech
        self.feed: Any = None
        self.speech_error: str | None = None
        self._reported = False
        self._state = "waiting"
        self._publish()

    @property
    def language(self) -> str:
        return str(self.session.grammar.language)

    def _prepare(self) -> None:
        self.session.warm_up_training()  # the training child's imports, now, off the UI
        speech = self._speech
        if speech is None:
            return
        if not callable(speech):
            self.feed = speech
            return
        self.emit(records.SpeechLoading().to_json())
        try:
            self.feed = speech()
        except Exception as exc:  # no model, no microphone...: typing still works
            self.speech_error = str(exc) or type(exc).__name__
            self.emit(records.SpeechUnavailable(message=self.speech_error).to_json())
            return
        self.emit(records.SpeechReady().to_json())

    def _needs_tick(self, now: float) -> bool:
        # typed phrases wait for the joining window; committed frames lag the clock
        return not self.session.finished and (self.feed is not None or
                                              self.snapshot.waiting > 0 or
                                              bool(self.session.labeler.pending))

    def say(self, text: str) -> Utterance | None:
        """A typed phrase: an Utterance at the current session time through the labeler."""
        text = text.strip()
        if not text:
            return None
        utterance = typed_utterance(text, self.clock.now())
        self._submit(self._say, utterance)
        return utterance

    def _say(self, utterance: Utterance) -> None:
        self.session.on_speech(utterance)
        self._after()

    def undo(self) -> None:
        """Drop the last label segment (its frames stay on disk, marked as dropped)."""
        self._submit(self._call_session, self.session.undo)

    def delete_pose(self, label: str) -> None:
        """Drop every segment of ``label`` (kept on disk, marked)."""
        self._submit(self._call_session, self.session.delete_pose, label)

    def rerecord(self, label: str) -> None:
        """Drop ``label``'s frames so it can be taught again (say it, hold it)."""
        self._submit(self._call_session, self.session.rerecord, label)

    def _call_session(self, method: Callable[..., Any], *args: Any) -> None:
        if not self.session.finished:
            method(*args)
        self._after()

    def _feed(self, frames: list[Frame], now: float) -> None:
        if not self.session.finished:
            feed_frames(self.session, frames, self.feed, now)
        self._after()

    def _end(self, now: float) -> None:
        if not end_speech(self.session, self.feed):
            self._state = "training"
            self._publish()
            self.session.finish(reason="end")
        self._after()

    @property
    def has_speech(self) -> bool:
        """A speech feed (or its factory) was given: the user may speak, not only type."""
        return self._speech is not None

    def _close_session(self) -> None:
        """Quit before STOP: stop the microphone, close the session's files (the folder
        stays trainable with ``poseapp train``)."""
        closer = getattr(self.feed, "close", None)
        if closer is not None:
            closer()
        self.session.abandon()

    def stop_now(self) -> None:
        """End the session as the recording ending would (train on what was recorded)."""
        self._submit(self._end, self.clock.now())

    def _after(self) -> None:
        session = self.session
        if not session.finished or self._reported:
            return
        self._reported = True
        self._state = "finished"
        self.emit(self._result_message("result"))
        if session.validation_pending:  # the tree is shown; cross-validate it next
            self._submit(self._validate)

    def _validate(self) -> None:
        """Cross-validate the tree on screen (the session's second training step); a
        ``{"event": "validated", ...}`` message then carries the cross-validated model."""
        if self.session.closed:
            return
        self.session.complete_training()
        self.emit(self._result_message("validated"))

    def _result_message(self, kind: str) -> dict[str, Any]:
        """The in-memory result for the screen: the TeachResult, the tree's text, the
        training summary (kind ``result``: the tree; ``validated``: cross-validated)."""
        session = self.session
        model = session.model if session.model_path is not None else None
        tree = model.describe() if model is not None else ""
        training = dict(model.training_summary) if model is not None else {}
        return {"event": kind, "t": session.now, "result": session.result(), "tree": tree,
                "training": training, "pending": session.validation_pending}

    def on_record(self, record: dict[str, Any]) -> None:
        """Follow the session's state from its records (called in the session thread)."""
        kind = record.get("event")
        if kind == "segment_open":
            self._state = "recording"
        elif kind in ("transition", "segment_close", "undone", "dropped"):
            self._state = "transition" if kind == "transition" else "waiting"
        elif kind == "command" and record.get("kind") == "STOP":
            self._state = "training"

    def emit(self, record: dict[str, Any]) -> None:
        self.on_record(record)
        super().emit(record)
        if record.get("event") in ("command", "segment_open", "transition", "segment_close"):
            self._publish()

    def _publish(self) -> None:
        session = getattr(self, "session", None)
        if session is None:  # records emitted while the session is built (a resume)
            return
        snap = self.session_snapshot = session.snapshot()
        self.snapshot = Snapshot(
            now=float(snap.now),
            frames_seen=int(snap.frames_seen),
            counts=dict(snap.counts),
            waiting=int(snap.waiting),
            finished=bool(snap.finished),
            segment=snap.segment,
            state=self._state if not snap.finished or self._state == "finished"
            else "training",
            cards=snap.cards,
        )


class RecognizeDriver(SessionDriver):
    """Feeds a ``RecognizeSession`` with the frames; announcements come back as records.

    ``make_session(emit)`` runs in the session thread (building a teller may take a moment).
    With ``score=True`` the labelled frames are kept to report the frame accuracy at the end.
    """

    def __init__(self, make_session: Callable[[Callable[[dict], None]], RecognizeSession],
                 frames: FrameSource, clock: SessionClock | None = None,
                 score: bool = False, model: Any = None) -> None:
        super().__init__(frames, clock)
        self._make_session = make_session
        self.session: RecognizeSession | None = None
        self.model = model
        self.score = score
        self._scored_frames: list[Frame] = []
        self._finished = False

    def _prepare(self) -> None:
        self.session = self._make_session(self.emit)
        self.model = self.session.model
        self.emit(records.Ready().to_json())

    def _feed(self, frames: list[Frame], now: float) -> None:
        if self._finished or self.session is None:
            return
        for frame in frames:
            self.session.on_frame(frame)
            if self.score and frame.label is not None and frame.tracked:
                self._scored_frames.append(frame)

    def _end(self, now: float) -> None:
        if self._finished or self.session is None:
            return
        self._finished = True
        self.session.finish(now)
        scores = recognition_scores(self.session)
        if self._scored_frames:
            scores["frame_accuracy"] = frame_accuracy(self.session.model, self._scored_frames)
        self.emit(records.End(t=now, **scores).to_json())

    def _close_session(self) -> None:
        if not self._finished and self.session is not None:
            self._finished = True
            self.session.finish(self.clock.now())

    def _publish(self) -> None:
        session = self.session
        if session is None:
            return
        tracker = session.tracker
        self.session_snapshot = session.snapshot()
        self.snapshot = Snapshot(now=self.clock.now(), frames_seen=int(session.frames_seen),
                                 finished=self._finished, scores=tracker.smoothed(),
                                 current=dict(tracker.users))

