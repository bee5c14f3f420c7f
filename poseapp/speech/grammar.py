"""The pose grammar: phrases for the recognizer, and the interpreter of what it heard.

``Grammar.load("es")`` reads ``grammars/es.abnf`` (shipped as the package ``poseapp.grammars``);
``grammar.phrases`` goes to Vosk; ``grammar.interpret(text)`` turns recognized text into
LABEL / CHANGE / STOP / UNDO, or REJECT with a reason.

Vosk's grammar mode is a soft bigram model, so the interpreter does not parse the text against
the rules. It reads semantic slots: it finds the grammar's slot phrases anywhere in the words
(longest first), ignores filler, ``[unk]`` and repeats, and rejects what is contradictory (two
values for one slot) or incomplete (an action without a direction, ...).

A control word that is also part of pose phrases ("para" in "para la derecha") is *weak*: it is
a preposition, not STOP, when the same utterance holds pose words or when the next word carries
on a pose phrase ("para la ..."). Only on its own is "para" STOP.
"""

from __future__ import annotations

import os
import re
import unicodedata
from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path
from typing import Any, Literal

from poseapp.events import ACTIONS, DIRECTIONS, POSITIONS, label_name, label_words
from poseapp.speech.abnf import (
    CompiledGrammar,
    GrammarError,
    GrammarSyntaxError,
    compile_grammar,
    decode,
    parse,
    read_grammar_bytes,
)
from poseapp.speech.reasons import Reason
from poseapp.text import label_problem

__all__ = [
    "BUILTIN_GRAMMARS",
    "Grammar",
    "GrammarError",
    "GrammarSyntaxError",
    "Interpretation",
    "normalize",
]

#: Grammar names shipped with the package (files ``grammars/<name>.abnf``).
BUILTIN_GRAMMARS = ("es", "en", "ko")

#: Slot names used in the grammars' tags, and the values each may take.
POSITION, ACTION, DIRECTION = "POSITION", "ACTION", "DIRECTION"
STOP_SLOT, CHANGE_SLOT, UNDO_SLOT = "STOP_COMMAND", "CHANGE_COMMAND", "UNDO_COMMAND"
SLOT_VALUES: dict[str, tuple[str, ...]] = {
    POSITION: POSITIONS,
    ACTION: ACTIONS,
    DIRECTION: DIRECTIONS,
    STOP_SLOT: ("STOP",),
    CHANGE_SLOT: ("CHANGE",),
    UNDO_SLOT: ("UNDO",),
}
CONTROL_SLOTS = (STOP_SLOT, CHANGE_SLOT, UNDO_SLOT)
#: A whole pose in one tag, any label of the label alphabet (``{<@LABEL $value>}`` with
#: values such as WAVE, ARMS_UP): a grammar with its own vocabulary.
LABEL_SLOT = "LABEL"
_CONTROL_KIND = {STOP_SLOT: "STOP", CHANGE_SLOT: "CHANGE", UNDO_SLOT: "UNDO"}
POSE_SLOTS = (POSITION, ACTION, DIRECTION)

UNK = "[unk]"
_TOKEN = re.compile(r"\[unk\]|[^\W_]+(?:'[^\W_]+)*")

InterpretationKind = Literal["LABEL", "CHANGE", "STOP", "UNDO", "REJECT"]


def _fold(text: str) -> str:
    """Lower case without accents ("Está" -> "esta"); Hangul and other scripts unchanged."""
    decomposed = unicodedata.normalize("NFD", text.lower().replace("\u2019", "'"))
    stripped = "".join(ch for ch in decomposed if unicodedata.category(ch) != "Mn")
    return unicodedata.normalize("NFC", stripped)


def normalize(text: str) -> list[str]:
    """Words of recognized or typed text, folded for matching: ``"¡De pie, GIRADO!"`` ->
    ``["de", "pie", "girado"]``; ``[unk]`` is kept as a word."""
    return _TOKEN.findall(_fold(text))


