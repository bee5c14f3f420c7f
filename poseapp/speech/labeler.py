"""The labeler: recognized utterances -> commands (LABEL, CHANGE, STOP, UNDO, REJECT).

People pause mid-command ("de pie ... girado a la derecha") and Vosk's endpointer then
splits one command into several results. The labeler joins fragments whose gap (start of
the next minus end of the previous) is at most ``join_window`` seconds before it
interprets them:

* what cannot grow into something else is emitted at once, without waiting: a LABEL with
  all three slots, STOP, CHANGE, or a REJECT no further words could fix (two directions);
* an incomplete fragment (a pose without its action or direction, a LABEL without a
  position, CHANGE followed by part of a pose) waits: the next fragment is joined to it
  when it comes within the window, and :meth:`Labeler.flush` gives it out once the window
  has passed (``now > end + join_window``) and no speech is in progress: speech that began
  (:meth:`Labeler.speech_started`) before the window closed may be the rest of the command,
  and only its result's word times say how far apart the two are (Vosk ends an utterance
  0.6-0.8 s after its last word, so a second fragment's result often comes after the window);
* a fragment that is a command of its own (STOP, CHANGE, UNDO) after a pause is never glued to
  the words before it, except a bare weak control ("para") after a pose fragment that
  still lacks its action or direction: there it is the preposition it then is
  ("girado ... para la derecha"); after a complete pose it is STOP.

A LABEL without a position takes the session's last position (``position_inferred``);
with none yet it is REJECT (reason ``position_first``: say sitting or standing first,
rendered in the interface language like every reason). Command times run from the first fragment's start to the last's end.

Early commit (:meth:`Labeler.hypothesis`): a partial result that has stopped changing is
tried as if it were the final result; when that gives one command at once (nothing waiting,
nothing that more words could change, not a REJECT), the command is given out early, with
estimated times (start: when speech was heard to begin; end: when the partial last changed).
It changes nothing in the labeler: the final results are read exactly as without it, and
each early command is then *reconciled* with the command that holds its speech
(:meth:`Labeler.take_reconciled`): agreed, or corrected (another command, or none).
"""

from __future__ import annotations

from dataclasses import dataclass

from poseapp.defaults import JOIN_WINDOW_SECONDS
from poseapp.events import Command, Hypothesis, Utterance, label_name
from poseapp.speech.grammar import Grammar, Interpretation, normalize
from poseapp.speech.reasons import Reason

#: Why a label that leaves out the position is rejected when no position was said before.
POSITION_FIRST = Reason("position_first")


@dataclass(frozen=True)
class Reconciled:
    """An early command and the command that holds its speech once the final result came
    (``final`` None: the final result was empty, nothing was said after all)."""

    early: Command
    final: Command | None

    @property
    def agreed(self) -> bool:
        """The final result confirmed the early command (same kind and label)."""
        final = self.final
        return final is not None and (final.kind, final.label) == (self.early.kind,
                                                                     self.early.label)


