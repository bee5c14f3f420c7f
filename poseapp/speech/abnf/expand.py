"""Expansion of a parsed grammar into slot phrases and command skeletons (phrase budget)."""

from __future__ import annotations

from itertools import product

from poseapp.speech.abnf.cover import recognizer_phrases
from poseapp.speech.abnf.nodes import (
    MAX_EXPANSIONS,
    AbnfGrammar,
    Alternatives,
    CompiledGrammar,
    Concatenation,
    Garbage,
    GrammarError,
    Node,
    OptionalGroup,
    Rule,
    RuleRef,
    Segment,
    Skeleton,
    SlotPhrase,
    Tagged,
    Terminal,
)
from poseapp.speech.abnf.parser import _walk

_Values = tuple[tuple[str, int, int], ...]
_Enumerated = list[tuple[tuple[str, ...], _Values]]


class _Expander:
    def __init__(self, grammar: AbnfGrammar) -> None:
        self.grammar = grammar
        self.slot_phrases: dict[tuple[str, tuple[str, ...]], SlotPhrase] = {}
        self._tagged_cache: dict[str, bool] = {}
        self._enumerated: dict[str, _Enumerated] = {}
        self._stack: list[str] = []

    def error(self, message: str, line: int | None = None, col: int | None = None) -> GrammarError:
        return GrammarError(message, line, col, self.grammar.source)

    def budget_error(self, what: str) -> GrammarError:
        """The phrase budget is spent: name the rule being expanded (and where it is)."""
        name = self._stack[-1] if self._stack else self.grammar.root
        rule = self.grammar.rules[name]
        return self.error(
            f"rule ${name} expands to more than {MAX_EXPANSIONS} {what}: too many combinations "
            "for a recognizer grammar (use fewer alternatives, or put them in a slot)",
            rule.line, rule.col,
        )

    def check_budget(self, count: int, what: str = "phrases") -> None:
        if count > MAX_EXPANSIONS:
            raise self.budget_error(what)

    def _enter(self, ref: RuleRef) -> Rule:
        if ref.name in self._stack:
            cycle = " -> ".join(f"${n}" for n in [*self._stack[self._stack.index(ref.name) :], ref.name])
            raise self.error(f"recursive rules cannot be expanded: {cycle}", ref.line, ref.col)
        self._stack.append(ref.name)
        return self.grammar.rules[ref.name]

    def has_tags(self, node: Node) -> bool:
        for sub in _walk(node):
            if isinstance(sub, Tagged):
                return True
            if isinstance(sub, RuleRef):
                cached = self._tagged_cache.get(sub.name)
                if cached is None:
                    rule = self._enter(sub)
                    try:
                        cached = self.has_tags(rule.expansion)
                    finally:
                        self._stack.pop()
                    self._tagged_cache[sub.name] = cached
                if cached:
                    return True
        return False

    def enumerate(self, node: Node) -> _Enumerated:
        """Every word sequence of an untagged subtree ($GARBAGE contributes no words)."""
        if isinstance(node, Terminal):
            values = ((node.value, node.line, node.col),) if node.value else ()
            return [(node.words, values)]
        if isinstance(node, Garbage):
            return [((), ())]
        if isinstance(node, RuleRef):
            cached = self._enumerated.get(node.name)
            if cached is not None:
                return cached
            rule = self._enter(node)
            try:
                cached = self.enumerate(rule.expansion)
            finally:
                self._stack.pop()
            self._enumerated[node.name] = cached
            return cached
        if isinstance(node, OptionalGroup):
            return _dedupe([((), ()), *self.enumerate(node.item)])
        if isinstance(node, Alternatives):
            entries: _Enumerated = []
            for option in node.options:
                entries.extend(self.enumerate(option))
                self.check_budget(len(entries))
            return _dedupe(entries)
        if isinstance(node, Concatenation):
            result: _Enumerated = [((), ())]
            for item in node.items:
                parts = self.enumerate(item)
                self.check_budget(len(result) * len(parts))
                result = [(w1 + w2, v1 + v2) for (w1, v1), (w2, v2) in product(result, parts)]
            return _dedupe(result)
        assert isinstance(node, Tagged)
        raise self.error(f"slot tag <@{node.slot}> inside another slot", node.line, node.col)

    def tagged_segment(self, node: Tagged) -> tuple[Segment | None, bool]:
        """The segment of a slot tag and whether the slot may be left out (empty phrase)."""
        phrases: list[tuple[str, ...]] = []
        may_be_empty = False
        for words, values in self.enumerate(node.item):
            if not words:
                may_be_empty = True
                continue
            distinct = sorted({v for v, _, _ in values})
            if node.value is not None:
                if distinct and distinct != [node.value]:
                    _, line, col = values[0]
                    raise self.error(
                        f"phrase '{' '.join(words)}' has value {distinct[0]} but its slot tag says {node.value}",
                        line,
                        col,
                    )
                value = node.value
            elif not distinct:
                raise self.error(
                    f"phrase '{' '.join(words)}' in slot {node.slot} has no semantic value "
                    f"(write it as \"{' '.join(words)}\":VALUE)",
                    node.line,
                    node.col,
                )
            elif len(distinct) > 1:
                _, line, col = values[0]
                raise self.error(
                    f"phrase '{' '.join(words)}' has two values: {' and '.join(distinct)}", line, col
                )
            else:
                value = distinct[0]
            _, line, col = values[0] if values else ("", node.line, node.col)
            key = (node.slot, words)
            known = self.slot_phrases.get(key)
            if known is not None and known.value != value:
                raise self.error(
                    f"phrase '{' '.join(words)}' means both {known.value} and {value} in slot {node.slot}",
                    line,
                    col,
                )
            self.slot_phrases.setdefault(key, SlotPhrase(node.slot, value, words, line, col))
            phrases.append(words)
        segment = Segment(node.slot, tuple(dict.fromkeys(phrases))) if phrases else None
        return segment, may_be_empty

    def skeletons(self, node: Node) -> list[Skeleton]:
        """The command shapes of a subtree: sequences of slot segments and untagged words."""
        if isinstance(node, Tagged):
            segment, may_be_empty = self.tagged_segment(node)
            result: list[Skeleton] = [()] if may_be_empty else []
            if segment is not None:
                result.append((segment,))
            return result
        if not self.has_tags(node):
            entries = self.enumerate(node)
            for _, values in entries:
                if values:
                    value, line, col = values[0]
                    raise self.error(f"semantic value {value} outside a slot tag {{<@SLOT $value>}}", line, col)
            words = tuple(dict.fromkeys(w for w, _ in entries if w))
            result = [()] if any(not w for w, _ in entries) else []
            if words:
                result.append((Segment(None, words),))
            return result
        if isinstance(node, RuleRef):
            rule = self._enter(node)
            try:
                return self.skeletons(rule.expansion)
            finally:
                self._stack.pop()
        if isinstance(node, OptionalGroup):
            return self.dedupe_skeletons([(), *self.skeletons(node.item)])
        if isinstance(node, Alternatives):
            shapes: list[Skeleton] = []
            for option in node.options:
                shapes.extend(self.skeletons(option))
                self.check_budget(len(shapes), "command shapes")
            return self.dedupe_skeletons(shapes)
        assert isinstance(node, Concatenation)
        result = [()]
        for item in node.items:
            parts = self.skeletons(item)
            self.check_budget(len(result) * len(parts), "command shapes")
            result = [a + b for a, b in product(result, parts)]
            result = self.dedupe_skeletons(result)
        return result

    def dedupe_skeletons(self, skeletons: list[Skeleton]) -> list[Skeleton]:
        """``_dedupe_skeletons`` within the phrase budget (joined untagged parts multiply)."""
        for skeleton in skeletons:
            size = 1
            for segment in skeleton:
                if segment.slot is None:
                    size *= len(segment.phrases)
                    self.check_budget(size)
                else:
                    size = 1
        return _dedupe_skeletons(skeletons)