@dataclass(frozen=True)
class Interpretation:
    """What an utterance means.

    For LABEL, ``action`` and ``direction`` are set and ``position`` is None when it was not
    said. ``missing`` names the pose slots still needed when the words so far make an incomplete
    pose (REJECT, or CHANGE followed by part of a pose): more words could complete it.
    ``heard`` lists the matched phrases as (slot, value, phrase).
    """

    kind: InterpretationKind
    position: str | None = None
    action: str | None = None
    direction: str | None = None
    value: str | None = None  # a whole label from a LABEL slot (a grammar's own vocabulary)
    reason: str = ""  # REJECT: the reason in the interface language (from reason_code)
    reason_code: str = ""  # REJECT: a code of poseapp.speech.reasons, rendered by front ends
    reason_args: dict[str, Any] = field(default_factory=dict, hash=False)
    text: str = ""
    missing: tuple[str, ...] = ()
    heard: tuple[tuple[str, str, str], ...] = field(default=())

    @property
    def label(self) -> str | None:
        """The label: a LABEL slot's value, or the 18-way label when all three slots are
        known."""
        if self.kind == "LABEL" and self.value:
            return self.value
        if self.kind == "LABEL" and self.position and self.action and self.direction:
            return label_name(self.position, self.action, self.direction)
        return None

    @property
    def extendable(self) -> bool:
        """True when words that follow (a later fragment) could still change the meaning."""
        if self.kind == "LABEL":
            return self.value is None and self.position is None
        return bool(self.missing) and self.kind in ("REJECT", "CHANGE")

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "label": self.label,
            "position": self.position,
            "action": self.action,
            "direction": self.direction,
            "reason": self.reason,
            "reason_code": self.reason_code,
            "reason_args": dict(self.reason_args),
            "missing": list(self.missing),
            "heard": [{"slot": s, "value": v, "phrase": p} for s, v, p in self.heard],
            "text": self.text,
        }


@dataclass(frozen=True)
class _Match:
    start: int
    end: int
    slot: str
    value: str
    phrase: str  # as written in the grammar


