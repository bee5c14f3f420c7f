"""The labeler: fragment joining within the window, immediate emission of what cannot grow,
position memory, and exact command times."""

from __future__ import annotations

import pytest

from poseapp.defaults import JOIN_WINDOW_SECONDS
from poseapp.events import Command, Hypothesis, Utterance
from poseapp.speech.grammar import Grammar
from poseapp.speech.labeler import Labeler
from poseapp.speech.reasons import render


@pytest.fixture(scope="module")
def es() -> Grammar:
    return Grammar.load("es")


@pytest.fixture
def labeler(es: Grammar) -> Labeler:
    return Labeler(es, join_window=0.5)


def u(start: float, end: float, text: str) -> Utterance:
    return Utterance(start, end, text)


def test_complete_label_is_emitted_at_once(labeler: Labeler) -> None:
    out = labeler.feed(u(1.0, 2.5, "de pie girado a la derecha"))
    assert out == [Command("LABEL", 1.0, 2.5, "de pie girado a la derecha", label="STAND_TURNED_RIGHT")]
    assert labeler.pending == () and labeler.last_position == "STAND"
    assert labeler.flush(100.0) == []


@pytest.mark.parametrize(("text", "kind"), [("para", "STOP"), ("cambio", "CHANGE"), ("ya está bien", "STOP")])
def test_controls_are_emitted_at_once(labeler: Labeler, text: str, kind: str) -> None:
    assert labeler.feed(u(3.0, 3.5, text)) == [Command(kind, 3.0, 3.5, text)]


def test_contradiction_is_rejected_at_once(labeler: Labeler) -> None:
    out = labeler.feed(u(0.0, 2.0, "girado a la derecha y a la izquierda"))
    assert [(c.kind, c.reason) for c in out] == [("REJECT", "two directions: right and left")]


def test_fragments_within_the_window_are_joined(labeler: Labeler) -> None:
    assert labeler.feed(u(0.0, 0.5, "de pie")) == []
    assert labeler.feed(u(0.75, 1.25, "girado")) == []
    assert labeler.pending == (u(0.0, 0.5, "de pie"), u(0.75, 1.25, "girado"))
    out = labeler.feed(u(1.75, 2.5, "a la derecha"))  # gap 0.5 == window: still joined
    assert out == [Command("LABEL", 0.0, 2.5, "de pie girado a la derecha", label="STAND_TURNED_RIGHT")]
    assert labeler.pending == ()


def test_fragment_after_the_window_is_not_joined(labeler: Labeler) -> None:
    assert labeler.feed(u(0.0, 0.5, "de pie")) == []
    out = labeler.feed(u(1.25, 2.0, "girado a la derecha"))  # gap 0.75 > 0.5
    assert out == [
        Command("REJECT", 0.0, 0.5, "de pie", reason="no action or direction heard after 'de pie'",
                reason_code="no_action_or_direction_after", reason_args={"phrase": "de pie"})
    ]
    # "girado a la derecha" has no position and none is known yet: it waits, then asks.
    assert labeler.flush(2.5) == []
    assert labeler.flush(2.5001) == [
        Command("REJECT", 1.25, 2.0, "girado a la derecha", reason="say sitting or standing first",
                reason_code="position_first")
    ]


def test_flush_waits_for_the_window_exactly(labeler: Labeler) -> None:
    labeler.feed(u(0.0, 1.0, "girado"))
    assert labeler.flush(1.25) == []
    assert labeler.flush(1.5) == []  # now == end + window: not yet past
    out = labeler.flush(1.5001)
    assert out == [Command("REJECT", 0.0, 1.0, "girado", reason="no direction heard for 'girado'")]
    assert labeler.flush(5.0) == []


def test_flush_without_time_gives_out_everything(labeler: Labeler) -> None:
    labeler.feed(u(0.0, 1.0, "de pie mirando"))
    out = labeler.flush()
    assert [(c.kind, c.start, c.end, c.reason) for c in out] == [
        ("REJECT", 0.0, 1.0, "no direction heard for 'mirando'")
    ]


