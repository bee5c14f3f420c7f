"""Typed messages between the session threads and the screens (posted, so thread safe)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from textual.message import Message


@dataclass
class SessionRecord(Message):
    """One record the session emitted (``{"event": kind, ...}``), in the session thread."""

    record: dict[str, Any]

    @property
    def kind(self) -> str:
        return str(self.record.get("event", ""))


@dataclass
class TeachFinished(Message):
    """Training ended: the result record (tree text, training summary) and the warnings."""

    record: dict[str, Any]
    warnings: list[str]


@dataclass
class TrainingValidated(Message):
    """The tree shown after training was cross-validated: the record as ``TeachFinished``'s
    (the cross-validated tree text and training summary: accuracies, confusion, warnings;
    model.json already holds it) and the warnings so far."""

    record: dict[str, Any]
    warnings: list[str]


@dataclass
class RecognizeEnded(Message):
    """The frames of a recognition ran out: the end record with the scores."""

    record: dict[str, Any]


@dataclass
class ResultAction(Message):
    """An action chosen on the results screen: recognize | continue | save_as | next."""

    action: str
    record: dict[str, Any]
