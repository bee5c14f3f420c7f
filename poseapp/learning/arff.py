"""Weka's ARFF format (read and write) and the same tables as CSV.

Reading accepts what Weka writes: ``%`` comments, case-insensitive ``@relation``,
``@attribute NAME TYPE`` with types ``numeric``/``real``/``integer``, ``{nominal, ...}``,
``string`` and ``date`` (kept as text), names and values quoted with ``'`` or ``"``,
missing values ``?`` (NaN for numbers, None for the rest), and sparse rows
``{index value, ...}`` (absent numeric values are 0, as in Weka).
"""

from __future__ import annotations

import csv
import io
import math
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from poseapp.errors import InputError


class ArffError(InputError):
    """A malformed ARFF or CSV file; the message has the file and line."""


@dataclass
class Attribute:
    name: str
    kind: str  # "numeric" | "nominal" | "string" | "date"
    values: tuple[str, ...] = ()  # nominal values


@dataclass
class ArffData:
    """A parsed table: numeric columns as float64 (NaN = missing), others as object."""

    relation: str
    attributes: list[Attribute]
    columns: list[np.ndarray]
    #: The leading numeric columns as one (rows, columns) float64 block when the reader
    #: parsed them at once (``columns`` are then views of it): read-only by convention.
    block: np.ndarray | None = field(default=None, repr=False)

    @property
    def names(self) -> list[str]:
        return [a.name for a in self.attributes]

    def __len__(self) -> int:
        return len(self.columns[0]) if self.columns else 0

    def numeric_matrix(self, names: list[str]) -> np.ndarray:
        """The named numeric columns as a (rows, len(names)) float64 matrix (do not modify:
        it may be the reader's own block, returned without copying)."""
        if self.block is not None and names == self.names[: self.block.shape[1]]:
            return self.block
        index = {a.name: i for i, a in enumerate(self.attributes)}
        return np.column_stack([self.columns[index[n]].astype(np.float64) for n in names]) \
            if names else np.zeros((len(self), 0))


# Weka's Utils.quote: these characters are backslash-escaped (and force quotes); the
# others below force quotes. Other control characters (ESC, ...) are whitespace to Weka's
# tokenizer, so they are quoted too and written as octal escapes, which Weka's tokenizer
# (java.io.StreamTokenizer) and ours both read back.
_ESCAPES = {"\\": "\\\\", "'": "\\'", '"': '\\"', "\n": "\\n", "\r": "\\r",
            "\t": "\\t", "%": "\\%"}
_NEEDS_ESCAPE = re.compile(r"[\\'\"%\x00-\x1f\x7f]")
_NEEDS_QUOTES = re.compile(r"[\s,{}\x00-\x20\x7f]")


def _escape_char(match: re.Match[str]) -> str:
    char = match.group(0)
    return _ESCAPES.get(char) or f"\\{ord(char):03o}"


def quote(text: str) -> str:
    """An ARFF name or value, quoted and escaped as Weka's ``Utils.quote`` does when needed."""
    if _NEEDS_ESCAPE.search(text):
        return "'" + _NEEDS_ESCAPE.sub(_escape_char, text) + "'"
    if text == "" or text == "?" or _NEEDS_QUOTES.search(text):
        return "'" + text + "'"
    return text


def write_arff(path: str | Path, relation: str, names: list[str], x: np.ndarray,
               labels: np.ndarray | list[str], classes: list[str] | None = None,
               class_name: str = "class", comments: list[str] = ()) -> None:
    """Numeric columns ``x`` (n, d) plus a nominal class as the last attribute.

    NaN becomes ``?``. Written atomically (temporary file then rename).
    """
    path = Path(path)
    labels = np.asarray(labels, dtype=object)
    if classes is None:
        classes = sorted({str(v) for v in labels if v is not None})
    lines = [f"% {c}" for c in comments]
    lines.append(f"@relation {quote(relation)}")
    lines.append("")
    lines += [f"@attribute {quote(n)} numeric" for n in names]
    lines.append(f"@attribute {quote(class_name)} {{{','.join(quote(c) for c in classes)}}}")
    lines += ["", "@data"]
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
        fh.write("\n".join(lines) + "\n")
        _write_rows(fh, x, [("?" if v is None else quote(str(v))) for v in labels])
    tmp.replace(path)


