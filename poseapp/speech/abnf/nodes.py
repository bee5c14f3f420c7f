"""The ABNF subset's limits, errors, syntax tree and expanded (compiled) grammar types."""

from __future__ import annotations

from dataclasses import dataclass

from poseapp.errors import InputError
from poseapp.text import safe

#: An expansion that grows past this many phrases or sequences is refused (it would not be a
#: usable recognizer grammar anyway). The shipped grammars stay below 600.
MAX_EXPANSIONS = 20_000
#: Budget of the recognizer phrase cover: (word pairs to cover) x (phrase kinds to choose
#: from), summed over the command shapes. The shipped grammars need below 20,000.
MAX_COVER_WORK = 1_000_000
#: Deepest syntax tree along any path from a rule through its references (groups, options,
#: sequences, tags and references each add a level). The shipped grammars are at most 12
#: deep; the limit keeps the (recursive) expansion far from Python's recursion limit.
MAX_DEPTH = 100
#: Deepest bracket nesting within one rule.
MAX_BRACKETS = 32
#: Largest grammar file or text.
MAX_GRAMMAR_BYTES = 1 << 20


class GrammarError(InputError):
    """A grammar that cannot be used. ``line``/``col`` (1-based) locate the problem when known."""

    def __init__(
        self,
        message: str,
        line: int | None = None,
        col: int | None = None,
        source: str | None = "<grammar>",
    ) -> None:
        message = safe(message)  # quotes of the grammar's text: no terminal control
        self.message = message
        self.line = line
        self.col = col
        self.source = source
        shown_source = None if source is None else safe(source)
        where = shown_source if line is None else f"{shown_source}:{line}:{col}"
        super().__init__(f"{where}: {message}" if where else message)


class GrammarSyntaxError(GrammarError):
    """The text is not in the ABNF subset: says where, what was expected and what was found."""

    def __init__(self, expected: str, found: str, line: int, col: int, source: str | None) -> None:
        self.expected = expected
        self.found = found
        super().__init__(f"expected {expected}, found {found}", line, col, source)


# ---------------------------------------------------------------------------------------------
# Syntax tree


@dataclass(frozen=True)
class Terminal:
    """A quoted phrase, already split into lower-case words, with its optional ``:VALUE``."""

    words: tuple[str, ...]
    value: str | None
    line: int
    col: int


@dataclass(frozen=True)
class RuleRef:
    name: str
    line: int
    col: int


@dataclass(frozen=True)
class Garbage:
    """``$GARBAGE``: any filler words (never handed to the recognizer as words)."""

    line: int
    col: int


@dataclass(frozen=True)
class Concatenation:
    items: tuple[Node, ...]


@dataclass(frozen=True)
class Alternatives:
    options: tuple[Node, ...]


@dataclass(frozen=True)
class OptionalGroup:
    item: Node


@dataclass(frozen=True)
class Tagged:
    """An item followed by a slot tag: its phrases fill ``slot``.

    ``value`` is None for ``$value`` (each phrase brings its own ``:VALUE``) or a fixed value.
    """

    item: Node
    slot: str
    value: str | None
    line: int
    col: int


Node = Terminal | RuleRef | Garbage | Concatenation | Alternatives | OptionalGroup | Tagged


@dataclass(frozen=True)
class Rule:
    name: str
    expansion: Node
    public: bool
    line: int
    col: int


@dataclass(frozen=True)
class AbnfGrammar:
    """A parsed grammar file: header fields and rules by name (without the ``$``)."""

    source: str
    version: str
    encoding: str | None
    language: str | None
    tag_format: str | None
    root: str
    rules: dict[str, Rule]


# ---------------------------------------------------------------------------------------------
# Expanded grammar


@dataclass(frozen=True)
class SlotPhrase:
    """One phrase that fills a slot with a value, with where it is written."""

    slot: str
    value: str
    words: tuple[str, ...]
    line: int
    col: int

    @property
    def text(self) -> str:
        return " ".join(self.words)


@dataclass(frozen=True)
class Segment:
    """One part of a command skeleton: a slot (its phrases) or untagged words (slot None)."""

    slot: str | None
    phrases: tuple[tuple[str, ...], ...]


Skeleton = tuple[Segment, ...]


@dataclass(frozen=True)
class CompiledGrammar:
    """The expanded grammar: what the recognizer gets and what the interpreter matches."""

    abnf: AbnfGrammar
    slot_phrases: tuple[SlotPhrase, ...]
    skeletons: tuple[Skeleton, ...]
    phrases: tuple[str, ...]

    @property
    def vocabulary(self) -> frozenset[str]:
        return frozenset(word for phrase in self.phrases for word in phrase.split())


