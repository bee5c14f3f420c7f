"""Weka's ARFF format (read and write) and the same tables as CSV.

Reading accepts what Weka writes: ``%`` comments, case-insensitive ``@relation``,
``@attribute NAME TYPE`` with types ``numeric``/``real``/``integer``, ``{nominal, ...}``,
``string`` and ``date`` (kept as text), names and values quoted with ``'`` or ``"``,
missing values ``?`` (NaN for numbers, None for the rest), and sparse rows
``{index value, ...}`` (absent numeric values are 0, as in Weka).
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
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

    @property
    def names(self) -> list[str]:
        return [a.name for a in self.attributes]

    def __len__(self) -> int:
        return len(self.columns[0]) if self.columns else 0

    def numeric_matrix(self, names: list[str]) -> np.ndarray:
        index = {a.name: i for i, a in enumerate(self.attributes)}
        return np.column_stack([self.columns[index[n]].astype(np.float64) for n in names]) \
            if names else np.zeros((len(self), 0))


_NEEDS_QUOTES = re.compile(r"[\s,{}'\"%\\]")


def quote(text: str) -> str:
    """An ARFF name or value, quoted when it has to be."""
    if text == "" or text == "?" or _NEEDS_QUOTES.search(text):
        return "'" + text.replace("\\", "\\\\").replace("'", "\\'") + "'"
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
    x = np.asarray(x)
    for start in range(0, len(x), 4096):
        block = x[start : start + 4096]
        text = [",".join(_fmt(v) for v in row) for row in block.tolist()]
        fh.write("".join(f"{row},{tail}\n" for row, tail in zip(text, last[start : start + 4096], strict=True)))


def _fmt(v: float) -> str:
    if v != v:
        return "?"
    return repr(v) if not math.isinf(v) else "?"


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

_TOKEN = re.compile(r"""\s*(?:'((?:[^'\\]|\\.)*)'|"((?:[^"\\]|\\.)*)"|([^,\s{}'"][^,{}]*?))\s*(?:,|$)""")


def _unquote(text: str) -> str:
    return re.sub(r"\\(.)", r"\1", text)


def _split_values(line: str, where: str) -> list[str | None]:
    """Comma-separated values with quotes; None for ``?``."""
    if "'" not in line and '"' not in line:
        return [None if v.strip() == "?" else v.strip() for v in line.split(",")]
    out: list[str | None] = []
    pos = 0
    line = line.strip()
    while pos < len(line):
        m = _TOKEN.match(line, pos)
        if not m or m.end() == pos:
            raise ArffError(f"{where}: cannot read the values near {line[pos:pos + 20]!r}")
        if m.group(1) is not None:
            out.append(_unquote(m.group(1)))
        elif m.group(2) is not None:
            out.append(_unquote(m.group(2)))
        else:
            v = m.group(3).strip()
            out.append(None if v == "?" else v)
        pos = m.end()
    return out


def _read_name(text: str, where: str) -> tuple[str, str]:
    """A possibly quoted name at the start of ``text`` and the rest."""
    text = text.strip()
    if text[:1] in ("'", '"'):
        q = text[0]
        i = 1
        while i < len(text):
            if text[i] == "\\":
                i += 2
                continue
            if text[i] == q:
                return _unquote(text[1:i]), text[i + 1 :].strip()
            i += 1
        raise ArffError(f"{where}: unclosed quote in {text!r}")
    parts = text.split(None, 1)
    if not parts:
        raise ArffError(f"{where}: a name is missing")
    return parts[0], (parts[1].strip() if len(parts) > 1 else "")


def read_arff(path: str | Path) -> ArffData:
    """Parse an ARFF file (dense and sparse rows); ArffError with file:line on bad input."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except OSError as exc:
        raise ArffError(f"{path}: cannot read it ({exc.strerror})") from None
    except UnicodeDecodeError:
        try:
            text = path.read_text(encoding="latin-1")
        except OSError as exc:  # pragma: no cover - same file just read
            raise ArffError(f"{path}: cannot read it ({exc})") from None
    relation = path.stem
    attributes: list[Attribute] = []
    rows: list[list[str | None]] = []
    in_data = False
    for lineno, raw in enumerate(text.splitlines(), start=1):
        where = f"{path}:{lineno}"
        line = raw.strip()
        if not line or line.startswith("%"):
            continue
        if not in_data:
            low = line.lower()
            if low.startswith("@relation"):
                relation, _ = _read_name(line[9:], where)
            elif low.startswith("@attribute"):
                name, rest = _read_name(line[10:], where)
                attributes.append(_parse_type(name, rest, where))
            elif low.startswith("@data"):
                if not attributes:
                    raise ArffError(f"{where}: @data before any @attribute")
                in_data = True
            else:
                raise ArffError(f"{where}: expected @relation, @attribute or @data, got {line[:30]!r}")
            continue
        if line.startswith("{"):
            rows.append(_sparse_row(line, attributes, where))
            continue
        values = _split_values(line, where)
        if len(values) != len(attributes):
            raise ArffError(f"{where}: {len(values)} values, expected {len(attributes)}")
        rows.append(values)
    if not in_data:
        raise ArffError(f"{path}: no @data section (not an ARFF file?)")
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
        else:
            col = np.array(cells, dtype=object)
            if attr.kind == "nominal":
                allowed = set(attr.values)
                bad = [c for c in cells if c is not None and c not in allowed]
                if bad:
                    raise ArffError(f"{path}: {bad[0]!r} is not one of the values declared for "
                                    f"{attr.name!r}")
        columns.append(col)
    return ArffData(relation, attributes, columns)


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
    for item in _split_values(body, where):
        if item is None:
            raise ArffError(f"{where}: bad sparse entry")
        parts = item.strip().split(None, 1)
        try:
            index = int(parts[0])
        except ValueError:
            raise ArffError(f"{where}: sparse entry {item!r} does not start with an index") from None
        if not 0 <= index < len(attributes) or len(parts) != 2:
            raise ArffError(f"{where}: sparse entry {item!r} is out of range or has no value")
        value = parts[1].strip()
        if value[:1] in ("'", '"') and value[-1:] == value[:1]:
            value = _unquote(value[1:-1])
        row[index] = None if value == "?" else value
    return row
