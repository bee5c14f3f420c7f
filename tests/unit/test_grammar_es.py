"""The Spanish pose grammar (thesis appendix C, extended): every label and control through
several phrasings, Vosk-like damaged text, the "para" rule and rejections with reasons."""

from __future__ import annotations

import pytest

from poseapp.events import ALL_LABELS, split_label
from poseapp.speech.grammar import Grammar, normalize


@pytest.fixture(scope="module")
def es() -> Grammar:
    return Grammar.load("es")


POSITION_WORDS = {
    "SIT": ["sentado", "estoy sentada", "en una silla"],
    "STAND": ["de pie", "estoy levantado", "levantada"],
}
ACTION_WORDS = {
    "TURNED": ["girado", "me giro", "girada"],
    "LOOKING": ["mirando", "mirando hacia", "miro"],
    "POINTING": ["apuntando", "señalando", "estoy señalando"],
}
DIRECTION_WORDS = {
    "LEFT": ["izquierda", "a la izquierda", "hacia mi izquierda"],
    "RIGHT": ["derecha", "a la derecha", "para la derecha"],
    "FORWARD": ["delante", "de frente", "hacia adelante"],
}
TEMPLATES = ["{p} {a} {d}", "{p} y {a} {d}", "{p}, {a} {d}."]


def phrasings(label: str) -> list[str]:
    position, action, direction = split_label(label)
    return [
        template.format(p=POSITION_WORDS[position][i], a=ACTION_WORDS[action][i], d=DIRECTION_WORDS[direction][i])
        for i, template in enumerate(TEMPLATES)
    ]


@pytest.mark.parametrize("label", ALL_LABELS)
def test_every_label_through_several_phrasings(es: Grammar, label: str) -> None:
    position, action, direction = split_label(label)
    for text in phrasings(label):
        meaning = es.interpret(text)
        assert meaning.kind == "LABEL", (text, meaning.reason)
        assert meaning.label == label, text
        assert (meaning.position, meaning.action, meaning.direction) == (position, action, direction)
        assert meaning.reason == ""


@pytest.mark.parametrize("label", ALL_LABELS)
def test_every_label_without_position(es: Grammar, label: str) -> None:
    _, action, direction = split_label(label)
    text = f"{ACTION_WORDS[action][0]} {DIRECTION_WORDS[direction][1]}"
    meaning = es.interpret(text)
    assert meaning.kind == "LABEL" and meaning.position is None and meaning.label is None
    assert (meaning.action, meaning.direction) == (action, direction)


@pytest.mark.parametrize(
    ("text", "label"),
    [
        ("estoy de pie y girado a la derecha", "STAND_TURNED_RIGHT"),  # the design's example
        ("de pie, girado a la derecha", "STAND_TURNED_RIGHT"),
        ("sentado en una silla mirando de frente", "SIT_LOOKING_FORWARD"),
        ("estoy sentada y señalando hacia la izquierda", "SIT_POINTING_LEFT"),
        ("levantado apuntando al frente", "STAND_POINTING_FORWARD"),
        ("de pie mirando hacia delante", "STAND_LOOKING_FORWARD"),
        ("en pie me giro a mi izquierda", "STAND_TURNED_LEFT"),
        ("sentado girado hacia ti", "SIT_TURNED_FORWARD"),
        ("De pie, mirando a la DERECHA!", "STAND_LOOKING_RIGHT"),
        ("sentado y vuelto para la izquierda", "SIT_TURNED_LEFT"),
        ("estoy de pie y estoy apuntando enfrente", "STAND_POINTING_FORWARD"),
    ],
)
def test_natural_sentences(es: Grammar, text: str, label: str) -> None:
    assert es.interpret(text).label == label


