"""The teaching session: frames + speech -> labelled dataset -> trained model.

One object, fed by any front end (headless runner, TUI): frames with ``on_frame``,
recognizer events with ``on_speech``, the clock with ``tick``. It writes the session
folder as it goes (see :mod:`poseapp.session.store`) and reports what happens as
:mod:`poseapp.records` (their JSON objects) to ``emit``.

The label timing is not kept here: commands go to the labeler's output, then to one
:class:`~poseapp.learning.segments.SegmentTimeline` (the segment records) and one
:class:`~poseapp.learning.trainer.StreamingTrainer` (the dataset), both over the same
:func:`~poseapp.learning.segments.segments`. Taking poses back: the UNDO command (drops the
last taught run), :meth:`TeachSession.delete_pose` and :meth:`TeachSession.rerecord`; the
frames stay in frames.jsonl and a ``segment_dropped`` record says which are out.

``resume=True`` continues a session folder on disk (``poseapp teach --resume``): the new
frames and speech are put on the clock after the old ones (``offset``), a RESUME command
re-opens the dataset a STOP had closed, and the model is trained on both parts.

Training (:mod:`poseapp.session.training`) comes in two steps, on the frames the session
holds in memory (as stored: exactly what a re-read of the folder gives): first the one tree,
saved to model.json and reported (a ``trained`` record), then its cross-validation, which
prunes that tree, replaces model.json atomically and is reported by a ``cross_validated``
record. ``finish()`` does both unless ``validate_later`` (the TUI): then it returns after the
tree and :meth:`TeachSession.complete_training` does the rest. ``fit`` says where the models
are fitted (in this thread by default; the TUI passes ``training.fit_in_child``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from poseapp import records
from poseapp.defaults import FRAME_RATE, JOIN_WINDOW_SECONDS, SETTLE_SECONDS
from poseapp.errors import OutputError
from poseapp.events import AudioStarted, Command, Hypothesis, SpeechStart, Utterance
from poseapp.formats.jsonl import T_DECIMALS, stored_frame
from poseapp.session import store
from poseapp.skeleton import Frame

#: Receives each record as its JSON object (``records.Record.to_json``).
Emit = Callable[[dict[str, Any]], None]

#: Seconds between the last frame of a session and the first of its resumed part.
RESUME_GAP = 1.0


@dataclass
class TeachSettings:
    settle: float = SETTLE_SECONDS  # seconds after a label utterance before frames count
    features: str = "body"  # feature set for the model: body | all | orientation | auto
    #: Seconds: speech fragments closer than this form one command (see defaults).
    join_window: float = JOIN_WINDOW_SECONDS
    min_frames_per_label: int = 15  # a label with fewer frames is dropped before training
    #: Seconds a frame waits before it is committed to dataset.arff. It must exceed the
    #: recognizer's delay in reporting that speech began (Vosk's partial results can lag
    #: 2 s); frames.jsonl and events.jsonl are flushed at once, so nothing is lost by it.
    commit_delay: float = 3.0

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Refuse impossible values at once (before any work), with a one-line reason."""
        from poseapp.errors import InputError

        def finite(x: float) -> bool:
            return x == x and abs(x) != float("inf")

        if not finite(self.settle) or self.settle < 0:
            raise InputError(f"--settle must be a number of seconds >= 0, got {self.settle}")
        if not finite(self.join_window) or self.join_window < 0:
            raise InputError(f"the join window must be >= 0 seconds, got {self.join_window}")
        if not finite(self.commit_delay) or self.commit_delay < 0:
            raise InputError(f"the commit delay must be >= 0 seconds, got {self.commit_delay}")
        if self.min_frames_per_label < 1:
            raise InputError("min_frames_per_label must be at least 1")
        if self.features not in ("body", "all", "orientation", "auto"):
            raise InputError(f"unknown feature set {self.features!r}")


@dataclass
class TeachResult:
    out_dir: Path
    counts: Counter
    model_path: Path | None
    summary: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class PoseCard:
    """One taught pose as the screen shows it: its label, the phrase that taught it last,
    the frames it has now (committed to the dataset), how many taught runs (segments) it
    has, and ``pending``: its frames received but not committed yet (the segment being
    recorded, for ``commit_delay`` seconds; they can still go if speech starts over them)."""

    label: str
    phrase: str
    frames: int
    runs: int
    current: bool
    pending: int = 0


