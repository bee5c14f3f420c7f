"""The native frame file: JSON Lines, plain (``.jsonl``) or gzip-compressed (``.jsonl.gz``).

Line 1 is the header ``{"format": "poseapp-frames", "version": 1, "joints": [...], "units": "m"}``
(extra keys are kept in ``FrameReader.header``); every other line is one frame
``{"t": ..., "user": ..., "pos": [[x, y, z] x15], "orient": [[x, y, z, w] x15], "conf": [c x15]}``
with an optional ``"label"``. ``"orient"`` may be absent or null: a position-only frame (a camera,
most public Kinect datasets); it reads as an all-NaN orientation block (see ``poseapp.skeleton``)
and is written without ``"orient"``. The header may describe the sensor under ``"sensor"``:
``{"kind": "kinect-sdk", "gives_orientations": false, "height_m": 1.0}`` (each key optional;
``sensor_of(header)`` reads it).

Reading streams the file in chunks of lines (a 1 GB file is never loaded whole) and is
forgiving per line: a malformed frame line is skipped and recorded as ``(line number, reason)``
in ``.skipped`` (unknown extra keys are ignored); a truncated gzip stream (a killed writer) yields every complete line and
then records the truncation. A wrong or missing header refuses the whole file with
``FrameFileError``. Compression is detected from the file's magic bytes, not its name.

Writing rounds values (see the ``*_DECIMALS`` constants) and flushes after every frame, so a
killed process leaves every written line readable. A file written by ``FrameWriter`` reads back
without skipped lines, and writing what was read gives a byte-identical plain file.

Layout: ``header`` (format constants, the header line), ``lines`` (frame lines to batches),
``reader`` (``FrameReader``, ``read_batch``), ``writer`` (``FrameWriter``, ``write_frames``);
every public name is importable from here.
"""

from __future__ import annotations

from poseapp.formats.checks import MIN_QUAT_NORM, QUAT_NORM_TOLERANCE
from poseapp.formats.jsonl.header import (
    CONF_DECIMALS,
    FORMAT_NAME,
    FORMAT_VERSION,
    MAX_HEADER_BYTES,
    POS_DECIMALS,
    QUAT_DECIMALS,
    T_DECIMALS,
    UNITS,
    FrameFileError,
    check_header,
    header_dict,
    sensor_of,
)
from poseapp.formats.jsonl.lines import (
    MAX_LINE_BYTES,
    MAX_SKIP_BYTES,
    parse_lines,
)
from poseapp.formats.jsonl.reader import (
    CHUNK_LINES,
    FrameReader,
    read_batch,
)
from poseapp.formats.jsonl.writer import (
    FrameWriter,
    frame_line,
    stored_frame,
    write_frames,
)

__all__ = [
    "CHUNK_LINES",
    "CONF_DECIMALS",
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "FrameFileError",
    "FrameReader",
    "FrameWriter",
    "MAX_HEADER_BYTES",
    "MAX_LINE_BYTES",
    "MAX_SKIP_BYTES",
    "MIN_QUAT_NORM",
    "POS_DECIMALS",
    "QUAT_DECIMALS",
    "QUAT_NORM_TOLERANCE",
    "T_DECIMALS",
    "UNITS",
    "check_header",
    "frame_line",
    "header_dict",
    "parse_lines",
    "read_batch",
    "sensor_of",
    "stored_frame",
    "write_frames",
]