def _write_rows(fh, x: np.ndarray, last: list[str]) -> None:
    """Rows of numbers then the last value; NaN and infinities become ``?``.

    float32 columns are written with 9 significant digits, which round-trip every float32
    exactly (float64 ones with Python's shortest repr): half the digits of a float64 repr,
    so the file is smaller and faster to read for poseapp and Weka alike.
    """
    x = np.asarray(x)
    n, d = x.shape if x.ndim == 2 else (len(x), 0)
    single = x.dtype == np.float32
    row_format = ",".join(["%.9g"] * d)
    for start in range(0, n, 4096):
        block = x[start : start + 4096].astype(np.float64)
        block[~np.isfinite(block)] = np.nan
        tails = last[start : start + 4096]
        if single and d:
            text = [(row_format % tuple(row)).replace("nan", "?") for row in block.tolist()]
        else:
            text = [",".join(_fmt(v) for v in row) for row in block.tolist()]
        if d:
            fh.write("".join(f"{row},{tail}\n" for row, tail in zip(text, tails, strict=True)))
        else:
            fh.write("".join(f"{tail}\n" for tail in tails))


def _fmt(v: float) -> str:
    return "?" if v != v else repr(v)


def write_csv(path: str | Path, names: list[str], x: np.ndarray, labels, class_name="class") -> None:
    """The same table as CSV with a header row; missing values are empty cells."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(list(names) + [class_name])
        for row, lab in zip(np.asarray(x).tolist(), labels, strict=True):
            writer.writerow(["" if v != v else repr(v) for v in row] + ["" if lab is None else lab])
    tmp.replace(path)


def read_csv_table(path: str | Path) -> ArffData:
    """A CSV table with a header; columns that all parse as numbers are numeric."""
    path = Path(path)
    try:
        with open(path, encoding="utf-8", newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise ArffError(f"{path}: cannot read it ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ArffError(f"{path}: not a text CSV file") from None
    if not rows:
        raise ArffError(f"{path}: empty CSV file")
    header, body = rows[0], rows[1:]
    for i, row in enumerate(body, start=2):
        if len(row) != len(header):
            raise ArffError(f"{path}:{i}: {len(row)} values, the header has {len(header)}")
    attributes, columns = [], []
    for j, name in enumerate(header):
        cells = [r[j] for r in body]
        try:
            col = np.array([float(c) if c not in ("", "?") else np.nan for c in cells])
            attributes.append(Attribute(name, "numeric"))
        except ValueError:
            col = np.array([None if c in ("", "?") else c for c in cells], dtype=object)
            attributes.append(Attribute(name, "nominal", tuple(sorted({c for c in col if c}))))
        columns.append(col)
    return ArffData(path.stem, attributes, columns)


# ---------------------------------------------------------------------- reading

# A quoted token: unambiguous, so matching is linear in its length (no backtracking blow-up).
_QUOTED = {"'": re.compile(r"'((?:[^'\\]|\\.)*)'", re.DOTALL),
           '"': re.compile(r'"((?:[^"\\]|\\.)*)"', re.DOTALL)}
_BACKSLASH = re.compile(r"\\([0-7]{1,3}|.)", re.DOTALL)
_NAMED_ESCAPES = {"n": "\n", "r": "\r", "t": "\t", "b": "\b", "f": "\f", "a": "\a", "v": "\v"}
_BLANKS = " \t\r\n\x0b\x0c"


def _unescape(match: re.Match[str]) -> str:
    code = match.group(1)
    if code[0] in "01234567":
        return chr(int(code, 8))
    return _NAMED_ESCAPES.get(code, code)


def _unquote(text: str) -> str:
    """Backslash escapes as java.io.StreamTokenizer (Weka's reader) reads them."""
    return _BACKSLASH.sub(_unescape, text) if "\\" in text else text


def _split_values(line: str, where: str) -> list[str | None]:
    """Comma-separated values with quotes; None for ``?``. Linear in the line's length."""
    if "'" not in line and '"' not in line:
        return [None if v.strip() == "?" else v.strip() for v in line.split(",")]
    out: list[str | None] = []
    n, pos = len(line), 0
    while True:
        while pos < n and line[pos] in _BLANKS:
            pos += 1
        if pos >= n:
            break
        char = line[pos]
        if char in _QUOTED:
            m = _QUOTED[char].match(line, pos)
            if m is None:
                raise ArffError(f"{where}: unclosed quote near {line[pos:pos + 20]!r}")
            out.append(_unquote(m.group(1)))
            pos = m.end()
            while pos < n and line[pos] in _BLANKS:
                pos += 1
            if pos < n and line[pos] != ",":
                raise ArffError(f"{where}: cannot read the values near {line[pos:pos + 20]!r}")
        else:
            end = line.find(",", pos)
            end = n if end < 0 else end
            v = line[pos:end].strip()
            if not v or "{" in v or "}" in v:
                raise ArffError(f"{where}: cannot read the values near {line[pos:pos + 20]!r}")
            out.append(None if v == "?" else v)
            pos = end
        pos += 1  # past the comma
    return out


def _read_name(text: str, where: str) -> tuple[str, str]:
    """A possibly quoted name at the start of ``text`` and the rest."""
    text = text.strip()
    if text[:1] in _QUOTED:
        m = _QUOTED[text[0]].match(text)
        if m is None:
            raise ArffError(f"{where}: unclosed quote in {text[:40]!r}")
        return _unquote(m.group(1)), text[m.end():].strip()
    parts = text.split(None, 1)
    if not parts:
        raise ArffError(f"{where}: a name is missing")
    return parts[0], (parts[1].strip() if len(parts) > 1 else "")


def read_arff(path: str | Path) -> ArffData:
    """Parse an ARFF file (dense and sparse rows); ArffError with file:line on bad input.

    The usual table (numeric attributes, at most a nominal or string class last, no quotes
    in the data) is parsed by numpy's C reader once the header is read (np.loadtxt speed):
    from the file's bytes when the data section has no comments, missing values or blank
    lines with spaces (:func:`_fast_bytes`), else from its lines; any other data section,
    and any file that reader refuses, goes line by line, which gives the error with its
    line number.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ArffError(f"{path}: cannot read it ({exc.strerror})") from None
    fast = _fast_bytes(raw, path)
    if fast is not None:
        return fast
    try:
        text = raw.decode("utf-8", errors="strict")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    del raw
    relation, attributes, data_line, data_start = _read_header(text, path)
    data = text[data_start:]
    lines = data.splitlines()
    if "'" not in data and '"' not in data and "{" not in data:
        fast = _fast_columns(lines, attributes, "?" in data)
        if fast is not None:
            return ArffData(relation, attributes, fast[0], block=fast[1])
    return ArffData(relation, attributes, _slow_columns(lines, data_line, attributes, path))


_DATA_LINE = re.compile(rb"^[ \t]*@data\b[^\n]*\n", re.IGNORECASE | re.MULTILINE)


def _fast_bytes(raw: bytes, path: Path) -> ArffData | None:
    """The usual table read straight from the file's bytes, or None for the other paths
    (which also give every error message).

    Numeric attributes and at most a nominal or string class last, and a data section with
    no quotes, braces, comments, missing values or blank lines: numpy's C reader parses the
    bytes in chunks, the class column going through a converter that keeps its text (the
    reader still checks that every row has every column). No copy of the text is made: on
    100,000 rows x 121 attributes (119 MB) the decoded text, its data part, its lines and
    their numeric parts were four 119 MB copies (0.3-0.5 s of CPU, 120,000 page faults)."""
    match = _DATA_LINE.search(raw)
    if match is None:
        return None
    start = match.end()
    try:
        head = raw[:start].decode("utf-8", errors="strict")
        relation, attributes, _, data_start = _read_header(head, path)
    except (UnicodeDecodeError, ArffError):
        return None
    if data_start != len(head):
        return None
    kinds = [a.kind for a in attributes]
    d = len(attributes)
    tail = kinds[-1] != "numeric"
    if any(k != "numeric" for k in kinds[: d - 1]) or (tail and kinds[-1] == "date") or (
            tail and d == 1):
        return None
    if any(raw.find(char, start) >= 0 for char in (b"'", b'"', b"{", b"%", b"?")):
        return None
    labels: list[str] = []
    converters = {d - 1: lambda text: labels.append(text) or 0.0} if tail else None
    stream = io.BytesIO(raw)
    stream.seek(start)
    try:
        with warnings.catch_warnings():  # an empty data section: the other paths say so
            warnings.simplefilter("ignore", UserWarning)
            x = np.loadtxt(stream, delimiter=",", dtype=np.float64, ndmin=2, comments=None,
                           converters=converters, encoding="utf-8")
    except (ValueError, UnicodeDecodeError):
        return None
    n_numeric = d - 1 if tail else d
    if x.shape[1] != d or len(x) == 0 or (tail and len(labels) != len(x)):
        return None
    block = x[:, :n_numeric]  # the class column's zeros are left out (a view)
    if np.isinf(block).any():
        return None
    columns = [block[:, j] for j in range(n_numeric)]
    if tail:
        stripped: dict[str, str] = {}
        values = [stripped.get(v) or stripped.setdefault(v, v.strip()) for v in labels]
        del labels
        if kinds[-1] == "nominal":
            allowed = set(attributes[-1].values)
            if any(v not in allowed for v in set(values)):
                return None
        elif not all(values):
            return None
        columns.append(np.array(values, dtype=object))
    return ArffData(relation, attributes, columns, block=block)


def _read_header(text: str, path: Path) -> tuple[str, list[Attribute], int, int]:
    """Relation, attributes, the ``@data`` line's number and where the data start."""
    relation = path.stem
    attributes: list[Attribute] = []
    start = 0
    lineno = 0
    while start < len(text):
        end = text.find("\n", start)
        end = len(text) if end < 0 else end
        raw = text[start:end]
        start = end + 1
        lineno += 1
        where = f"{path}:{lineno}"
        line = raw.strip()
        if not line or line.startswith("%"):
            continue
        low = line.lower()
        if low.startswith("@relation"):
            relation, _ = _read_name(line[9:], where)
        elif low.startswith("@attribute"):
            name, rest = _read_name(line[10:], where)
            attributes.append(_parse_type(name, rest, where))
        elif low.startswith("@data"):
            if not attributes:
                raise ArffError(f"{where}: @data before any @attribute")
            return relation, attributes, lineno, start
        else:
            raise ArffError(f"{where}: expected @relation, @attribute or @data, got {line[:30]!r}")
    raise ArffError(f"{path}: no @data section (not an ARFF file?)")


def _fast_columns(lines: list[str], attributes: list[Attribute],
                  missing: bool = True) -> tuple[list[np.ndarray], np.ndarray] | None:
    """The columns by numpy's C parser and the numeric block they are views of, or None when
    this data needs the line-by-line path (which then names the line and value at fault).
    No quotes or braces in ``lines``; ``missing``: some value may be ``?``.

    The lines go to ``np.loadtxt`` as a list (no joined copy of the text, no StringIO) and
    the columns stay views of its matrix: on 100,000 rows x 121 attributes (119 MB) that is
    0.9 s instead of 1.75 s (joining, StringIO and copying the columns out and back in
    cost 0.65 s)."""
    kinds = [a.kind for a in attributes]
    d = len(attributes)
    tail = kinds[-1] != "numeric"
    if any(k != "numeric" for k in kinds[: d - 1]) or (tail and kinds[-1] == "date"):
        return None
    rows = [line for line in (raw.strip() for raw in lines) if line and line[0] != "%"]
    if not rows:
        return None
    if tail:
        if d == 1:
            return None
        parts = [r.rpartition(",") for r in rows]
        heads = [p[0] for p in parts]
        last: list[str | None] = [p[2].strip() for p in parts]
        del parts
    else:
        heads = rows
        last = []
    if missing:
        heads = [h.replace("?", "nan") if "?" in h else h for h in heads]
    n_numeric = d - 1 if tail else d
    try:
        with warnings.catch_warnings():  # an empty data section: the line-by-line path says so
            warnings.simplefilter("ignore", UserWarning)
            x = np.loadtxt(heads, delimiter=",", dtype=np.float64, ndmin=2, comments=None)
    except ValueError:
        return None
    del heads
    if x.shape != (len(rows), n_numeric) or np.isinf(x).any():
        return None
    columns = [x[:, j] for j in range(n_numeric)]
    if tail:
        last = [None if v == "?" else v for v in last]
        col = np.array(last, dtype=object)
        if kinds[-1] == "nominal":
            allowed = set(attributes[-1].values)
            if any(v is not None and v not in allowed for v in set(last)):
                return None
        columns.append(col)
    return columns, x


def _slow_columns(lines: list[str], first_lineno: int, attributes: list[Attribute],
                  path: Path) -> list[np.ndarray]:
    rows: list[list[str | None]] = []
    for offset, raw in enumerate(lines, start=1):
        where = f"{path}:{first_lineno + offset}"
        line = raw.strip()
        if not line or line.startswith("%"):
            continue
        if line.startswith("{"):
            rows.append(_sparse_row(line, attributes, where))
            continue
        values = _split_values(line, where)
        if len(values) != len(attributes):
            raise ArffError(f"{where}: {len(values)} values, expected {len(attributes)}")
        rows.append(values)
    columns = []
    for j, attr in enumerate(attributes):
        cells = [r[j] for r in rows]
        if attr.kind == "numeric":
            try:
                col = np.array([np.nan if c is None else float(c) for c in cells])
            except ValueError:
                bad = next(c for c in cells if c is not None and not _is_number(c))
                raise ArffError(f"{path}: attribute {attr.name!r} is numeric but has the value "
                                f"{bad!r}") from None
            if np.isinf(col).any():
                bad = next(c for c in cells if c is not None and math.isinf(float(c)))
                raise ArffError(f"{path}: attribute {attr.name!r} has the value {bad!r}: "
                                "infinite values are not allowed")
        else:
            col = np.array(cells, dtype=object)
            if attr.kind == "nominal":
                allowed = set(attr.values)
                bad = [c for c in cells if c is not None and c not in allowed]
                if bad:
                    raise ArffError(f"{path}: {bad[0]!r} is not one of the values declared for "
                                    f"{attr.name!r}")
        columns.append(col)
    return columns


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _parse_type(name: str, rest: str, where: str) -> Attribute:
    low = rest.lower()
    if low.startswith("{"):
        end = rest.rfind("}")
        if end < 0:
            raise ArffError(f"{where}: nominal values of {name!r} have no closing '}}'")
        values = [v for v in _split_values(rest[1:end], where) if v is not None]
        return Attribute(name, "nominal", tuple(values))
    kind = low.split()[0] if low else ""
    if kind in ("numeric", "real", "integer"):
        return Attribute(name, "numeric")
    if kind == "string":
        return Attribute(name, "string")
    if kind == "date":
        return Attribute(name, "date")
    raise ArffError(f"{where}: unknown type {rest!r} for attribute {name!r}")


def _sparse_row(line: str, attributes: list[Attribute], where: str) -> list[str | None]:
    end = line.rfind("}")
    if end < 0:
        raise ArffError(f"{where}: sparse row without closing '}}'")
    row: list[str | None] = [("0" if a.kind == "numeric" else (a.values[0] if a.values else None))
                             for a in attributes]
    body = line[1:end].strip()
    if not body:
        return row
    try:
        items = _split_values(body, where)
    except ArffError:
        raise ArffError(f"{where}: cannot read the sparse row {line[:40]!r}") from None
    for item in items:
        parts = (item or "").strip().split(None, 1)
        if not parts:
            raise ArffError(f"{where}: a sparse entry is empty in {line[:40]!r}")
        try:
            index = int(parts[0])
        except ValueError:
            raise ArffError(f"{where}: sparse entry {item!r} does not start with an index") from None
        if not 0 <= index < len(attributes) or len(parts) != 2:
            raise ArffError(f"{where}: sparse entry {item!r} is out of range or has no value")
        value = parts[1].strip()
        if value[:1] in _QUOTED and value[-1:] == value[:1] and len(value) >= 2:
            value = _unquote(value[1:-1])
        row[index] = None if value == "?" else value
    return row
