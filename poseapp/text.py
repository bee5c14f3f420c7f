"""Text that crosses a trust boundary: the label alphabet and terminal-safe printing.

Labels (pose names) end up in frame files, CSV and ARFF cells, Weka, grammar tags, model
files and terminals, so every entry point checks them against one strict alphabet
(docs/labels.md): after normalising (surrounding whitespace removed, ASCII letters
upper-cased) a label is 1 to 64 characters of ``A-Z``, ``0-9`` and ``_``. Nothing is
silently rewritten beyond that normalisation: anything else is refused with ``LabelError``.

Everything printed from user data (file names, labels read from files, header values,
reasons quoting a file's content) goes through ``safe()``, which escapes control
characters (C0, DEL, C1: ESC sequences that clear the screen or set the title) and
Unicode bidirectional overrides, so a file cannot drive the terminal.
"""

from __future__ import annotations

import re

from poseapp.errors import InputError

#: The label alphabet, after ``normalize_label``.
LABEL_RE = re.compile(r"[A-Z0-9_]{1,64}")
MAX_LABEL_LENGTH = 64

#: Characters a terminal may act on: C0 controls, DEL, C1 controls, bidi embeddings and
#: overrides/isolates, line/paragraph separators.
_UNSAFE_RE = re.compile("[\x00-\x1f\x7f-\x9f\u200e\u200f\u2028\u2029\u202a-\u202e\u2066-\u2069]")
_NAMED = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


class LabelError(InputError):
    """A label outside the label alphabet ([A-Z0-9_]{1,64} after normalising)."""


def _escape(match: re.Match[str]) -> str:
    char = match.group(0)
    named = _NAMED.get(char)
    if named is not None:
        return named
    code = ord(char)
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"


def safe(value: object, keep_newlines: bool = False) -> str:
    """``str(value)`` with control and bidi characters shown as escapes (``\\x1b``, ``\\n``).

    With ``keep_newlines`` a plain ``\\n`` stays (multi-line output such as a tree).
    """
    text = str(value)
    if keep_newlines:
        return "\n".join(_UNSAFE_RE.sub(_escape, line) for line in text.split("\n"))
    return _UNSAFE_RE.sub(_escape, text)


_JSON_UNSAFE_RE = re.compile("[\x7f-\x9f\u200e\u200f\u2028\u2029\u202a-\u202e\u2066-\u2069]")


def safe_json(text: str) -> str:
    """JSON text (``json.dumps(..., ensure_ascii=False)``) with the characters JSON leaves
    raw but a terminal acts on (DEL, C1, bidi) written as ``\\uXXXX``: still the same JSON."""
    return _JSON_UNSAFE_RE.sub(lambda m: f"\\u{ord(m.group()):04x}", text)


def shown(value: object, limit: int = 80) -> str:
    """A terminal-safe, length-capped quotation of user data for an error message."""
    text = safe(value)
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return repr(text) if isinstance(value, str) else text


def normalize_label(text: str) -> str:
    """Strip surrounding whitespace and upper-case ASCII letters (nothing else changes)."""
    stripped = text.strip()
    if stripped.isascii():
        return stripped.upper()
    return stripped


def label_problem(text: object) -> str | None:
    """Why ``text`` (already normalised) is not a label, or None when it is one."""
    if not isinstance(text, str):
        return f"label {shown(text)} is not text"
    if not text:
        return "label is empty"
    if len(text) > MAX_LABEL_LENGTH:
        return f"label {shown(text, 40)} is longer than {MAX_LABEL_LENGTH} characters"
    if LABEL_RE.fullmatch(text) is None:
        return (f"label {shown(text)} has characters outside A-Z, 0-9 and _ "
                "(see docs/labels.md)")
    return None


def is_label(text: object) -> bool:
    """True when ``text`` is a label exactly as stored (already normalised)."""
    return isinstance(text, str) and LABEL_RE.fullmatch(text) is not None


def check_label(text: object, where: str = "") -> str:
    """The normalised label, or ``LabelError`` naming ``where`` (a file, option, line)."""
    normal = normalize_label(text) if isinstance(text, str) else text
    problem = label_problem(normal)
    if problem is not None:
        prefix = f"{safe(where)}: " if where else ""
        raise LabelError(prefix + problem)
    assert isinstance(normal, str)
    return normal


#: Leading characters a spreadsheet reads as a formula (OWASP "CSV injection").
FORMULA_LEADS = ("=", "+", "-", "@", "\t", "\r")


def csv_cell(text: str) -> str:
    """A text cell that a spreadsheet will not evaluate: a formula lead is quoted with ``'``."""
    if text.startswith(FORMULA_LEADS) or text.startswith("'"):
        return "'" + text
    return text


def csv_uncell(text: str) -> str:
    """Undo ``csv_cell`` (a leading ``'`` is always its quote)."""
    return text[1:] if text.startswith("'") else text


__all__ = [
    "LABEL_RE",
    "LabelError",
    "MAX_LABEL_LENGTH",
    "check_label",
    "csv_cell",
    "csv_uncell",
    "is_label",
    "label_problem",
    "normalize_label",
    "safe",
    "safe_json",
    "shown",
]
