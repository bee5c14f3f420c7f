"""Recorded frames from a file: JSON Lines (``.jsonl``, ``.jsonl.gz``) or a columnar archive
(``.parquet``, ``.npz``; see ``poseapp.formats.columnar``). Files keep their own ``t``."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

from poseapp.formats.jsonl import FrameFileError
from poseapp.skeleton import Frame, FrameBatch
from poseapp.sources.base import FrameSource


def file_kind(path: Path) -> str:
    """"parquet", "npz", "jsonl.gz" or "jsonl", from the file's first bytes."""
    from poseapp.formats.columnar import archive_kind

    kind = archive_kind(path)
    if kind is not None:
        return kind
    try:
        with open(path, "rb") as probe:
            return "jsonl.gz" if probe.read(2) == b"\x1f\x8b" else "jsonl"
    except OSError:
        return "jsonl"


class FileSource(FrameSource):
    """Stream a recording; ``batches()`` is the fast path for whole-file work."""

    kind = "file"
    live = False

    def __init__(self, path: str | Path) -> None:
        super().__init__(str(path))
        self.path = Path(path)
        if not self.path.exists():
            raise FrameFileError(f"{path}: no such file")
        self.format = file_kind(self.path)
        self._reader: Any
        if self.format in ("parquet", "npz"):
            from poseapp.formats.columnar import open_archive

            self._reader = open_archive(self.path)
        else:
            from poseapp.formats.jsonl import FrameReader

            self._reader = FrameReader(self.path)
        self.header = self._reader.header
        self.rate = float(self.header.get("rate") or 30.0)

    def batches(self) -> Iterator[FrameBatch]:
        self.skipped = self._reader.skipped  # the reader resets and fills its list per pass
        for batch in self._reader.batches():
            self.skipped = self._reader.skipped
            self.stats.received += len(batch)
            self.stats.malformed = len(self.skipped)
            yield batch
        self.skipped = self._reader.skipped
        self.stats.malformed = len(self.skipped)

    def __iter__(self) -> Iterator[Frame]:
        for batch in self.batches():
            yield from batch

    def read_all(self) -> tuple[FrameBatch, list[tuple[int, str]]]:
        """Every frame as one batch, with the skipped ``(line or row, reason)`` list."""
        if hasattr(self._reader, "read_all"):  # columnar: read at once, no concatenation
            batch = self._reader.read_all()
            self.skipped = self._reader.skipped
            self.stats.received += len(batch)
            self.stats.malformed = len(self.skipped)
        else:
            batch = FrameBatch.concat(list(self.batches()))
        return batch, list(self.skipped)


def read_frames(path: str | Path) -> tuple[FrameBatch, list[tuple[int, str]]]:
    """All frames of any frame file (JSON Lines, Parquet, .npz) and its skipped lines/rows."""
    return FileSource(path).read_all()
