"""Streaming reader of frame files, plain or gzip (detected from the magic bytes)."""

from __future__ import annotations

import gzip
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from poseapp.formats.jsonl.header import MAX_HEADER_BYTES, FrameFileError, _check_header
from poseapp.formats.jsonl.lines import MAX_SKIP_BYTES, _Overlong, _parse_chunk, _read_line
from poseapp.skeleton import Frame, FrameBatch

#: Frame lines parsed and validated together (vectorised); bounds the memory of a stream.
CHUNK_LINES = 256

_GZIP_MAGIC = b"\x1f\x8b"


def _open_binary(path: Path) -> IO[bytes]:
    """Open for reading, decompressing when the file starts with the gzip magic bytes."""
    with open(path, "rb") as probe:
        magic = probe.read(2)
    if magic == _GZIP_MAGIC:
        return gzip.open(path, "rb")  # type: ignore[return-value]
    return open(path, "rb")  # noqa: SIM115 - returned to the caller, closed there


class FrameReader:
    """Stream the frames of a ``.jsonl`` / ``.jsonl.gz`` file.

    The header is checked on construction (``FrameFileError`` if bad). Each iteration reads
    the file afresh and resets ``skipped`` to that pass's ``(line number, reason)`` list.
    """

    def __init__(self, path: str | Path, chunk_lines: int = CHUNK_LINES) -> None:
        self.path = Path(path)
        self.chunk_lines = chunk_lines
        self.skipped: list[tuple[int, str]] = []
        with self._open() as stream:
            self.header: dict[str, Any] = self._read_header(stream)

    def _open(self) -> IO[bytes]:
        try:
            return _open_binary(self.path)
        except FileNotFoundError:
            raise FrameFileError(f"{self.path}: no such file") from None
        except IsADirectoryError:
            raise FrameFileError(f"{self.path}: is a directory, not a frame file") from None
        except OSError as exc:
            raise FrameFileError(f"{self.path}: cannot open ({exc.strerror or exc})") from None

    def _read_header(self, stream: IO[bytes]) -> dict[str, Any]:
        try:
            first = stream.readline(MAX_HEADER_BYTES + 1)
        except (EOFError, OSError, zlib.error) as exc:
            raise FrameFileError(f"{self.path}: unreadable compressed data ({exc})") from None
        return _check_header(first, self.path)

    def batches(self) -> Iterator[FrameBatch]:
        """The frames as consecutive FrameBatch chunks (the fast way to stream a file)."""
        self.skipped = []
        last_t: dict[int, float] = {}
        with self._open() as stream:
            self._read_header(stream)
            number = 1
            pending: list[tuple[int, bytes]] = []
            notice: tuple[int, str] | None = None
            while True:
                try:
                    raw = _read_line(stream)
                except _Overlong:
                    notice = (number + 1, f"line longer than {MAX_SKIP_BYTES >> 20} MB: not a "
                              "frame file from here on, the rest was not read")
                    raw = b""
                except EOFError:
                    notice = (number + 1, "compressed stream is truncated (writer killed?): "
                              "the frames before this line were read")
                    raw = b""
                except (OSError, zlib.error) as exc:
                    notice = (number + 1, f"compressed data is corrupt from here on ({exc})")
                    raw = b""
                if raw:
                    number += 1
                    pending.append((number, raw))
                if pending and (not raw or len(pending) >= self.chunk_lines):
                    chunk = _parse_chunk(pending, last_t)
                    pending = []
                    self.skipped.extend(chunk.skipped)
                    if len(chunk.t):
                        yield FrameBatch(
                            t=chunk.t, user=chunk.user, pos=chunk.pos, orient=chunk.orient,
                            conf=chunk.conf, labels=chunk.labels,
                        )
                if not raw:
                    break
            if notice is not None:
                self.skipped.append(notice)

    def __iter__(self) -> Iterator[Frame]:
        for batch in self.batches():
            yield from batch


def read_batch(path: str | Path) -> tuple[FrameBatch, list[tuple[int, str]]]:
    """All frames of a file as one batch, with the skipped ``(line number, reason)`` list."""
    reader = FrameReader(path)
    batch = FrameBatch.concat(list(reader.batches()))
    return batch, reader.skipped