def test_label_without_position_keeps_the_last_position(labeler: Labeler) -> None:
    assert labeler.feed(u(0.0, 1.5, "sentado mirando a la izquierda"))[0].label == "SIT_LOOKING_LEFT"
    assert labeler.feed(u(10.0, 11.0, "girado a la derecha")) == []  # might still get a position
    out = labeler.flush(11.75)
    assert out == [
        Command("LABEL", 10.0, 11.0, "girado a la derecha", label="SIT_TURNED_RIGHT", position_inferred=True)
    ]
    assert labeler.last_position == "SIT"


def test_position_after_the_pose_is_joined(labeler: Labeler) -> None:
    labeler.feed(u(0.0, 1.5, "sentado mirando a la izquierda"))
    assert labeler.feed(u(5.0, 6.0, "girado a la derecha")) == []
    out = labeler.feed(u(6.25, 6.75, "de pie"))
    assert out == [Command("LABEL", 5.0, 6.75, "girado a la derecha de pie", label="STAND_TURNED_RIGHT")]
    assert labeler.last_position == "STAND"


def test_a_control_after_a_pause_is_its_own_command(labeler: Labeler) -> None:
    labeler.feed(u(0.0, 1.0, "de pie girado"))
    out = labeler.feed(u(1.25, 1.75, "cambio"))
    assert out == [
        Command("REJECT", 0.0, 1.0, "de pie girado", reason="no direction heard for 'girado'"),
        Command("CHANGE", 1.25, 1.75, "cambio"),
    ]


def test_para_after_an_unfinished_pose_is_a_preposition(labeler: Labeler) -> None:
    labeler.feed(u(0.0, 1.0, "de pie girado"))
    assert labeler.feed(u(1.25, 1.5, "para")) == []
    out = labeler.feed(u(1.75, 2.5, "la derecha"))
    assert out == [Command("LABEL", 0.0, 2.5, "de pie girado para la derecha", label="STAND_TURNED_RIGHT")]


def test_para_after_a_complete_pose_is_stop(labeler: Labeler) -> None:
    labeler.feed(u(0.0, 1.5, "sentado mirando a la izquierda"))
    labeler.feed(u(5.0, 6.0, "girado a la derecha"))  # waiting for a possible position
    out = labeler.feed(u(6.25, 6.5, "para"))
    assert out == [
        Command("LABEL", 5.0, 6.0, "girado a la derecha", label="SIT_TURNED_RIGHT", position_inferred=True),
        Command("STOP", 6.25, 6.5, "para"),
    ]


def test_a_new_complete_command_does_not_swallow_a_bad_fragment(labeler: Labeler) -> None:
    labeler.feed(u(0.0, 1.0, "de pie girado"))
    out = labeler.feed(u(1.25, 3.0, "sentado mirando a la izquierda"))  # joined would contradict
    assert out == [
        Command("REJECT", 0.0, 1.0, "de pie girado", reason="no direction heard for 'girado'"),
        Command("LABEL", 1.25, 3.0, "sentado mirando a la izquierda", label="SIT_LOOKING_LEFT"),
    ]


def test_change_with_part_of_a_pose_waits_for_the_rest(labeler: Labeler) -> None:
    assert labeler.feed(u(0.0, 1.0, "cambio de pie")) == []
    out = labeler.feed(u(1.5, 2.5, "girado a la derecha"))
    assert out == [Command("LABEL", 0.0, 2.5, "cambio de pie girado a la derecha", label="STAND_TURNED_RIGHT")]
    assert labeler.feed(u(10.0, 11.0, "cambio de pie")) == []
    assert labeler.flush(12.0) == [Command("CHANGE", 10.0, 11.0, "cambio de pie")]