class Labeler:
    """Turns a stream of :class:`Utterance` into :class:`Command` (see the module doc)."""

    def __init__(self, grammar: Grammar, join_window: float = JOIN_WINDOW_SECONDS) -> None:
        if join_window < 0:
            raise ValueError("join_window must be >= 0")
        self.grammar = grammar
        self.join_window = join_window
        self.last_position: str | None = None
        self._pending: list[Utterance] = []
        self._pending_meaning: Interpretation | None = None
        self._speaking = False  # speech began and its result has not come yet
        self._speech_start: float | None = None  # when it was heard to begin
        self._early: Command | None = None  # given out early, not reconciled yet
        self._reconciled: list[Reconciled] = []
        #: What the grammar read in the last fragment fed, on its own (None for an empty
        #: one): the session logs it with the utterance, so each text is interpreted once.
        self.last_reading: Interpretation | None = None

    @property
    def pending(self) -> tuple[Utterance, ...]:
        """Fragments waiting for more words."""
        return tuple(self._pending)

    def reset(self) -> None:
        """Forget pending fragments and the remembered position (a new session)."""
        self._pending.clear()
        self._pending_meaning = None
        self._speaking = False
        self._speech_start = self._early = None
        self._reconciled.clear()
        self.last_position = None

    def speech_started(self, t: float) -> None:
        """The recognizer heard speech begin (``SpeechStart``): a waiting fragment is not
        given out by :meth:`flush` before that speech's result is fed."""
        self._speaking = True
        self._speech_start = t

    def hypothesis(self, hyp: Hypothesis) -> list[Command]:
        """Early commit: ``[command]`` when the stable partial ``hyp``, read as the final
        result would be, already decides one command (see the module doc); else ``[]``.
        At most one early command per stretch of speech until it is reconciled."""
        if self._early is not None or not normalize(hyp.text):
            return []
        start = hyp.since if self._speech_start is None else min(self._speech_start, hyp.since)
        saved = (list(self._pending), self._pending_meaning, self.last_position,
                 self.last_reading, self._speaking)
        try:
            commands = self._decide(Utterance(start, hyp.since, hyp.text))
            waiting = bool(self._pending)
        finally:
            (self._pending, self._pending_meaning, self.last_position, self.last_reading,
             self._speaking) = saved
        if waiting or len(commands) != 1 or commands[0].kind in ("REJECT", "RESUME"):
            return []
        self._early = commands[0]
        return [self._early]

    def take_reconciled(self) -> list[Reconciled]:
        """Early commands reconciled since the last call, with what the final result gave."""
        out, self._reconciled = self._reconciled, []
        return out

    def feed(self, utterance: Utterance) -> list[Command]:
        """Take one recognizer result; return the commands now decided (often none or one)."""
        commands = self._decide(utterance)
        if self._early is not None:
            holding = [c for c in commands if c.end >= utterance.end]
            if holding:
                self._reconcile(holding[-1])
            elif not self._pending:  # nothing heard, nothing waiting: no command for it
                self._reconcile(None)
        return commands

    def _reconcile(self, final: Command | None) -> None:
        assert self._early is not None
        self._reconciled.append(Reconciled(self._early, final))
        self._early = None

    def _decide(self, utterance: Utterance) -> list[Command]:
        commands: list[Command] = []
        self._speaking = False
        if self._pending and utterance.start - self._pending[-1].end > self.join_window:
            commands += self._finish_pending()
        self.last_reading = None
        if not normalize(utterance.text):
            return commands  # an empty result (noise): only a clock tick
        alone = self.last_reading = self.grammar.interpret(utterance.text)
        if self._pending:
            joined = self.grammar.interpret(_join_text([*self._pending, utterance]))
            unfinished = self._pending_meaning is not None and bool(self._pending_meaning.missing)
            glue_weak = unfinished and self.grammar.is_weak_control(utterance.text)
            own_command = alone.kind in ("STOP", "CHANGE", "UNDO") and not glue_weak
            if not own_command and (joined.label is not None or joined.extendable):
                self._pending.append(utterance)
                return commands + self._settle(joined)
            commands += self._finish_pending()
        self._pending = [utterance]
        return commands + self._settle(alone)

    def flush(self, now: float | None = None) -> list[Command]:
        """Give out a waiting fragment whose window has passed and after which no speech is
        in progress (all of them when ``now`` is None or infinite: the end of the input)."""
        if not self._pending:
            return []
        if (now is None or now == float("inf")
                or not self._speaking and now > self._pending[-1].end + self.join_window):
            commands = self._finish_pending()
            if self._early is not None:
                self._reconcile(commands[-1])
            return commands
        return []

    # -- internals -------------------------------------------------------------------------

    def _settle(self, meaning: Interpretation) -> list[Command]:
        """Emit now when nothing could change ``meaning``; otherwise keep it pending."""
        if meaning.extendable:
            self._pending_meaning = meaning
            return []
        return self._finish_pending(meaning)

    def _finish_pending(self, meaning: Interpretation | None = None) -> list[Command]:
        fragments = self._pending
        if not fragments:
            return []
        if meaning is None:
            meaning = self._pending_meaning or self.grammar.interpret(_join_text(fragments))
        self._pending = []
        self._pending_meaning = None
        return [self._command(meaning, fragments)]

    def _command(self, meaning: Interpretation, fragments: list[Utterance]) -> Command:
        start, end = fragments[0].start, fragments[-1].end
        text = _join_text(fragments)
        if meaning.kind == "LABEL" and meaning.value is not None:  # the grammar's own label
            return Command("LABEL", start, end, text, label=meaning.value)
        if meaning.kind == "LABEL":
            assert meaning.action is not None and meaning.direction is not None
            inferred = meaning.position is None
            position = self.last_position if inferred else meaning.position
            if position is None:
                return Command("REJECT", start, end, text, reason=POSITION_FIRST.text(),
                               reason_code=POSITION_FIRST.code)
            self.last_position = position
            label = label_name(position, meaning.action, meaning.direction)
            return Command("LABEL", start, end, text, label=label, position_inferred=inferred)
        if meaning.kind in ("STOP", "CHANGE", "UNDO"):
            return Command(meaning.kind, start, end, text)
        return Command("REJECT", start, end, text, reason=meaning.reason,
                       reason_code=meaning.reason_code, reason_args=dict(meaning.reason_args))


def _join_text(fragments: list[Utterance]) -> str:
    return " ".join(u.text.strip() for u in fragments if u.text.strip())
