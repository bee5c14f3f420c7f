"""Why an utterance was rejected, as a code and its parameters, and the one place that puts
them into words.

The grammar and the labeler say *why* they reject something with a :class:`Reason` (a code
such as ``no_direction`` and parameters such as the phrase heard); every front end (the TUI,
the headless printer, ``poseapp grammar parse``) renders it with :func:`render` in the
interface language, so a Spanish session does not mix English screens with Spanish reasons.
The parameters hold what was heard (quoted as said, in the session's language) and slot
values (``LEFT``, ``STAND``), never sentences.

The interface speaks English (:data:`INTERFACE_LANGUAGE`); a second interface language is a
second table here. Records keep the English sentence in their ``reason`` field as well, so
readers that predate the codes still show something sensible.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

#: The language of poseapp's screens and messages.
INTERFACE_LANGUAGE = "en"

#: Every reason code and its sentence; ``{name}`` is a parameter, ``{name*}`` a list
#: parameter joined with "and", ``{slot_plural}`` the ``slot`` parameter's noun.
MESSAGES: dict[str, dict[str, str]] = {
    "en": {
        "two_commands": "heard both {commands*} in '{text}'",
        "command_with_pose": "heard '{word}' together with pose words: say it on its own",
        "two_poses": "heard two poses: {phrases*}",
        "change_with_pose": "heard both change and a pose in '{text}'",
        "two_values": "two {slot_plural}: {values*}",
        "no_direction": "no direction heard for '{phrase}'",
        "no_action": "no action heard for '{phrase}'",
        "no_action_or_direction_after": "no action or direction heard after '{phrase}'",
        "nothing_heard": "nothing recognizable heard",
        "no_action_or_direction": "no action or direction heard in '{text}'",
        "no_pose_words": "no pose or command words in '{text}'",
        "position_first": "say sitting or standing first",
    },
}
_SLOT_PLURAL = {"en": {"POSITION": "positions", "ACTION": "actions", "DIRECTION": "directions"}}
_AND = {"en": " and "}


@dataclass(frozen=True)
class Reason:
    """A rejection reason: ``code`` (a key of :data:`MESSAGES`) and its parameters."""

    code: str
    args: dict[str, Any] = field(default_factory=dict, hash=False)

    def text(self, language: str = INTERFACE_LANGUAGE) -> str:
        return render(self.code, self.args, language=language)


def render(code: str | None, args: Mapping[str, Any] | None = None, fallback: str = "",
           language: str = INTERFACE_LANGUAGE) -> str:
    """The sentence for ``code`` with ``args``; ``fallback`` (a record's stored ``reason``)
    when the code is empty or unknown (a record from an older or newer writer)."""
    table = MESSAGES.get(language, MESSAGES[INTERFACE_LANGUAGE])
    template = table.get(code or "")
    if template is None:
        return fallback
    values: dict[str, str] = {}
    joiner = _AND.get(language, _AND[INTERFACE_LANGUAGE])
    for key, value in (args or {}).items():
        if isinstance(value, (list, tuple)):
            values[f"{key}*"] = joiner.join(str(v) for v in value)
        else:
            values[key] = str(value)
    slot = str((args or {}).get("slot", ""))
    plural = _SLOT_PLURAL.get(language, _SLOT_PLURAL[INTERFACE_LANGUAGE])
    values["slot_plural"] = plural.get(slot, slot.lower())
    try:
        return template.format_map(values)
    except (KeyError, ValueError, IndexError):  # parameters missing (a malformed record)
        return fallback or code or ""


def reason_of(record: Any) -> str:
    """The interface's sentence for a record (or anything) with ``reason_code``,
    ``reason_args`` and ``reason`` attributes; "not a command" when it says nothing."""
    text = render(getattr(record, "reason_code", ""), getattr(record, "reason_args", None),
                  fallback=str(getattr(record, "reason", "") or ""))
    return text or "not a command"