@dataclass(frozen=True)
class TeachSnapshot:
    """What a screen shows of a teaching session, read with :meth:`TeachSession.snapshot`.

    ``now``: session seconds; ``counts``: committed frames per label; ``waiting``: frames
    received but not committed yet; ``segment``: the label of the open segment, or None
    (before the first label, in a transition, after STOP); ``cards``: one per taught pose,
    in the order they were first taught; ``finished``: STOP or end of input, training done.
    """

    now: float = 0.0
    frames_seen: int = 0
    counts: dict[str, int] = field(default_factory=dict)
    waiting: int = 0
    segment: str | None = None
    cards: tuple[PoseCard, ...] = ()
    finished: bool = False
    model_path: Path | None = None


class TeachSession:
    """Fuses the live frame stream with the labeler's commands; trains on STOP."""

    def __init__(
        self,
        out_dir: str | Path,
        grammar: Any,
        settings: TeachSettings | None = None,
        emit: Emit | None = None,
        source: dict[str, Any] | None = None,
        resume: bool = False,
        fit: Callable[[Any, str, str], Any] | None = None,
        validate_later: bool = False,
    ) -> None:
        from poseapp.learning.segments import SegmentTimeline
        from poseapp.learning.trainer import StreamingTrainer
        from poseapp.speech.labeler import Labeler

        self.settings = settings or TeachSettings()
        self.grammar = grammar
        self.out_dir = Path(out_dir)
        self._emit_fn = emit
        self.offset = 0.0
        old = store.prepare_folder(self.out_dir, resume)
        if old is not None:
            self.settings = dataclasses.replace(self.settings, settle=old.settle)
            self.offset = old.last_t + RESUME_GAP if old.last_t is not None else 0.0
        self.labeler = Labeler(grammar, join_window=self.settings.join_window)
        self.timeline = SegmentTimeline(self.settings.settle)
        self.trainer = StreamingTrainer(settle=self.settings.settle, sink=None,
                                        horizon=self.settings.commit_delay, keep=True)
        self._fit = fit
        self.validate_later = validate_later
        self._stages: Any = None  # the models still to come from the training (iterator)
        self._quick_warnings: list[str] = []
        self._disk_batch: Any = None  # the folder read back, only when live labels were late
        try:
            self.log = store.EventLog(self.out_dir / store.EVENTS)
            self.frames = store.open_frame_writer(self.out_dir / store.FRAMES, append=resume)
            self.dataset = store.ArffAppender(self.out_dir / store.DATASET,
                                              relation="poseapp-session",
                                              labels=store.dataset_labels(grammar, old))
        except OSError as exc:
            raise OutputError(store.describe_os_error(self.out_dir, exc)) from None
        self.trainer.sink = self.dataset
        self.now = self.offset
        self.frames_seen = 0
        self.model_path: Path | None = None
        self.model: Any = None
        self.summary: dict[str, Any] = {}
        self.finished = False  # no more input is taken (STOP, end, quit)
        self.closed = False  # the files are closed (trained, or abandoned)
        self._phrases: dict[str, str] = {}
        self._started = time.time()
        from poseapp.learning.source_check import SourceCheck

        #: The source's start (convention check, levelling): learning/source_check.py.
        self.source_check = SourceCheck()
        source = source or {}
        self._record(
            records.Session(
                t=self.offset,
                grammar=getattr(grammar, "language", "?"),
                settle=self.settings.settle,
                features=self.settings.features,
                frames=_text_or_none(source.get("frames")),
                speech=_text_or_none(source.get("speech")),
                resumed=old is not None,
                offset=self.offset,
            )
        )
        if old is not None:
            self._continue(old)

    def _continue(self, old: store.SessionOnDisk) -> None:
        """Take over the commands, drops and labelled frames of the session on disk."""
        from poseapp.events import POSITIONS

        for cmd in old.commands:
            self.timeline.commands.append(cmd)
            if cmd.kind == "LABEL" and cmd.label:
                self._phrases[cmd.label] = cmd.text
                position = cmd.label.split("_")[0]
                if position in POSITIONS:  # "girado a la izquierda" keeps the last position
                    self.labeler.last_position = position
        self.timeline.drops.extend(old.drops)
        self.trainer.preload(old.commands, old.drops, old.batch)
        for frame in old.batch:
            self.dataset.write(frame, frame.label)
        self.dataset.flush()
        resume = Command("RESUME", self.offset, self.offset, "", reason="teach --resume")
        self._record(records.Command.of(resume))
        self.timeline.add(resume)  # no segment is open after a resume: nothing to report
        self.trainer.add_command(resume)

    # -- input ---------------------------------------------------------------------------

    def on_frame(self, frame: Frame) -> None:
        if self.finished:
            return
        # (counted and timed as it arrives: the screen shows the frames held back too)
        self.frames_seen += 1
        self.now = max(self.now, round(frame.t + self.offset, T_DECIMALS) + 0.0)
        ready = self.source_check(frame)  # held back for the first 2 s, then converted
        self._source_notices()  # (said before the frames it concerns)
        for held in ready:
            self._take_frame(held)

    def _source_notices(self) -> None:
        for message in self.source_check.take_notices():
            self._record(records.Notice(t=self.now, message=message))

    def _take_frame(self, frame: Frame) -> None:
        if self.finished:
            return
        # The time as frames.jsonl stores it: the live labels and a re-read agree exactly.
        t = round(frame.t + self.offset, T_DECIMALS) + 0.0
        if t != frame.t:
            frame = dataclasses.replace(frame, t=t)
        self._guard_write(self.frames.write, frame)
        frame = stored_frame(frame)  # what a re-read gives: training needs no re-read
        self.now = max(self.now, frame.t)
        self.trainer.add_frame(frame)
        self._tick(frame.t)

    def on_speech(self, event: SpeechStart | Hypothesis | Utterance | AudioStarted) -> None:
        if self.finished:
            return
        if self.offset:
            event = _shifted(event, self.offset)
        if isinstance(event, Hypothesis):  # early commit: shown now, the final decides
            for cmd in self.labeler.hypothesis(event):
                self._record(records.EarlyCommand(
                    t=event.t, kind=cmd.kind, start=cmd.start, end=cmd.end, text=cmd.text,
                    label=cmd.label, position_inferred=cmd.position_inferred))
            return
        if isinstance(event, SpeechStart):
            self.trainer.speech_started(event.t)
            self.labeler.speech_started(event.t)
            return
        if isinstance(event, AudioStarted):
            self._record(records.Listening(t=event.t, device=event.device))
            return
        commands = self.labeler.feed(event)
        self._early_corrections(event.end)
        reading = self.labeler.last_reading
        self._record(
            records.Utterance(
                t=event.end,
                start=event.start,
                end=event.end,
                text=event.text,
                interpretation={} if reading is None else {
                    "kind": reading.kind,
                    "label": reading.label,
                    "missing": list(reading.missing),
                    "reason": reading.reason,
                    "reason_code": reading.reason_code,
                    "reason_args": dict(reading.reason_args),
                },
            )
        )
        for cmd in commands:
            self._on_command(cmd)

    def tick(self, now: float) -> None:
        """Let time pass: emit commands whose joining window closed, commit old frames."""
        self._tick(now + self.offset)

    def _tick(self, now: float) -> None:
        if self.finished:
            return
        self.now = max(self.now, now)
        commands = self.labeler.flush(now)
        self._early_corrections(now)
        for cmd in commands:
            self._on_command(cmd)
        if not self.finished:
            self._guard_write(self.trainer.advance, now)

    # -- commands ------------------------------------------------------------------------

    def _early_corrections(self, t: float) -> None:
        """Say so when a final result did not confirm a command given out early."""
        for done in self.labeler.take_reconciled():
            if not done.agreed:
                final = done.final
                self._record(records.EarlyCorrected(
                    t=t, early_kind=done.early.kind, early_label=done.early.label,
                    early_text=done.early.text, kind=None if final is None else final.kind,
                    label=None if final is None else final.label,
                    text="" if final is None else final.text))

    def _on_command(self, cmd: Command) -> None:
        if self.finished:
            return
        self._record(records.Command.of(cmd))
        self.trainer.add_command(cmd)
        if cmd.kind == "REJECT":
            self._record(records.Rejected(t=cmd.end, text=cmd.text, reason=cmd.reason,
                                          start=cmd.start, reason_code=cmd.reason_code,
                                          reason_args=dict(cmd.reason_args)))
        if cmd.kind == "LABEL" and cmd.label:
            self._phrases[cmd.label] = cmd.text
        changes = self.timeline.add(cmd)
        if cmd.kind == "CHANGE":
            changes.append(records.Transition(t=cmd.start))
        self._records(changes)
        if cmd.kind == "STOP":
            self.finish(reason="stop")

    def _records(self, recs: list[records.Record]) -> None:
        for rec in sorted(recs, key=lambda r: r.t):
            if isinstance(rec, records.SegmentClose):
                rec = dataclasses.replace(rec, frames=self.trainer.labelled(rec.label))
            self._record(rec)
        if any(isinstance(r, (records.SegmentClose, records.SegmentDropped)) for r in recs):
            self._write_summary(final=False)

    # -- taking poses back -----------------------------------------------------------------

    def undo(self) -> None:
        """Drop the last taught run, as the UNDO command does (the screen's undo key)."""
        t = self.now
        self._on_command(Command("UNDO", t, t, "", reason="undo key"))

    def delete_pose(self, label: str, why: str = "delete") -> int:
        """Stop using every frame taught as ``label`` so far; returns how many were counted.

        Ends the open segment first when it is ``label``'s. The frames stay in frames.jsonl
        and a ``segment_dropped`` record (``why``) tells training to leave them out.
        """
        from poseapp.learning.segments import Drop

        if self.finished:
            return 0
        before = self.trainer.counts.get(label, 0)
        if self.timeline.current == label:
            t = self.now
            self._on_command(Command("CHANGE", t, t, "", reason=f"{why} {label}"))
        drop = Drop(label, -float("inf"), self.now + 1e-6, why)
        self.trainer.drop(drop)
        self._records(self.timeline.drop(drop))
        return before

    def rerecord(self, label: str) -> int:
        """Forget ``label``'s frames so it can be taught again (say it, hold it)."""
        return self.delete_pose(label, why="rerecord")

    # -- the end ---------------------------------------------------------------------------

    def finish(self, reason: str = "end") -> TeachResult:
        """Close the dataset and train (STOP, or the end of the input): the tree is saved
        and reported first, then cross-validated (at once, or with ``validate_later`` when
        :meth:`complete_training` is called)."""
        if self.finished:
            return self.result()
        for ready in self.source_check.flush():  # the frames still held at the start
            self._take_frame(ready)
        self._source_notices()
        leftover = self.labeler.flush(float("inf"))
        self._early_corrections(self.now)
        for cmd in leftover:
            if cmd.kind == "STOP":
                break
            self._on_command(cmd)
            if self.finished:
                return self.result()
        self.finished = True
        # The open segment ends just after the last frame (it labelled every frame so far).
        end = self.now + 10.0 ** -T_DECIMALS
        self._records(self.timeline.add(Command("STOP", end, end, "")))
        counts = self._guard_write(self.trainer.close)
        self.dataset.close()
        self.frames.close()
        if reason != "stop":
            self.warn("no STOP was heard: training on what was recorded")
        self._guard_write(self._train, counts)
        if self._stages is not None and self.validate_later:
            self._write_summary(final=True)
            return self.result()
        self.complete_training()
        return self.result()

    def warm_up_training(self) -> None:
        """Get the training ready before it is needed: a child-process training starts its
        forkserver now (numpy and the learning code imported once, off the frame path), so
        the tree after "para" does not wait for the imports. Nothing to do in process."""
        from poseapp.session import training

        if self._fit is training.fit_in_child:
            training.warm_up()

    @property
    def validation_pending(self) -> bool:
        """The tree is saved; its cross-validation is still to come (``validate_later``)."""
        return self._stages is not None and not self.closed

    def complete_training(self) -> TeachResult:
        """Cross-validate the tree (waits for it), save and report the cross-validated
        model, rewrite dataset.arff if it must be, and close the session's files."""
        if self.closed:
            return self.result()
        stages, self._stages = self._stages, None
        if stages is not None:
            self._guard_write(self._validate, stages)
        if self.trainer.late_commands:
            self.warn(
                f"{len(self.trainer.late_commands)} command(s) arrived after their "
                "frames were committed; dataset.arff was rebuilt from frames.jsonl"
            )
            batch = self._training_batch()
            self._guard_write(store.rewrite_dataset, self.out_dir / store.DATASET, batch,
                              store.dataset_labels(self.grammar, None, batch))
        self._write_summary(final=True)
        self.log.close()
        self.closed = True
        return self.result()

    def abandon(self, reason: str = "quit") -> None:
        """Stop without training (the user quit, Ctrl+C, also during the final training):
        close the files, keep everything, write summary.json (``finished`` false).

        The folder can still be trained later with ``poseapp train SESSION_DIR``.
        """
        if self.closed:
            return
        if not self.finished:  # the frames still held at the start go to frames.jsonl too
            with contextlib.suppress(OSError, OutputError):
                for ready in self.source_check.flush():
                    self._take_frame(ready)
        self.finished = self.closed = True  # also when training was interrupted
        stages, self._stages = self._stages, None
        close = getattr(stages, "close", None)
        if close is not None:
            close()  # a training child stops; the tree already saved stays
        with contextlib.suppress(OSError, OutputError):  # a full disk: trainable as it is
            self._record(records.Abandoned(t=self.now, reason=reason))
            self._write_summary(final=False)
        for part in (self.dataset, self.frames, self.log):
            with contextlib.suppress(OSError):
                part.close()

    def result(self) -> TeachResult:
        return TeachResult(self.out_dir, Counter(self.trainer.counts), self.model_path, self.summary)

    def snapshot(self) -> TeachSnapshot:
        """A consistent, immutable view for a screen (cheap: call it every refresh)."""
        counts = dict(self.trainer.counts)
        current = self.timeline.current if not self.finished else None
        pending = self.trainer.pending_counts() if not self.finished else Counter()
        runs = Counter(str(label) for label, _s, _e in self.timeline.segments.used())
        order = [label for label in self._phrases
                 if counts.get(label) or pending.get(label) or label == current]
        cards = tuple(
            PoseCard(label, self._phrases.get(label, ""), counts.get(label, 0), runs[label],
                     label == current, pending.get(label, 0))
            for label in order
        )
        return TeachSnapshot(now=self.now, frames_seen=self.frames_seen, counts=counts,
                             waiting=self.trainer.pending + self.source_check.holding,
                             segment=current, cards=cards,
                             finished=self.finished, model_path=self.model_path)

    def _training_batch(self) -> Any:
        """The labelled frames to train on: the ones in memory, or (when commands came too
        late for the live labels) the session folder read back and fused."""
        if self.trainer.late_commands:
            if self._disk_batch is None:
                self._disk_batch, _ = store.load_session(self.out_dir,
                                                         settle=self.settings.settle)
            return self._disk_batch
        return self.trainer.labelled_batch()

    def _train(self, counts: Counter) -> None:
        """The first step: the one tree, saved and reported (``trained``)."""
        import numpy as np

        from poseapp.session.training import TrainingError, fit_here

        usable = {k: v for k, v in counts.items() if v >= self.settings.min_frames_per_label}
        for label, n in counts.items():
            if label not in usable:
                self.warn(
                    f"{label} has only {n} frames: left out of the model "
                    f"(hold a pose at least {self.settings.min_frames_per_label / FRAME_RATE:.1f} s)"
                )
        if len(usable) < 2:
            taught = ", ".join(sorted(usable)) or "none"
            self.warn(
                f"at least two poses are needed to train a model (taught: {taught}); "
                f"teach another with: poseapp teach --resume {self.out_dir}"
            )
            return
        batch = self._training_batch()
        batch = batch.select(np.array([label in usable for label in batch.labels], dtype=bool))
        fit = self._fit or fit_here
        stages = fit(batch, self.settings.features, getattr(self.grammar, "language", "es"))
        try:
            model = next(stages)
        except (TrainingError, StopIteration) as exc:
            _close(stages)
            self.warn(f"no model was trained: {exc or 'the training gave no model'}; "
                      f"train the session later with: poseapp train {self.out_dir}")
            return
        self._stages = stages
        self._save_model(model)
        warnings = [w["message"] for w in model.training_summary.get("warnings", [])
                    if w.get("kind") != "not_cross_validated"]
        self._quick_warnings = warnings  # reported with the cross-validation (or its failure)
        self._record(self._trained_record(records.Trained, model))

    def _validate(self, stages: Any) -> None:
        """The second step: the cross-validated model replaces the tree (``cross_validated``)."""
        from poseapp.session.training import TrainingError

        quick = self.model
        try:
            model = next(stages)
        except (TrainingError, StopIteration) as exc:
            for message in self._quick_warnings:
                self.warn(message)
            self.warn(f"the cross-validation did not finish ({exc or 'no model'}): "
                      f"{store.MODEL} holds the tree shown, not cross-validated; "
                      f"poseapp train {self.out_dir} cross-validates it")
            return
        finally:
            _close(stages)
        self._save_model(model)
        for warning in model.training_summary.get("warnings", []):
            self.warn(warning["message"])
        changed = quick is None or (quick.describe(heading=False)
                                    != model.describe(heading=False))
        self._record(self._trained_record(records.CrossValidated, model, changed=changed))

    def _save_model(self, model: Any) -> None:
        """Write model.json atomically (with the grammar's phrase of every label)."""
        phrase = getattr(self.grammar, "phrase", None)
        if phrase is not None:  # the grammar's words for each label, for the sentences
            model.training_summary["label_phrases"] = {
                str(label): phrase(str(label)) for label in model.classes_}
        self.model_path = self.out_dir / store.MODEL
        model.save(self.model_path)  # atomic: a temporary file renamed over model.json
        self.model = model

    def _trained_record(self, kind: Any, model: Any, **extra: Any) -> Any:
        summary = model.training_summary
        cv = summary.get("cross_validation") or {}
        return kind(
            t=self.now,
            model=str(self.model_path),
            feature_set=summary["feature_set"],
            frames_per_label={k: int(v) for k, v in summary["frames_per_label"].items()},
            cv_accuracy=_float_or_none(cv.get("accuracy")),
            cv_grouping=cv.get("grouping"),
            feature_set_cv_accuracy=summary.get("feature_set_cv_accuracy"),
            tree=summary.get("tree"),
            **extra,
        )

    def _write_summary(self, final: bool) -> None:
        self.summary = {
            "finished": final,
            "frames_recorded": self.frames_seen,
            "duration": round(self.now, 3),
            "frames_per_label": dict(sorted(self.trainer.counts.items())),
            "model": str(self.model_path) if self.model_path else None,
            "wall_seconds": round(time.time() - self._started, 3),
        }
        self._guard_write(store.write_json_atomic, self.out_dir / store.SUMMARY, self.summary)

    def warn(self, message: str) -> None:
        """Log and report a warning (e.g. a malformed input frame that was skipped)."""
        self._record(records.Warning(t=self.now, message=message))

    # -- events ----------------------------------------------------------------------------

    def _record(self, record: records.Record) -> None:
        data = record.to_json()
        if self._emit_fn is not None:
            self._emit_fn(data)
        self._guard_write(self.log.write, data)

    def _guard_write(self, fn: Callable[..., Any], *args: Any) -> Any:
        """Run a write; a full disk or a vanished folder becomes one OutputError line
        (the session is abandoned first, so the folder stays trainable)."""
        try:
            return fn(*args)
        except OSError as exc:
            message = store.describe_os_error(self.out_dir, exc)
            self.finished = self.closed = True
            for part in (self.dataset, self.frames, self.log):
                with contextlib.suppress(OSError):
                    part.close()
            raise OutputError(message) from None


def _close(stages: Any) -> None:
    close = getattr(stages, "close", None)
    if close is not None:
        close()


def _shifted(event: Any, offset: float) -> Any:
    if isinstance(event, SpeechStart):
        return SpeechStart(event.t + offset)
    if isinstance(event, Hypothesis):
        return Hypothesis(event.t + offset, event.text, event.since + offset)
    if isinstance(event, AudioStarted):
        return AudioStarted(event.t + offset, event.device)
    words = tuple((w, s + offset, e + offset) for w, s, e in event.words)
    return Utterance(event.start + offset, event.end + offset, event.text, words)


def _text_or_none(value: Any) -> str | None:
    return None if value is None else str(value)


def _float_or_none(value: Any) -> float | None:
    return None if value is None else float(value)