@pytest.mark.parametrize(
    ("text", "label"),
    [
        # reordered by the bigram model
        ("a la derecha girado de pie", "STAND_TURNED_RIGHT"),
        ("mirando izquierda sentado", "SIT_LOOKING_LEFT"),
        ("de girado pie derecha", "STAND_TURNED_RIGHT"),  # "pie" still means STAND
        ("la derecha a girado de pie", "STAND_TURNED_RIGHT"),
        # repeated words
        ("de pie de pie girado girado derecha derecha", "STAND_TURNED_RIGHT"),
        ("sentado sentado apuntando a la a la izquierda", "SIT_POINTING_LEFT"),
        # [unk] and filler anywhere ($GARBAGE)
        ("[unk] de pie [unk] girado [unk] a la derecha [unk]", "STAND_TURNED_RIGHT"),
        ("bueno pues estoy sentado eh mirando hacia eh delante vale", "SIT_LOOKING_FORWARD"),
        ("de [unk] pie mirando de [unk] frente", "STAND_LOOKING_FORWARD"),
        # no accents (Vosk models often drop them) and odd case
        ("sentada senalando a la izquierda", "SIT_POINTING_LEFT"),
        ("SENTADO SEÑALANDO HACIA ADELANTE", "SIT_POINTING_FORWARD"),
    ],
)
def test_vosk_like_damaged_text(es: Grammar, text: str, label: str) -> None:
    meaning = es.interpret(text)
    assert meaning.label == label, (text, meaning.reason)


@pytest.mark.parametrize(
    "text",
    ["para", "para de etiquetar", "stop", "ya está bien", "ya esta bien", "déjalo ya", "dejalo ya",
     "cansado", "estoy cansada", "basta", "para ya", "[unk] para", "para para", "se acabó", "Para."],
)
def test_stop(es: Grammar, text: str) -> None:
    meaning = es.interpret(text)
    assert meaning.kind == "STOP", (text, meaning.reason)
    assert meaning.label is None and not meaning.extendable


@pytest.mark.parametrize(
    "text",
    ["pausa", "cambio", "cambio de", "cambiar de", "cambio de posición", "cambio de posicion",
     "cambiar de postura", "un momento", "[unk] cambio [unk]", "vale cambio de pose"],
)
def test_change(es: Grammar, text: str) -> None:
    meaning = es.interpret(text)
    assert meaning.kind == "CHANGE", (text, meaning.reason)
    assert not meaning.extendable


class TestParaRule:
    """"para" is STOP alone; with pose words, or before "la"/"mi"/"delante", a preposition."""

    @pytest.mark.parametrize(
        ("text", "label"),
        [
            ("de pie girado para la derecha", "STAND_TURNED_RIGHT"),
            ("sentado mirando para delante", "SIT_LOOKING_FORWARD"),
            ("de pie girado para derecha", "STAND_TURNED_RIGHT"),  # "la" lost: still a preposition
            ("de pie para la derecha girado", "STAND_TURNED_RIGHT"),  # reordered
            ("de pie girado derecha para", "STAND_TURNED_RIGHT"),  # "para" after the pose words
        ],
    )
    def test_para_with_pose_words_is_a_preposition(self, es: Grammar, text: str, label: str) -> None:
        assert es.interpret(text).label == label

    def test_para_with_an_incomplete_pose_is_not_stop(self, es: Grammar) -> None:
        meaning = es.interpret("girado para")
        assert meaning.kind == "REJECT" and meaning.missing == ("direction",)
        assert meaning.reason == "no direction heard for 'girado'"

    def test_para_before_a_direction_word_is_not_stop(self, es: Grammar) -> None:
        for text in ("para la", "para la [unk]", "[unk] para la"):
            meaning = es.interpret(text)
            assert meaning.kind == "REJECT" and meaning.extendable, text

    def test_strong_stop_with_pose_words_is_rejected(self, es: Grammar) -> None:
        meaning = es.interpret("de pie girado a la derecha ya está bien")
        assert meaning.kind == "REJECT" and not meaning.extendable
        assert meaning.reason == "heard 'ya está bien' together with pose words: say it on its own"

    def test_weak_controls_of_the_grammar(self, es: Grammar) -> None:
        assert es.weak_controls == ["para"]
        assert es.is_weak_control("Para") and not es.is_weak_control("stop")


