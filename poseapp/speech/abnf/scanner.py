"""Tokens of the ABNF subset: header, comments, phrases, rule names, tags, symbols."""

from __future__ import annotations

import re
from dataclasses import dataclass

from poseapp.speech.abnf.nodes import GrammarSyntaxError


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
