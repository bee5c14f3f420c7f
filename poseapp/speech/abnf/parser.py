"""Recursive-descent parser of the ABNF subset, its reference/depth checks, and reading."""

from __future__ import annotations

import os
from collections.abc import Iterable

from poseapp.speech.abnf.nodes import (
    MAX_BRACKETS,
    MAX_DEPTH,
    MAX_GRAMMAR_BYTES,
    AbnfGrammar,
    Alternatives,
    Concatenation,
    Garbage,
    GrammarError,
    GrammarSyntaxError,
    Node,
    OptionalGroup,
    Rule,
    RuleRef,
    Tagged,
    Terminal,
)
from poseapp.speech.abnf.scanner import _HEADER, _NAME, _SLOT_TAG, _Scanner, _Token
from poseapp.text import label_problem, normalize_label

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