class TestAmbiguities:
    def test_cambio_de_posicion_is_change_not_a_pose(self, es: Grammar) -> None:
        assert es.interpret("cambio de posición").kind == "CHANGE"

    def test_change_with_a_complete_pose_is_the_label(self, es: Grammar) -> None:
        assert es.interpret("cambio, de pie girado a la derecha").label == "STAND_TURNED_RIGHT"
        assert es.interpret("cambio de pie mirando a la izquierda").label == "STAND_LOOKING_LEFT"

    def test_change_with_part_of_a_pose_is_change_that_may_grow(self, es: Grammar) -> None:
        meaning = es.interpret("cambio de pie")
        assert meaning.kind == "CHANGE" and meaning.position == "STAND"
        assert meaning.missing == ("action", "direction") and meaning.extendable

    def test_de_pie_and_de_frente(self, es: Grammar) -> None:
        assert es.interpret("de pie mirando de frente").label == "STAND_LOOKING_FORWARD"
        assert es.interpret("de frente de pie mirando").label == "STAND_LOOKING_FORWARD"
        assert es.interpret("de pie").position == "STAND"
        assert es.interpret("de frente").direction == "FORWARD"

    def test_estoy_is_filler_or_part_of_a_phrase(self, es: Grammar) -> None:
        assert es.interpret("estoy mirando a la izquierda").action == "LOOKING"
        assert es.interpret("estoy de pie estoy mirando a la izquierda").label == "STAND_LOOKING_LEFT"

    def test_accents_are_folded(self) -> None:
        assert normalize("Está BIEN, déjalo ¡ya!") == ["esta", "bien", "dejalo", "ya"]
        assert normalize("[unk] señalando") == ["[unk]", "senalando"]


@pytest.mark.parametrize(
    ("text", "reason", "missing"),
    [
        ("girado", "no direction heard for 'girado'", ("direction",)),
        ("de pie girado", "no direction heard for 'girado'", ("direction",)),
        ("senalando", "no direction heard for 'señalando'", ("direction",)),
        ("a la derecha", "no action heard for 'a la derecha'", ("action",)),
        ("sentado a la izquierda", "no action heard for 'a la izquierda'", ("action",)),
        ("de pie", "no action or direction heard after 'de pie'", ("action", "direction")),
        ("", "nothing recognizable heard", ("action", "direction")),
        ("[unk] [unk]", "nothing recognizable heard", ("action", "direction")),
        ("hola qué tal", "no pose or command words in 'hola qué tal'", ("action", "direction")),
    ],
)
def test_incomplete_is_rejected_and_may_grow(es: Grammar, text: str, reason: str, missing: tuple) -> None:
    meaning = es.interpret(text)
    assert meaning.kind == "REJECT"
    assert meaning.reason == reason
    assert meaning.missing == missing and meaning.extendable


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("girado a la derecha y a la izquierda", "two directions: right and left"),
        ("de pie sentado girado a la derecha", "two positions: stand and sit"),
        ("girado mirando a la derecha", "two actions: turned and looking"),
        ("cambio para de etiquetar", "heard both stop and change in 'cambio para de etiquetar'"),
    ],
)
def test_contradictions_are_rejected_for_good(es: Grammar, text: str, reason: str) -> None:
    meaning = es.interpret(text)
    assert meaning.kind == "REJECT" and meaning.reason == reason
    assert not meaning.extendable


def test_heard_lists_the_phrases_as_written(es: Grammar) -> None:
    meaning = es.interpret("estoy de pie y girado a la derecha")
    assert meaning.heard == (
        ("POSITION", "STAND", "estoy de pie"),
        ("ACTION", "TURNED", "girado"),
        ("DIRECTION", "RIGHT", "a la derecha"),
    )
    assert meaning.to_dict()["label"] == "STAND_TURNED_RIGHT"


def test_thesis_words_are_all_there(es: Grammar) -> None:
    """Appendix C's terminals, repaired, with their values."""
    thesis = {
        "POSITION": {"sentado": "SIT", "en una silla": "SIT", "de pie": "STAND", "levantado": "STAND"},
        "ACTION": {"girado": "TURNED", "mirando": "LOOKING", "apuntando": "POINTING"},
        "DIRECTION": {"derecha": "RIGHT", "izquierda": "LEFT", "delante": "FORWARD"},
        "STOP_COMMAND": {p: "STOP" for p in ("para", "para de etiquetar", "stop", "ya está bien", "déjalo ya", "cansado")},
        "CHANGE_COMMAND": {p: "CHANGE" for p in ("pausa", "cambio", "cambio de", "cambiar de")},
    }
    for slot, phrases in thesis.items():
        for phrase, value in phrases.items():
            assert phrase in es.slot_values[slot][value], (slot, phrase)
    assert es.language == "es" and es.locale == "es-ES"
    assert len(es.labels) == 18
    assert {"de", "pie", "girado", "señalando", "déjalo"} <= es.vocabulary
