"""Parser for the ABNF subset the pose grammars are written in.

The subset is W3C SRGS ABNF as used by the thesis's ASR skill (appendix C):

* a self-identifying header ``#ABNF 1.0 UTF-8;`` (the encoding is optional),
* declarations ``language es-ES;``, ``tag-format <loq-semantics/1.0>;``, ``root $name;``
  (``mode voice;`` is accepted),
* rules ``[public|private] $name = expansion;``,
* expansions built from quoted phrases with an optional semantic value (``"de pie":STAND``),
  rule references (``$position``), the special rule ``$GARBAGE`` (any filler words) and
  ``$NULL`` (nothing), alternatives ``|``, groups ``( )``, optional parts ``[ ]``,
* slot tags after an item, ``{<@POSITION $value>}`` (the item's phrases fill the slot with their
  own ``:VALUE``) or ``{<@POSITION STAND>}`` (a fixed value),
* comments ``// ...`` and ``/* ... */``.

:func:`parse` gives the syntax tree (:class:`AbnfGrammar`); :func:`compile_grammar` expands it
into the slot phrase table and the phrase list handed to Vosk.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable
from dataclasses import dataclass
from itertools import product

from poseapp.errors import InputError
from poseapp.text import label_problem, normalize_label, safe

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
# Scanner


@dataclass(frozen=True)
class _Token:
    kind: str  # RULE STRING WORD SYM TAG ANGLE EOF
    text: str
    line: int
    col: int

    def describe(self) -> str:
        if self.kind == "EOF":
            return "end of file"
        if self.kind == "STRING":
            return f'"{self.text}"'
        if self.kind == "RULE":
            return f"${self.text}"
        if self.kind == "TAG":
            return f"'{{{self.text}}}'"
        if self.kind == "ANGLE":
            return f"'<{self.text}>'"
        return f"'{self.text}'"


_HEADER = re.compile(r"#ABNF[ \t]+(?P<version>[0-9.]+)(?:[ \t]+(?P<encoding>[A-Za-z0-9._:\-]+))?[ \t]*;")
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_.\-]*")
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_SLOT_TAG = re.compile(r"\s*<@\s*(?P<slot>[A-Za-z_][A-Za-z0-9_]*)\s+(?P<value>\$value|[A-Za-z_][A-Za-z0-9_]*)\s*>\s*")
_SYMBOLS = "=|()[];:"
#: Control and bidi characters, refused inside phrases (they would reach Vosk and terminals).
_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\u200e\u200f\u2028\u2029\u202a-\u202e\u2066-\u2069\ufeff]")


class _Scanner:
    def __init__(self, text: str, source: str) -> None:
        self.text = text
        self.source = source
        self.pos = 0
        self.line = 1
        self.col = 1
        self._peeked: _Token | None = None

    def error(self, expected: str, token: _Token) -> GrammarSyntaxError:
        return GrammarSyntaxError(expected, token.describe(), token.line, token.col, self.source)

    def _advance(self, n: int) -> None:
        chunk = self.text[self.pos : self.pos + n]
        newlines = chunk.count("\n")
        if newlines:
            self.line += newlines
            self.col = len(chunk) - chunk.rfind("\n")
        else:
            self.col += n
        self.pos += n

    def read_header(self) -> tuple[str, str | None]:
        if self.text.startswith("\ufeff"):
            self.pos = 1
        match = _HEADER.match(self.text, self.pos)
        if match is None:
            line_end = self.text.find("\n", self.pos)
            found = self.text[self.pos : line_end if line_end >= 0 else None].strip() or "end of line"
            raise GrammarSyntaxError(
                "the header '#ABNF 1.0 UTF-8;' on the first line", repr(found), 1, 1, self.source
            )
        if match["version"] != "1.0":
            raise GrammarSyntaxError(
                "ABNF version 1.0", repr(match["version"]), 1, match.start("version") + 1, self.source
            )
        self._advance(match.end() - self.pos)
        return match["version"], match["encoding"]

    def _skip_blank(self) -> None:
        text = self.text
        while self.pos < len(text):
            ch = text[self.pos]
            if ch in " \t\r\n":
                self._advance(1)
            elif text.startswith("//", self.pos):
                end = text.find("\n", self.pos)
                self._advance((end if end >= 0 else len(text)) - self.pos)
            elif text.startswith("/*", self.pos):
                end = text.find("*/", self.pos + 2)
                if end < 0:
                    raise GrammarSyntaxError(
                        "'*/' to close the comment", "end of file", self.line, self.col, self.source
                    )
                self._advance(end + 2 - self.pos)
            else:
                return

    def peek(self) -> _Token:
        if self._peeked is None:
            self._peeked = self._scan()
        return self._peeked

    def next(self) -> _Token:
        token = self.peek()
        self._peeked = None
        return token

    def _scan(self) -> _Token:
        self._skip_blank()
        line, col, text, pos = self.line, self.col, self.text, self.pos
        if pos >= len(text):
            return _Token("EOF", "", line, col)
        ch = text[pos]
        if ch in _SYMBOLS:
            self._advance(1)
            return _Token("SYM", ch, line, col)
        if ch == '"':
            end = pos + 1
            while end < len(text) and text[end] not in '"\n':
                end += 1
            if end >= len(text) or text[end] != '"':
                raise GrammarSyntaxError(
                    "a closing '\"' on the same line", "end of line", line, col, self.source
                )
            bad = _CONTROL.search(text, pos + 1, end)
            if bad is not None:
                raise GrammarSyntaxError("a phrase of printable characters",
                                         repr(bad.group()), line, col + bad.start() - pos,
                                         self.source)
            self._advance(end + 1 - pos)
            return _Token("STRING", text[pos + 1 : end], line, col)
        if ch in "{<":
            close = "}" if ch == "{" else ">"
            end = text.find(close, pos + 1)
            newline = text.find("\n", pos + 1)
            if end < 0 or (0 <= newline < end):
                raise GrammarSyntaxError(
                    f"'{close}' to close '{ch}' on the same line", "end of line", line, col, self.source
                )
            self._advance(end + 1 - pos)
            return _Token("TAG" if ch == "{" else "ANGLE", text[pos + 1 : end], line, col)
        if ch == "$":
            match = _NAME.match(text, pos + 1)
            if match is None:
                bad = _Token("SYM", text[pos : pos + 2].strip() or "$", line, col)
                raise self.error("a rule name after '$'", bad)
            self._advance(match.end() - pos)
            return _Token("RULE", match.group(), line, col)
        match = _WORD.match(text, pos)
        if match is not None:
            self._advance(match.end() - pos)
            return _Token("WORD", match.group(), line, col)
        raise GrammarSyntaxError(
            "a quoted phrase, a $rule, a keyword or one of = | ( ) [ ] ; :",
            repr(ch),
            line,
            col,
            self.source,
        )


# ---------------------------------------------------------------------------------------------
# Parser

_ITEM_START = "a quoted phrase, a $rule, '(' or '['"


class _Parser:
    def __init__(self, text: str, source: str) -> None:
        self.scan = _Scanner(text, source)
        self.source = source
        self._rule = ""
        self._depth = 0

    def _label(self, text: str, token: _Token) -> str:
        """A semantic value is a label: normalised, in the label alphabet (docs/labels.md)."""
        value = normalize_label(text)
        problem = label_problem(value)
        if problem is not None:
            raise GrammarError(f"semantic value: {problem}", token.line, token.col, self.source)
        return value

    def expect_sym(self, sym: str, context: str) -> _Token:
        token = self.scan.next()
        if token.kind != "SYM" or token.text != sym:
            raise self.scan.error(f"'{sym}' {context}", token)
        return token

    def grammar(self) -> AbnfGrammar:
        version, encoding = self.scan.read_header()
        language: str | None = None
        tag_format: str | None = None
        root: str | None = None
        rules: dict[str, Rule] = {}
        while True:
            token = self.scan.peek()
            if token.kind == "EOF":
                break
            if token.kind == "WORD" and token.text == "language":
                self.scan.next()
                value = self.scan.next()
                if value.kind != "WORD":
                    raise self.scan.error("a language code such as es-ES", value)
                language = value.text
                self.expect_sym(";", "after the language declaration")
            elif token.kind == "WORD" and token.text == "tag-format":
                self.scan.next()
                value = self.scan.next()
                if value.kind not in ("ANGLE", "WORD"):
                    raise self.scan.error("a tag format such as <loq-semantics/1.0>", value)
                tag_format = value.text
                self.expect_sym(";", "after the tag-format declaration")
            elif token.kind == "WORD" and token.text == "mode":
                self.scan.next()
                value = self.scan.next()
                if value.kind != "WORD" or value.text != "voice":
                    raise self.scan.error("'voice' (the only supported mode)", value)
                self.expect_sym(";", "after the mode declaration")
            elif token.kind == "WORD" and token.text == "root":
                self.scan.next()
                value = self.scan.next()
                if value.kind != "RULE":
                    raise self.scan.error("the root rule name ($name)", value)
                root = value.text
                self.expect_sym(";", "after the root declaration")
            elif token.kind == "RULE" or (token.kind == "WORD" and token.text in ("public", "private")):
                rule = self.rule()
                if rule.name in rules:
                    first = rules[rule.name]
                    raise GrammarError(
                        f"rule ${rule.name} is defined twice (first on line {first.line})",
                        rule.line,
                        rule.col,
                        self.source,
                    )
                rules[rule.name] = rule
            else:
                raise self.scan.error(
                    "a declaration (language, tag-format, root, mode) or a rule ($name = ...;)", token
                )
        if not rules:
            token = self.scan.peek()
            raise self.scan.error("at least one rule ($name = ...;)", token)
        if root is None:
            if "root" in rules:
                root = "root"
            else:
                public = [r for r in rules.values() if r.public]
                root = (public or list(rules.values()))[0].name
        if root not in rules:
            raise GrammarError(f"the root rule ${root} is not defined", source=self.source)
        grammar = AbnfGrammar(self.source, version, encoding, language, tag_format, root, rules)
        _check_references(grammar)
        return grammar

    def rule(self) -> Rule:
        public = False
        token = self.scan.next()
        if token.kind == "WORD":
            public = token.text == "public"
            token = self.scan.next()
            if token.kind != "RULE":
                raise self.scan.error("a rule name ($name)", token)
        name = token.text
        if name in _SPECIAL_RULES:
            raise GrammarError(f"${name} is a special rule and cannot be redefined", token.line, token.col, self.source)
        self.expect_sym("=", f"after the rule name ${name}")
        self._rule = name
        expansion = self.expansion(closers=(";",))
        self.expect_sym(";", f"to end the rule ${name}")
        return Rule(name, expansion, public, token.line, token.col)

    def expansion(self, closers: tuple[str, ...]) -> Node:
        options = [self.sequence(closers)]
        while self._at_sym("|"):
            self.scan.next()
            options.append(self.sequence(closers))
        return options[0] if len(options) == 1 else Alternatives(tuple(options))

    def _at_sym(self, *symbols: str) -> bool:
        token = self.scan.peek()
        return token.kind == "SYM" and token.text in symbols

    def sequence(self, closers: tuple[str, ...]) -> Node:
        items: list[Node] = []
        while True:
            token = self.scan.peek()
            if token.kind == "EOF" or self._at_sym("|", ";", ")", "]", *closers):
                break  # the caller says which closer it expected
            item = self.item()
            if isinstance(item, RuleRef) and self._at_sym("="):
                # "$a = ... $b = ...": the ';' of the previous rule is missing.
                raise GrammarSyntaxError(
                    f"';' to end the rule ${self._rule}",
                    f"the start of the rule ${item.name}",
                    item.line,
                    item.col,
                    self.source,
                )
            items.append(item)
        if not items:
            raise self.scan.error(_ITEM_START, self.scan.peek())
        return items[0] if len(items) == 1 else Concatenation(tuple(items))

    def item(self) -> Node:
        node = self.primary()
        tags = 0
        while self.scan.peek().kind == "TAG":
            tag = self.scan.next()
            tags += 1
            if tags > 4:
                raise GrammarError(f"more than 4 slot tags on one item in rule ${self._rule}",
                                   tag.line, tag.col, self.source)
            match = _SLOT_TAG.fullmatch(tag.text)
            if match is None:
                raise self.scan.error("a slot tag such as {<@POSITION $value>}", tag)
            value = None if match["value"] == "$value" else self._label(match["value"], tag)
            node = Tagged(node, match["slot"], value, tag.line, tag.col)
        return node

    def primary(self) -> Node:
        token = self.scan.next()
        if token.kind == "STRING":
            words = tuple(token.text.lower().split())
            if not words:
                raise self.scan.error("a phrase with at least one word", token)
            value = None
            if self._at_sym(":"):
                self.scan.next()
                tag = self.scan.next()
                if tag.kind != "WORD" or _NAME.fullmatch(tag.text) is None:
                    raise self.scan.error("a semantic value after ':' (such as STAND)", tag)
                value = self._label(tag.text, tag)
            return Terminal(words, value, token.line, token.col)
        if token.kind == "RULE":
            if token.text == "GARBAGE":
                return Garbage(token.line, token.col)
            if token.text == "NULL":
                return Concatenation(())
            if token.text == "VOID":
                raise GrammarError("$VOID is not supported", token.line, token.col, self.source)
            return RuleRef(token.text, token.line, token.col)
        if token.kind == "SYM" and token.text in "([":
            self._depth += 1
            if self._depth > MAX_BRACKETS:
                raise GrammarError(
                    f"brackets nested more than {MAX_BRACKETS} deep in rule ${self._rule}",
                    token.line, token.col, self.source,
                )
            close = ")" if token.text == "(" else "]"
            inner = self.expansion(closers=(close,))
            self.expect_sym(close, f"to close the '{token.text}' on line {token.line}, col {token.col}")
            self._depth -= 1
            return inner if token.text == "(" else OptionalGroup(inner)
        raise self.scan.error(_ITEM_START, token)


_SPECIAL_RULES = ("GARBAGE", "NULL", "VOID")


def _children(node: Node) -> tuple[Node, ...]:
    if isinstance(node, Concatenation):
        return node.items
    if isinstance(node, Alternatives):
        return node.options
    if isinstance(node, (OptionalGroup, Tagged)):
        return (node.item,)
    return ()


def _walk(node: Node) -> Iterable[Node]:
    """Every node of a subtree, parents first (iterative: no recursion on deep input)."""
    stack = [node]
    while stack:
        current = stack.pop()
        yield current
        stack.extend(reversed(_children(current)))


def _refs_with_depth(node: Node) -> tuple[int, list[tuple[int, RuleRef]]]:
    """(nesting depth of the subtree, [(depth at the reference, reference)])."""
    deepest = 0
    refs: list[tuple[int, RuleRef]] = []
    stack: list[tuple[Node, int]] = [(node, 1)]
    while stack:
        current, depth = stack.pop()
        deepest = max(deepest, depth)
        if isinstance(current, RuleRef):
            refs.append((depth, current))
        stack.extend((child, depth + 1) for child in _children(current))
    return deepest, refs


def _check_references(grammar: AbnfGrammar) -> None:
    """Every reference is defined, no rule refers to itself (directly or not), and the
    nesting along any path from any rule stays within ``MAX_DEPTH``. Iterative."""
    local = {name: _refs_with_depth(rule.expansion) for name, rule in grammar.rules.items()}
    for _, refs in local.values():
        for _, ref in refs:
            if ref.name not in grammar.rules:
                raise GrammarError(f"rule ${ref.name} is not defined", ref.line, ref.col, grammar.source)
    total: dict[str, int] = {}
    for start in grammar.rules:
        if start in total:
            continue
        path: list[str] = [start]
        on_path = {start}
        pending: list[list[tuple[int, RuleRef]]] = [list(local[start][1])]
        while path:
            if pending[-1]:
                _, ref = pending[-1].pop()
                if ref.name in on_path:
                    cycle = " -> ".join(f"${n}" for n in [*path[path.index(ref.name):], ref.name])
                    raise GrammarError(f"recursive rules cannot be expanded: {cycle}",
                                       ref.line, ref.col, grammar.source)
                if ref.name not in total:
                    path.append(ref.name)
                    on_path.add(ref.name)
                    pending.append(list(local[ref.name][1]))
                continue
            name = path.pop()
            on_path.discard(name)
            pending.pop()
            own, refs = local[name]
            depth = max([own, *(d + total[r.name] for d, r in refs)])
            total[name] = depth
            if depth > MAX_DEPTH:
                chain = [name]
                while True:
                    deepest = [(d + total[r.name], r.name) for d, r in local[chain[-1]][1]]
                    if not deepest or len(chain) > 4:
                        break
                    chain.append(max(deepest)[1])
                shown = " -> ".join(f"${n}" for n in chain) + (" -> ..." if len(chain) > 4 else "")
                rule = grammar.rules[name]
                raise GrammarError(
                    f"rule ${name} nests brackets and rule references more than {MAX_DEPTH} "
                    f"deep ({shown})", rule.line, rule.col, grammar.source,
                )


def parse(text: str, source: str = "<grammar>") -> AbnfGrammar:
    """Parse grammar text; raise :class:`GrammarSyntaxError` / :class:`GrammarError` on problems."""
    if len(text) > MAX_GRAMMAR_BYTES:
        raise GrammarError(f"grammar text longer than {MAX_GRAMMAR_BYTES} characters", source=source)
    return _Parser(text, source).grammar()


def read_grammar_bytes(path: str | os.PathLike[str]) -> bytes:
    """A grammar file's bytes, refusing (unread) one over ``MAX_GRAMMAR_BYTES``."""
    with open(path, "rb") as stream:
        data = stream.read(MAX_GRAMMAR_BYTES + 1)
    if len(data) > MAX_GRAMMAR_BYTES:
        raise GrammarError(f"grammar file larger than {MAX_GRAMMAR_BYTES} bytes", source=os.fspath(path))
    return data


