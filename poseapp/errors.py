"""One exception family: every error a user can cause is a ``PoseappError``.

Each stage raises its own subclass (a frame file, a grammar, a model file, ...); the
command line catches ``PoseappError`` once and prints it as one line. Subclasses also
keep the builtin base they had (``ValueError``, ``LookupError``, ...) so callers that
catch those still work.
"""

from __future__ import annotations


class PoseappError(Exception):
    """An error caused by the user's input, files, devices or settings: print it, one line."""


class InputError(PoseappError, ValueError):
    """A file or stream that cannot be read as what it claims to be."""


class DeviceUnavailable(PoseappError, RuntimeError):
    """A microphone, speaker, camera or engine that is not there or does not work."""


class OutputError(PoseappError, OSError):
    """A file or folder that cannot be written (exists without --force, read-only, full disk)."""


class InternalError(PoseappError, RuntimeError):
    """A bug in poseapp, reported in one line with where its details were written (the
    screen it broke closed; what the session recorded is on disk)."""
