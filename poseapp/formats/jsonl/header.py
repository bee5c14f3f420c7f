"""The frame file's format constants and its header line (line 1): build, read, check."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from poseapp.errors import InputError
from poseapp.skeleton import JOINTS, N_JOINTS
from poseapp.text import safe

FORMAT_NAME = "poseapp-frames"
FORMAT_VERSION = 1
UNITS = "m"

#: Decimals kept when writing: 0.1 mm, quaternion components to 1e-5, time to 0.1 ms.
POS_DECIMALS = 4
QUAT_DECIMALS = 5
CONF_DECIMALS = 3
T_DECIMALS = 4

#: Longest header line.
MAX_HEADER_BYTES = 1 << 16

_SHAPES = {"pos": (N_JOINTS, 3), "orient": (N_JOINTS, 4), "conf": (N_JOINTS,)}


class FrameFileError(InputError):
    """The file is not a readable poseapp frame file (missing/bad header, unreadable)."""


def header_dict(extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """The header object of a version-1 file, with optional extra keys after the fixed ones."""
    header: dict[str, Any] = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "joints": list(JOINTS),
        "units": UNITS,
    }
    for key, value in (extra or {}).items():
        if key not in header:
            header[key] = value
    return header


def sensor_of(header: dict[str, Any]) -> dict[str, Any]:
    """The header's sensor description (``kind``, ``gives_orientations``, ``height_m``), or {}."""
    sensor = header.get("sensor")
    return dict(sensor) if isinstance(sensor, dict) else {}



def _check_header(line: bytes, path: Path) -> dict[str, Any]:
    where = f"{path}: line 1"
    if not line.strip():
        raise FrameFileError(f"{path}: empty file or empty first line, expected a poseapp header")
    if len(line) > MAX_HEADER_BYTES:
        raise FrameFileError(f"{where}: header longer than {MAX_HEADER_BYTES} bytes: not a poseapp header")
    try:
        header = json.loads(line)
    except (ValueError, RecursionError):
        raise FrameFileError(
            f"{where} is not a poseapp-frames header (not JSON): is this a frame file?"
        ) from None
    if not isinstance(header, dict) or header.get("format") != FORMAT_NAME:
        raise FrameFileError(f'{where} is not a poseapp-frames header (no "format": "{FORMAT_NAME}")')
    version = header.get("version")
    if not isinstance(version, int) or isinstance(version, bool):
        raise FrameFileError(f"{where}: header has no integer version")
    if abs(version) > 1_000_000:
        raise FrameFileError(f"{where}: header version is not a small integer")
    if version > FORMAT_VERSION:
        raise FrameFileError(
            f"{where}: file format version {version} is newer than this poseapp reads "
            f"({FORMAT_VERSION}); upgrade poseapp"
        )
    if version != FORMAT_VERSION:
        raise FrameFileError(f"{where}: unsupported file format version {version}")
    if header.get("joints") != list(JOINTS):
        raise FrameFileError(
            f"{where}: header joints {safe(header.get('joints'))[:200]} do not match poseapp's "
            f"15 joints {list(JOINTS)!r}"
        )
    if header.get("units") != UNITS:
        raise FrameFileError(
            f"{where}: units {safe(repr(header.get('units')))[:80]} are not supported (only 'm')"
        )
    return header



def check_header(line: bytes, where: str) -> dict[str, Any]:
    """The header of a frame stream's first line, or ``FrameFileError`` saying why not."""
    return _check_header(line, where)  # type: ignore[arg-type]