class Grammar:
    """A loaded pose grammar. Build with :meth:`load` or :meth:`from_text`."""

    def __init__(self, compiled: CompiledGrammar, name: str) -> None:
        self.compiled = compiled
        self.name = name
        self.source = compiled.abnf.source
        self.locale = compiled.abnf.language or ""
        self.language = self.locale.split("-")[0].lower() if self.locale else name
        self.phrases: list[str] = list(compiled.phrases)
        self.vocabulary: set[str] = set(compiled.vocabulary)
        self._table: dict[tuple[str, ...], tuple[str, str, str]] = {}
        self.slot_values: dict[str, dict[str, list[str]]] = {}
        for sp in compiled.slot_phrases:
            allowed = SLOT_VALUES.get(sp.slot)
            if sp.slot == LABEL_SLOT:
                problem = label_problem(sp.value)
                if problem is not None:
                    raise GrammarError(f"slot LABEL: {problem}", sp.line, sp.col, self.source)
            elif allowed is None:
                known = ", ".join([*SLOT_VALUES, LABEL_SLOT])
                raise GrammarError(
                    f"unknown slot {sp.slot} (known: {known})", sp.line, sp.col, self.source
                )
            elif sp.value not in allowed:
                raise GrammarError(
                    f"slot {sp.slot} cannot take the value {sp.value} (expected {', '.join(allowed)})",
                    sp.line,
                    sp.col,
                    self.source,
                )
            key = tuple(normalize(sp.text))
            known = self._table.get(key)
            if known is not None and known[:2] != (sp.slot, sp.value):
                raise GrammarError(
                    f"phrase '{sp.text}' means both {known[0]} {known[1]} and {sp.slot} {sp.value}",
                    sp.line,
                    sp.col,
                    self.source,
                )
            self._table.setdefault(key, (sp.slot, sp.value, sp.text))
            self.slot_values.setdefault(sp.slot, {}).setdefault(sp.value, []).append(sp.text)
        if LABEL_SLOT not in self.slot_values:
            for slot in (ACTION, DIRECTION):
                if slot not in self.slot_values:
                    raise GrammarError(
                        f"the grammar has no {slot} slot ({{<@{slot} $value>}}) and no "
                        f"{LABEL_SLOT} slot ({{<@{LABEL_SLOT} $value>}})", source=self.source)
        self._longest = max(len(k) for k in self._table)
        self._known_words = {w for k in self._table for w in k}
        pose_keys = [k for k, (slot, _, _) in self._table.items()
                     if slot in POSE_SLOTS or slot == LABEL_SLOT]
        pose_words = {w for k in pose_keys for w in k}
        # Control phrases made only of words that also occur in pose phrases ("para").
        self._weak_controls = {
            k for k, (slot, _, _) in self._table.items()
            if slot in CONTROL_SLOTS and all(w in pose_words for w in k)
        }
        # Words that follow a weak control word inside pose phrases: "para" -> {"la", "mi", ...}.
        self._continuations: dict[str, set[str]] = {}
        for key in self._weak_controls:
            last = key[-1]
            for k in pose_keys:
                for i, w in enumerate(k[:-1]):
                    if w == last:
                        self._continuations.setdefault(last, set()).add(k[i + 1])
        # Head words: the last word of a multi-word pose phrase that belongs to one slot value
        # only ("pie" -> STAND, "frente" -> FORWARD); they still count when Vosk loses or
        # reorders the words around them.
        owners: dict[str, set[tuple[str, str]]] = {}
        for k in pose_keys:
            slot, value, _ = self._table[k]
            for w in k:
                owners.setdefault(w, set()).add((slot, value))
        control_words = {w for k, (s, _, _) in self._table.items() if s in CONTROL_SLOTS for w in k}
        self._heads: dict[str, tuple[str, str]] = {}
        for k in pose_keys:
            head = k[-1]
            if len(k) > 1 and (head,) not in self._table and len(owners[head]) == 1 and head not in control_words:
                self._heads[head] = next(iter(owners[head]))

    # -- construction ------------------------------------------------------------------------

    @classmethod
    def from_text(cls, text: str, source: str = "<grammar>", name: str | None = None) -> Grammar:
        """Build from ABNF text."""
        compiled = compile_grammar(parse(text, source))
        return cls(compiled, name or Path(source).stem)

    @classmethod
    def load(cls, name_or_path: str | os.PathLike[str]) -> Grammar:
        """Load a built-in grammar by name ("es", "en", "ko") or a grammar file by path."""
        text_name = os.fspath(name_or_path)
        if text_name in BUILTIN_GRAMMARS:
            resource = files("poseapp.grammars").joinpath(f"{text_name}.abnf")
            data = resource.read_bytes()
            source = str(resource)
            name = text_name
        else:
            path = Path(text_name)
            if not path.is_file():
                known = ", ".join(BUILTIN_GRAMMARS)
                raise GrammarError(f"no grammar file {text_name!r} (built-in grammars: {known})", source=None)
            data = read_grammar_bytes(path)
            source = str(path)
            name = path.stem
        return cls.from_text(decode(data, source), source, name)

    # -- description -------------------------------------------------------------------------

    @property
    def labels(self) -> list[str]:
        """The labels this grammar can express (all 18 for the shipped grammars; a grammar
        with a LABEL slot adds its own, in the order they are written)."""
        values = self.slot_values
        composed = [
            label_name(p, a, d)
            for p in POSITIONS if p in values.get(POSITION, {})
            for a in ACTIONS if a in values.get(ACTION, {})
            for d in DIRECTIONS if d in values.get(DIRECTION, {})
        ]
        return composed + [v for v in values.get(LABEL_SLOT, {}) if v not in composed]

    def phrase(self, label: str) -> str:
        """Words for ``label`` in this grammar: its first LABEL phrase, or the first phrase
        of each of its parts; else the label's words in lower case ("ARMS_UP" -> "arms up")."""
        own = self.slot_values.get(LABEL_SLOT, {}).get(label)
        if own:
            return own[0]
        parts = label.split("_")
        if len(parts) == 3:
            words = [self.slot_values.get(slot, {}).get(value, [None])[0]
                     for slot, value in zip(POSE_SLOTS, parts, strict=True)]
            if all(words):
                return " ".join(w for w in words if w)
        return label_words(label)

    def vosk_phrases(self, include_unk: bool = True) -> list[str]:
        """The phrase list for ``KaldiRecognizer(model, rate, json.dumps(...))``; ``[unk]`` lets
        Vosk put out-of-grammar speech ($GARBAGE) somewhere instead of forcing it into words."""
        return [*self.phrases, UNK] if include_unk else list(self.phrases)

    def missing_words(self, model: Any) -> list[str]:
        """Grammar words the Vosk model does not know (Vosk silently drops them), sorted.

        ``model``: a ``vosk.Model`` (``find_word`` / ``vosk_model_find_word`` give -1 for an
        unknown word) or anything with ``has_word(word) -> bool``.
        """
        has_word = getattr(model, "has_word", None)
        if has_word is None:
            find = getattr(model, "find_word", None) or model.vosk_model_find_word

            def has_word(word: str) -> bool:
                return find(word) != -1

        return sorted(w for w in self.vocabulary if not has_word(w))

    @property
    def weak_controls(self) -> list[str]:
        """Control phrases that are STOP/CHANGE only when said alone ("para")."""
        return sorted(text for key, (_, _, text) in self._table.items() if key in self._weak_controls)

    def is_weak_control(self, text: str) -> bool:
        """True when ``text`` is only a control phrase whose words also occur in pose phrases
        ("para", as in "para la derecha"): it is STOP only when said on its own."""
        return tuple(normalize(text)) in self._weak_controls

    def __repr__(self) -> str:
        return f"Grammar({self.name!r}, language={self.language!r}, phrases={len(self.phrases)})"

    # -- interpretation ----------------------------------------------------------------------

    def _matches(self, tokens: list[str]) -> list[_Match]:
        found: list[_Match] = []
        i = 0
        while i < len(tokens):
            for n in range(min(self._longest, len(tokens) - i), 0, -1):
                entry = self._table.get(tuple(tokens[i : i + n]))
                if entry is not None:
                    found.append(_Match(i, i + n, *entry))
                    i += n
                    break
            else:
                head = self._heads.get(tokens[i])
                if head is not None:
                    found.append(_Match(i, i + 1, head[0], head[1], tokens[i]))
                i += 1
        return found

    def interpret(self, text: str) -> Interpretation:
        """Read an utterance (recognized or typed) as LABEL, CHANGE, STOP, UNDO or REJECT."""
        tokens = normalize(text)
        matches = self._matches(tokens)
        pose = [m for m in matches if m.slot in POSE_SLOTS or m.slot == LABEL_SLOT]
        controls = []
        for m in matches:
            if m.slot not in CONTROL_SLOTS:
                continue
            key = tuple(tokens[m.start : m.end])
            if key in self._weak_controls:
                following = tokens[m.end] if m.end < len(tokens) else None
                if pose or following in self._continuations.get(key[-1], ()):
                    continue  # a preposition ("para la derecha"), not a command
            controls.append(m)
        heard = tuple((m.slot, m.value, m.phrase) for m in [*pose, *controls])

        def result(kind: InterpretationKind, reason: Reason | None = None,
                   missing: tuple[str, ...] = (), **slots: str | None) -> Interpretation:
            why = {} if reason is None else {"reason": reason.text(), "reason_code": reason.code,
                                             "reason_args": dict(reason.args)}
            return Interpretation(kind, text=text, missing=missing, heard=heard, **why, **slots)

        kinds = {m.slot for m in controls}
        if len(kinds) > 1:
            both = [_CONTROL_KIND[k].lower() for k in CONTROL_SLOTS if k in kinds]
            return result("REJECT", Reason("two_commands",
                                           {"commands": both, "text": text.strip()}))
        for slot in (STOP_SLOT, UNDO_SLOT):
            if slot in kinds:
                if pose:
                    word = next(m.phrase for m in controls if m.slot == slot)
                    return result("REJECT", Reason("command_with_pose", {"word": word}))
                return result(_CONTROL_KIND[slot])  # type: ignore[arg-type]

        whole = {m.value: m for m in pose if m.slot == LABEL_SLOT}
        if whole:
            if len(whole) > 1 or len(pose) > len([m for m in pose if m.slot == LABEL_SLOT]):
                return result("REJECT", Reason("two_poses",
                                               {"phrases": [m.phrase for m in pose]}))
            if CHANGE_SLOT in kinds:
                return result("REJECT", Reason("change_with_pose", {"text": text.strip()}))
            return result("LABEL", value=next(iter(whole)))

        values: dict[str, list[_Match]] = {}
        for m in pose:
            values.setdefault(m.slot, [])
            if all(m.value != other.value for other in values[m.slot]):
                values[m.slot].append(m)
        for slot in POSE_SLOTS:
            if len(values.get(slot, [])) > 1:
                return result("REJECT", Reason("two_values", {
                    "slot": slot, "values": [m.value.lower() for m in values[slot]]}))
        position = values[POSITION][0] if POSITION in values else None
        action = values[ACTION][0] if ACTION in values else None
        direction = values[DIRECTION][0] if DIRECTION in values else None
        slots = {
            "position": position.value if position else None,
            "action": action.value if action else None,
            "direction": direction.value if direction else None,
        }
        if action and direction:
            return result("LABEL", **slots)
        missing = tuple(s.lower() for s, m in ((ACTION, action), (DIRECTION, direction)) if m is None)
        if CHANGE_SLOT in kinds:
            # CHANGE said with part of a pose ("cambio, de pie ..."): a change, and the rest of
            # the pose may follow after a pause.
            return result("CHANGE", missing=missing if pose else (), **slots)
        if action:
            reason = Reason("no_direction", {"phrase": action.phrase})
        elif direction:
            reason = Reason("no_action", {"phrase": direction.phrase})
        elif position:
            reason = Reason("no_action_or_direction_after", {"phrase": position.phrase})
        elif not tokens or all(t == UNK for t in tokens):
            reason = Reason("nothing_heard")
        elif any(t in self._known_words for t in tokens):
            reason = Reason("no_action_or_direction", {"text": text.strip()})
        else:
            reason = Reason("no_pose_words", {"text": text.strip()})
        return result("REJECT", reason, missing, **slots)