def decode(data: bytes, source: str = "<grammar>") -> str:
    """Decode grammar file bytes with the encoding its header declares (UTF-8 by default)."""
    head = data[:200].split(b"\n", 1)[0].decode("ascii", errors="replace")
    match = _HEADER.match(head.lstrip("\ufeff\ufffd"))
    encoding = (match["encoding"] if match and match["encoding"] else None) or "utf-8"
    try:
        return data.decode(encoding)
    except LookupError:
        raise GrammarError(f"unknown encoding {encoding!r} in the header", 1, 1, source) from None
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise GrammarError(f"the text is not valid {encoding}", line, col, source) from None


# ---------------------------------------------------------------------------------------------
# Expansion: slot phrases, command skeletons, recognizer phrases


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


# An enumerated phrase: its words and the semantic values (with locations) seen on the way.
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


def junction_cover(skeleton: Skeleton) -> list[tuple[str, ...]]:
    """Few full phrases of one command shape that together hold every word pair across its joins.

    Vosk turns the phrase list into a bigram model, so what matters is that each pair
    (last word of one part, first word of the next part) occurs, not every combination:
    the cover has the same bigrams as the full product, with a small fraction of its size.
    """
    k = len(skeleton)
    needed: set[tuple[int, str, str]] = set()
    # remaining[i][a]: pairs (a, b) still needed at join i (a = last word of part i).
    remaining: list[dict[str, int]] = [{} for _ in range(k)]
    for i in range(k - 1):
        lasts = {p[-1] for p in skeleton[i].phrases}
        firsts = {p[0] for p in skeleton[i + 1].phrases}
        needed.update((i, a, b) for a in lasts for b in firsts)
        for a in lasts:
            remaining[i][a] = len(firsts)
    # One phrase per (first word, last word): the others score the same (first one wins).
    choices = [list({(p[0], p[-1]): p for p in reversed(seg.phrases)}.values())[::-1]
               for seg in skeleton]
    for i, segment in enumerate(skeleton):
        order = {p: n for n, p in enumerate(segment.phrases)}
        choices[i].sort(key=order.__getitem__)
    cover: list[tuple[str, ...]] = []

    def gain(i: int, previous: tuple[str, ...] | None, phrase: tuple[str, ...]) -> int:
        score = 0
        if previous is not None and (i - 1, previous[-1], phrase[0]) in needed:
            score += 1_000_000  # joins the previous part with a pair not covered yet
        if i < k - 1:
            score += remaining[i].get(phrase[-1], 0)
        return score

    while needed:
        chosen: list[tuple[str, ...]] = []
        for i in range(k):
            previous = chosen[-1] if chosen else None
            chosen.append(max(choices[i], key=lambda p, i=i, prev=previous: gain(i, prev, p)))
        for i in range(k - 1):
            pair = (i, chosen[i][-1], chosen[i + 1][0])
            if pair in needed:
                needed.discard(pair)
                remaining[i][pair[1]] -= 1
        cover.append(tuple(word for phrase in chosen for word in phrase))
    return cover