def test_noise_and_empty_results(labeler: Labeler) -> None:
    assert labeler.feed(u(0.0, 0.25, "")) == []
    assert labeler.feed(u(0.5, 0.75, "[unk]")) == []
    out = labeler.feed(u(1.0, 2.0, "de pie girado a la derecha"))
    assert out == [Command("LABEL", 0.5, 2.0, "[unk] de pie girado a la derecha", label="STAND_TURNED_RIGHT")]
    labeler.feed(u(3.0, 3.25, "[unk]"))
    assert labeler.feed(u(3.5, 3.5, "   ")) == []  # an empty result within the window: nothing yet
    out = labeler.feed(u(4.0, 4.0, ""))  # an empty result after the window flushes the noise
    assert out == [Command("REJECT", 3.0, 3.25, "[unk]", reason="nothing recognizable heard")]


def test_position_memory_survives_rejects_and_controls(labeler: Labeler) -> None:
    labeler.feed(u(0.0, 1.0, "de pie mirando a la derecha"))
    labeler.feed(u(2.0, 2.5, "cambio"))
    labeler.feed(u(3.0, 3.5, "hola"))
    labeler.flush(4.5)
    labeler.feed(u(5.0, 6.0, "apuntando de frente"))
    out = labeler.flush()
    assert [(c.label, c.position_inferred) for c in out] == [("STAND_POINTING_FORWARD", True)]
    labeler.reset()
    assert labeler.last_position is None


@pytest.mark.parametrize(
    ("name", "text"), [("es", "girado a la izquierda"), ("en", "turned to the left"),
                       ("ko", "돌아서 왼쪽")]
)
def test_position_prompt_is_a_code_shown_in_the_interface_language(name: str, text: str) -> None:
    """Whatever the grammar's language, the reason is data, and its words are the interface's."""
    labeler = Labeler(Grammar.load(name))
    assert labeler.feed(u(0.0, 1.0, text)) == []
    (command,) = labeler.flush()
    assert command.kind == "REJECT" and command.reason_code == "position_first"
    assert command.reason == render("position_first") == "say sitting or standing first"


def test_korean_commands() -> None:
    labeler = Labeler(Grammar.load("ko"))
    assert labeler.feed(u(0.0, 1.0, "일어서 오른쪽 가리켜"))[0].label == "STAND_POINTING_RIGHT"
    assert labeler.feed(u(2.0, 3.0, "봐 전방")) == []
    assert labeler.flush()[0].label == "STAND_LOOKING_FORWARD"
    assert labeler.feed(u(4.0, 4.5, "변경"))[0].kind == "CHANGE"
    assert labeler.feed(u(5.0, 5.5, "정지"))[0].kind == "STOP"


def test_default_window_and_validation(es: Grammar) -> None:
    assert Labeler(es).join_window == JOIN_WINDOW_SECONDS  # one value for every front end
    with pytest.raises(ValueError):
        Labeler(es, join_window=-1)


def test_speech_in_progress_holds_a_waiting_fragment(labeler: Labeler) -> None:
    """The rest of a command may be spoken within the window while its result comes only
    after it (Vosk's endpointer): flush waits for that result, the word times decide."""
    assert labeler.feed(u(0.0, 1.0, "de pie girado")) == []
    labeler.speech_started(1.45)  # the next speech began inside the window (gap 0.3 s)
    assert labeler.flush(1.6) == [] and labeler.flush(3.0) == []  # window passed: still held
    out = labeler.feed(u(1.3, 2.0, "a la derecha"))
    assert out == [Command("LABEL", 0.0, 2.0, "de pie girado a la derecha",
                           label="STAND_TURNED_RIGHT")]


def test_speech_after_the_window_is_not_joined_even_when_held(labeler: Labeler) -> None:
    labeler.feed(u(0.0, 1.0, "de pie girado"))
    labeler.speech_started(1.4)  # began before the window closed, but the words say 0.9 s gap
    assert labeler.flush(2.0) == []
    out = labeler.feed(u(1.9, 2.5, "cambio"))
    assert [c.kind for c in out] == ["REJECT", "CHANGE"]


