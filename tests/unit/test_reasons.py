"""Rejection reasons are data (a code and its parameters) that every front end renders in
the interface language with one function."""

from __future__ import annotations

import io

import pytest

from poseapp import records
from poseapp.events import Utterance
from poseapp.speech import reasons
from poseapp.speech.grammar import Grammar
from poseapp.speech.labeler import Labeler

REJECTED = {
    "es": ["girado", "a la derecha", "de pie", "", "hola qué tal", "de pie para",
           "girado a la derecha y a la izquierda", "cambio para", "sentado de pie girado al frente",
           "girado a la derecha para de etiquetar", "de pie estoy"],
    "en": ["turned", "to the left", "sitting", "hello there", "turned left and right",
           "standing turned left stop"],
    "ko": ["돌아서", "왼쪽", "안녕"],
}


@pytest.mark.parametrize("language", sorted(REJECTED))
def test_every_rejection_has_a_code_whose_words_are_the_reason(language):
    grammar = Grammar.load(language)
    for text in REJECTED[language]:
        meaning = grammar.interpret(text)
        assert meaning.kind == "REJECT", text
        assert meaning.reason_code in reasons.MESSAGES["en"], (text, meaning.reason_code)
        assert reasons.render(meaning.reason_code, meaning.reason_args) == meaning.reason
        assert meaning.to_dict()["reason_code"] == meaning.reason_code


def test_parameters_are_what_was_heard_and_slot_values_not_sentences():
    es = Grammar.load("es")
    meaning = es.interpret("señalando")
    assert (meaning.reason_code, meaning.reason_args) == ("no_direction", {"phrase": "señalando"})
    two = es.interpret("de pie sentado girado a la derecha")
    assert two.reason_args == {"slot": "POSITION", "values": ["stand", "sit"]}
    assert two.reason == "two positions: stand and sit"


def test_the_position_prompt_is_the_same_words_whatever_the_grammar():
    for language, text in (("es", "girado a la izquierda"), ("ko", "돌아서 왼쪽")):
        labeler = Labeler(Grammar.load(language))
        labeler.feed(Utterance(start=0.0, end=1.0, text=text))
        (command,) = labeler.flush()
        assert command.reason_code == "position_first"
        assert reasons.reason_of(records.Command.of(command)) == "say sitting or standing first"


def test_records_keep_the_code_and_old_records_show_their_words():
    new = records.Rejected(t=1.0, text="girado", reason="no direction heard for 'girado'",
                           reason_code="no_direction", reason_args={"phrase": "girado"})
    back = records.from_json(new.to_json())
    assert back == new and reasons.reason_of(back) == "no direction heard for 'girado'"
    old = records.from_json({"event": "rejected", "t": 1.0, "text": "x",
                             "reason": "di primero si estás sentado o de pie"})
    assert old.reason_code == "" and reasons.reason_of(old) == old.reason
    unknown = records.Rejected(reason="as it was", reason_code="a_newer_code")
    assert reasons.reason_of(unknown) == "as it was"
    broken = records.Rejected(reason="kept", reason_code="no_direction", reason_args={})
    assert reasons.reason_of(broken) == "kept"  # a parameter missing: the stored words
    assert reasons.reason_of(records.Rejected()) == "not a command"


def test_the_headless_printer_renders_reasons_and_poses_like_the_screen():
    from poseapp.cli._frontends import DemoPrinter

    out = io.StringIO()
    printer = DemoPrinter(out)
    printer(records.Session(grammar="es", settle=0.5, features="body").to_json())
    printer(records.Command(t=2.0, kind="LABEL", start=1.0, end=2.0, text="de pie girado al frente",
                            label="STAND_TURNED_FORWARD").to_json())
    printer(records.Rejected(t=3.0, text="girado a la derecha", reason="(ignored)",
                             reason_code="position_first").to_json())
    lines = out.getvalue().splitlines()
    assert lines[1].endswith("-> label de pie y girado al frente (STAND_TURNED_FORWARD)")
    assert lines[2].endswith("-> not understood: say sitting or standing first")
