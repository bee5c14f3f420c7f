"""Timed transcripts: parsing, errors with line numbers, replay as recognizer events."""

from __future__ import annotations

import pytest
from builders import ManualTime

from poseapp.events import SpeechStart, Utterance
from poseapp.speech.transcript import (
    TranscriptError,
    TranscriptSource,
    format_transcript,
    parse_transcript,
    read_transcript,
    write_transcript,
)

SAMPLE = (
    "# session 1\n"
    "\n"
    "1.20\t2.35\tde pie girado a la derecha\n"
    "  # indented comment\n"
    "4.0 4.5 cambio\n"
    "6\t6.4\tpara\n"
)


def test_parses_tabs_spaces_comments_and_blank_lines(tmp_path):
    path = tmp_path / "t.tsv"
    path.write_text("\ufeff" + SAMPLE, encoding="utf-8")  # a BOM is allowed
    assert read_transcript(path) == [
        Utterance(1.2, 2.35, "de pie girado a la derecha"),
        Utterance(4.0, 4.5, "cambio"),
        Utterance(6.0, 6.4, "para"),
    ]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("1.0\t2.0\tok\nabc\t3\tx\n", "t.tsv:2: start 'abc' is not a number"),
        ("1.0\t2.0\n", "t.tsv:1: expected START<TAB>END<TAB>TEXT"),
        ("# c\n3.0\t2.0\tx\n", "t.tsv:2: end 2 is before start 3"),
        ("1.0\t2.0\ta\n1.5\t2.5\tb\n", "t.tsv:2: starts at 1.5, before the previous"),
        ("-1\t2\tx\n", "t.tsv:1: start '-1' must be a finite time"),
        ("1\tnan\tx\n", "t.tsv:1: end 'nan' must be a finite time"),
    ],
)
def test_errors_name_the_line(tmp_path, text, message):
    path = tmp_path / "t.tsv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(TranscriptError) as error:
        read_transcript(path)
    assert message in str(error.value)
    assert "\n" not in str(error.value)


def test_missing_and_binary_files_give_one_line(tmp_path):
    with pytest.raises(TranscriptError, match="no such file"):
        read_transcript(tmp_path / "absent.tsv")
    binary = tmp_path / "b.tsv"
    binary.write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(TranscriptError, match="not UTF-8"):
        read_transcript(binary)


def test_write_round_trips(tmp_path):
    utterances = parse_transcript(SAMPLE)
    path = tmp_path / "out.tsv"
    write_transcript(path, utterances)
    assert read_transcript(path) == utterances
    assert format_transcript([Utterance(0.5, 1.25, "x  y")]) == "0.500\t1.250\tx  y\n"


def test_source_emits_recognizer_events_in_time_order():
    source = TranscriptSource(parse_transcript(SAMPLE))
    assert source.poll(1.0) == []
    assert source.poll(1.2) == [SpeechStart(1.2)]
    assert source.poll(3.0) == [Utterance(1.2, 2.35, "de pie girado a la derecha")]
    rest = source.poll(100.0)
    assert rest == [
        SpeechStart(4.0),
        Utterance(4.0, 4.5, "cambio"),
        SpeechStart(6.0),
        Utterance(6.0, 6.4, "para"),
    ]
    assert source.done and source.poll(200.0) == []
    assert source.end_time == 6.4


def test_zero_length_utterance_keeps_start_before_end():
    events = list(TranscriptSource([Utterance(1.0, 1.0, "para")]))
    assert events == [SpeechStart(1.0), Utterance(1.0, 1.0, "para")]


def test_realtime_iteration_sleeps_to_the_clock(monkeypatch):
    """Each event comes at its time from the start of iteration; without realtime, no
    waiting. On a manual clock (builders.ManualTime): exact, at any load."""
    import poseapp.speech.transcript as transcript_module

    clock = ManualTime()
    monkeypatch.setattr(transcript_module, "time", clock)
    source = TranscriptSource([Utterance(0.1, 0.3, "cambio")], realtime=True)
    started = clock.now
    stamps = [(round(clock.now - started, 9), event) for event in source]
    assert stamps == [(0.1, SpeechStart(0.1)), (0.3, Utterance(0.1, 0.3, "cambio"))]
    clock.sleeps.clear()
    fast = TranscriptSource([Utterance(5.0, 9.0, "x")])
    assert len(list(fast)) == 2
    assert clock.sleeps == []