def test_an_empty_result_releases_the_hold(labeler: Labeler) -> None:
    labeler.feed(u(0.0, 1.0, "girado a la derecha"))
    labeler.speech_started(1.2)
    assert labeler.flush(2.0) == []
    assert labeler.feed(u(1.2, 1.9, "")) == []  # noise: nothing was said
    assert [c.kind for c in labeler.flush(2.0)] == ["REJECT"]  # no position known yet
    labeler.speech_started(3.0)
    assert labeler.flush(float("inf")) == []  # nothing waits; the end gives out everything


# -- early commit ------------------------------------------------------------------------


def h(t: float, text: str, since: float) -> Hypothesis:
    return Hypothesis(t, text, since)


def test_a_stable_complete_partial_is_given_out_early_and_confirmed(labeler: Labeler) -> None:
    labeler.speech_started(1.2)
    (early,) = labeler.hypothesis(h(2.9, "de pie girado a la derecha", 2.7))
    assert early == Command("LABEL", 1.2, 2.7, "de pie girado a la derecha",
                            label="STAND_TURNED_RIGHT")
    assert labeler.last_position is None and labeler.pending == ()  # nothing changed
    assert labeler.hypothesis(h(3.0, "de pie girado a la derecha", 2.7)) == []  # once
    final = labeler.feed(u(1.0, 2.5, "de pie girado a la derecha"))
    assert final[0].start == 1.0 and final[0].end == 2.5  # the final's own times
    (done,) = labeler.take_reconciled()
    assert done.agreed and done.early == early and done.final == final[0]
    assert labeler.take_reconciled() == []


def test_what_more_words_could_change_is_not_given_out_early(labeler: Labeler) -> None:
    labeler.speech_started(1.0)
    for text in ("girado a la derecha", "de pie girado", "de pie", "hola", "para la"):
        assert labeler.hypothesis(h(3.0, text, 2.8)) == [], text
    assert labeler.feed(u(1.0, 2.5, "girado a la derecha")) == []
    assert labeler.take_reconciled() == []


def test_a_final_that_differs_corrects_the_early_command(labeler: Labeler) -> None:
    labeler.speech_started(1.0)
    (early,) = labeler.hypothesis(h(2.9, "sentado mirando a la izquierda", 2.7))
    out = labeler.feed(u(0.9, 3.4, "sentado mirando a la izquierda derecha"))
    assert [c.kind for c in out] == ["REJECT"]
    (done,) = labeler.take_reconciled()
    assert not done.agreed and done.early == early and done.final == out[0]


def test_an_empty_or_waiting_final_withdraws_or_defers(labeler: Labeler) -> None:
    labeler.speech_started(1.0)
    labeler.hypothesis(h(2.0, "cambio", 1.8))
    assert labeler.feed(u(1.0, 1.0, "")) == []  # noise after all
    (done,) = labeler.take_reconciled()
    assert done.final is None and not done.agreed
    # A final that waits for more words: reconciled when the command is given out.
    labeler.speech_started(5.0)
    labeler.hypothesis(h(6.9, "de pie girado a la derecha", 6.7))
    assert labeler.feed(u(5.0, 6.0, "de pie girado")) == []
    assert labeler.take_reconciled() == []
    assert labeler.flush(6.6)[0].kind == "REJECT"
    (done,) = labeler.take_reconciled()
    assert done.final is not None and done.final.kind == "REJECT" and not done.agreed


def test_a_partial_completing_a_waiting_fragment_is_given_out_early(labeler: Labeler) -> None:
    assert labeler.feed(u(0.0, 1.0, "de pie girado")) == []
    labeler.speech_started(1.5)
    (early,) = labeler.hypothesis(h(2.2, "a la derecha", 2.0))
    assert (early.kind, early.label, early.start) == ("LABEL", "STAND_TURNED_RIGHT", 0.0)
    assert labeler.pending == (u(0.0, 1.0, "de pie girado"),)  # still waiting for the final
    out = labeler.feed(u(1.2, 1.9, "a la derecha"))
    assert out == [Command("LABEL", 0.0, 1.9, "de pie girado a la derecha",
                           label="STAND_TURNED_RIGHT")]
    assert [d.agreed for d in labeler.take_reconciled()] == [True]