def cover_work(skeleton: Skeleton) -> int:
    """Roughly the steps ``junction_cover`` takes: pairs to cover x phrases to choose from."""
    pairs = sum(
        len({p[-1] for p in left.phrases}) * len({p[0] for p in right.phrases})
        for left, right in zip(skeleton, skeleton[1:], strict=False)
    )
    return pairs * sum(len(segment.phrases) for segment in skeleton)


def recognizer_phrases(skeletons: Iterable[Skeleton], source: str | None = None) -> list[str]:
    """The phrase list for Vosk: every slot phrase alone (fragments, since people pause), every
    single-part command, and a junction cover of every multi-part command shape."""
    phrases: dict[str, None] = {}
    skeletons = list(skeletons)
    work = sum(cover_work(s) for s in skeletons if len(s) > 1)
    if work > MAX_COVER_WORK:
        widest = max(skeletons, key=cover_work)
        slots = " ".join(f"<@{s.slot}>({len(s.phrases)})" if s.slot else f"({len(s.phrases)} words)"
                         for s in widest)
        raise GrammarError(
            f"the command shapes join too many phrases to cover ({work} steps, limit "
            f"{MAX_COVER_WORK}; widest: {slots}): use fewer synonyms per slot",
            source=source,
        )
    for skeleton in skeletons:
        for segment in skeleton:
            if segment.slot is not None or len(skeleton) == 1:
                phrases.update((" ".join(p), None) for p in segment.phrases)
    for skeleton in skeletons:
        if len(skeleton) > 1:
            phrases.update((" ".join(p), None) for p in junction_cover(skeleton))
    return list(phrases)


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