def _dedupe(entries: _Enumerated) -> _Enumerated:
    seen: dict[tuple[str, ...], _Values] = {}
    for words, values in entries:
        seen.setdefault(words, values)
    return list(seen.items())


def _dedupe_skeletons(skeletons: list[Skeleton]) -> list[Skeleton]:
    return list(dict.fromkeys(_merge_untagged(s) for s in skeletons))


def _merge_untagged(skeleton: Skeleton) -> Skeleton:
    """Join neighbouring untagged segments into one (their phrases concatenated)."""
    merged: list[Segment] = []
    for segment in skeleton:
        if merged and merged[-1].slot is None and segment.slot is None:
            left = merged.pop()
            joined = tuple(a + b for a, b in product(left.phrases, segment.phrases))
            merged.append(Segment(None, tuple(dict.fromkeys(joined))))
        else:
            merged.append(segment)
    return tuple(merged)

def compile_grammar(grammar: AbnfGrammar) -> CompiledGrammar:
    """Expand a parsed grammar from its root rule."""
    expander = _Expander(grammar)
    root = grammar.rules[grammar.root]
    skeletons = [s for s in expander.skeletons(RuleRef(root.name, root.line, root.col)) if s]
    if not skeletons:
        raise GrammarError(f"the root rule ${grammar.root} accepts no words", root.line, root.col, grammar.source)
    return CompiledGrammar(
        abnf=grammar,
        slot_phrases=tuple(expander.slot_phrases.values()),
        skeletons=tuple(skeletons),
        phrases=tuple(recognizer_phrases(skeletons, grammar.source)),
    )
