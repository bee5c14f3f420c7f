"""The English pose grammar: same semantics as the Spanish one, in English words."""

from __future__ import annotations

import pytest

from poseapp.events import ALL_LABELS, split_label
from poseapp.speech.grammar import Grammar


@pytest.fixture(scope="module")
def en() -> Grammar:
    return Grammar.load("en")


POSITION_WORDS = {
    "SIT": ["sitting", "i'm sitting", "on a chair"],
    "STAND": ["standing", "i am standing", "standing up"],
}
ACTION_WORDS = {
    "TURNED": ["turned", "facing", "turning"],
    "LOOKING": ["looking", "i'm looking", "look"],
    "POINTING": ["pointing", "point", "i'm pointing"],
}
DIRECTION_WORDS = {
    "LEFT": ["left", "to the left", "to my left"],
    "RIGHT": ["right", "to the right", "towards the right"],
    "FORWARD": ["forward", "straight ahead", "at you"],
}
TEMPLATES = ["{p} {a} {d}", "{p} and {a} {d}", "{p}, {a} {d}."]


@pytest.mark.parametrize("label", ALL_LABELS)
def test_every_label_through_several_phrasings(en: Grammar, label: str) -> None:
    position, action, direction = split_label(label)
    for i, template in enumerate(TEMPLATES):
        text = template.format(
            p=POSITION_WORDS[position][i], a=ACTION_WORDS[action][i], d=DIRECTION_WORDS[direction][i]
        )
        meaning = en.interpret(text)
        assert meaning.kind == "LABEL", (text, meaning.reason)
        assert meaning.label == label, text


@pytest.mark.parametrize(
    ("text", "label"),
    [
        ("I'm standing and turned to the right", "STAND_TURNED_RIGHT"),
        ("I’m sitting on a chair looking forward", "SIT_LOOKING_FORWARD"),  # curly apostrophe
        ("standing, pointing at you", "STAND_POINTING_FORWARD"),
        ("sitting down and facing left", "SIT_TURNED_LEFT"),
        ("on my feet looking towards the left", "STAND_LOOKING_LEFT"),
        # Vosk-like damage: reordered, repeated, [unk]
        ("to the right turned standing", "STAND_TURNED_RIGHT"),
        ("sitting sitting pointing pointing left left", "SIT_POINTING_LEFT"),
        ("[unk] standing [unk] looking [unk] ahead", "STAND_LOOKING_FORWARD"),
        ("up standing looking the front to", "STAND_LOOKING_FORWARD"),
        ("uh sitting um turned to uh the right", "SIT_TURNED_RIGHT"),
    ],
)
def test_natural_and_damaged_sentences(en: Grammar, text: str, label: str) -> None:
    meaning = en.interpret(text)
    assert meaning.label == label, (text, meaning.reason)


def test_label_without_position(en: Grammar) -> None:
    meaning = en.interpret("pointing to the left")
    assert meaning.kind == "LABEL" and meaning.position is None
    assert (meaning.action, meaning.direction) == ("POINTING", "LEFT")


@pytest.mark.parametrize("text", ["stop", "that's enough", "that’s enough", "I'm tired", "stop labeling", "[unk] stop", "enough"])
def test_stop(en: Grammar, text: str) -> None:
    assert en.interpret(text).kind == "STOP", text


@pytest.mark.parametrize("text", ["change", "pause", "change pose", "change position", "one moment", "[unk] change"])
def test_change(en: Grammar, text: str) -> None:
    assert en.interpret(text).kind == "CHANGE", text


@pytest.mark.parametrize(
    ("text", "reason", "extendable"),
    [
        ("turned", "no direction heard for 'turned'", True),
        ("standing looking", "no direction heard for 'looking'", True),
        ("to the left", "no action heard for 'to the left'", True),
        ("sitting", "no action or direction heard after 'sitting'", True),
        ("turned left and right", "two directions: left and right", False),
        ("sitting standing turned left", "two positions: sit and stand", False),
        ("standing turned left stop", "heard 'stop' together with pose words: say it on its own", False),
        ("hello there", "no pose or command words in 'hello there'", True),
    ],
)
def test_rejections_with_reasons(en: Grammar, text: str, reason: str, extendable: bool) -> None:
    meaning = en.interpret(text)
    assert meaning.kind == "REJECT" and meaning.reason == reason
    assert meaning.extendable is extendable


def test_english_has_no_weak_controls_and_all_labels(en: Grammar) -> None:
    assert en.weak_controls == []
    assert en.language == "en" and len(en.labels) == 18
    assert "that's" in en.vocabulary
