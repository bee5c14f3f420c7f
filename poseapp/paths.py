"""Where poseapp keeps its own files (standard library only)."""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir(*parts: str) -> Path:
    """``$XDG_CACHE_HOME/poseapp/PARTS`` (``~/.cache/poseapp/...`` when it is unset)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base, "poseapp", *parts)
