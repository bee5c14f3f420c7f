"""The typed session records: round trips, the documented schema, robust reading."""

from __future__ import annotations

import dataclasses
import json
import typing
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from poseapp import records

DOC = Path(__file__).resolve().parents[2] / "docs" / "records.md"


def _value(hint: typing.Any) -> st.SearchStrategy:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, __import__("types").UnionType):
        return st.one_of(*[_value(a) for a in typing.get_args(hint)])
    if hint is type(None):
        return st.none()
    if hint is float:
        return st.floats(allow_nan=False, allow_infinity=False, width=32)
    if hint is int:
        return st.integers(-1000, 1000)
    if hint is str:
        return st.text(max_size=12)
    if hint is bool:
        return st.booleans()
    if origin is tuple:
        return st.lists(_value(typing.get_args(hint)[0]), max_size=3).map(tuple)
    if origin is dict:
        args = typing.get_args(hint)
        item = _value(args[1]) if args[1] is not typing.Any else st.integers()
        return st.dictionaries(st.text(max_size=5), item, max_size=3)
    raise AssertionError(hint)


def _record(cls: type[records.Record]) -> st.SearchStrategy:
    hints = typing.get_type_hints(cls)
    return st.builds(cls, **{f.name: _value(hints[f.name]) for f in dataclasses.fields(cls)})


@pytest.mark.parametrize("kind", sorted(records.RECORD_TYPES))
@given(data=st.data())
def test_every_kind_round_trips_through_json_text(kind, data):
    rec = data.draw(_record(records.RECORD_TYPES[kind]))
    line = rec.dumps()
    back = records.from_json(json.loads(line))
    assert back == rec
    assert json.loads(line)["event"] == kind and json.loads(line)["v"] == records.SCHEMA_VERSION


def test_the_schema_document_names_every_kind_and_the_version():
    doc = DOC.read_text(encoding="utf-8")
    assert f"(version {records.SCHEMA_VERSION})" in doc
    for kind, cls in records.RECORD_TYPES.items():
        assert f"`{kind}`" in doc, kind
        for f in dataclasses.fields(cls):
            if f.name != "t":
                assert f"`{f.name}`" in doc, (kind, f.name)


def test_reading_skips_and_counts_what_it_cannot_use():
    pose = records.Pose(t=1.0, user=2, label="SIT_TURNED_LEFT", confidence=0.9).dumps()
    lines = [
        pose,
        "",
        "[1, 2]",  # JSON, not an object
        '"text"',
        "{\"event\": \"from_the_future\", \"v\": 7}",
        '{"no": "event"}',
        '{"event": "pose", "user": "two", "label": null}',  # known kind, wrong field
        '{"event": "pose"}',  # missing required field
        "[" * 5000,  # deep nesting
        "not json",
        pose.encode("utf-8"),
        '{"event": "warning", "message": "caf\u00e9'.encode()[:-1],  # torn multi-byte char
    ]
    got = records.read_records(lines)
    assert got.records == [records.from_json(json.loads(pose))] * 2
    assert got.unknown == {"from_the_future": 1}
    assert [n for n, _ in got.malformed] == [3, 4, 6, 7, 8, 9, 10, 12]
    assert got.skipped == 9


def test_a_log_file_torn_inside_a_character_reads_up_to_the_tear(tmp_path):
    path = tmp_path / "events.jsonl"
    good = records.Warning(t=2.0, message="señal").dumps() + "\n"
    path.write_bytes((good * 3).encode("utf-8") + good.encode("utf-8")[:30])
    got = records.read_records_file(path)
    assert len(got.records) == 3 and len(got.malformed) == 1


def test_old_logs_without_a_version_still_read():
    rec = records.from_json({"event": "command", "t": 1.0, "kind": "LABEL", "start": 0.5,
                             "end": 1.0, "text": "de pie", "label": "STAND_TURNED_LEFT"})
    assert isinstance(rec, records.Command) and rec.command().label == "STAND_TURNED_LEFT"


def test_from_json_refuses_a_record_of_another_kind():
    with pytest.raises(records.RecordError):
        records.Pose.from_json(records.Lost(user=1).to_json())


def test_a_huge_line_is_skipped_without_reading_it_whole(tmp_path, monkeypatch):
    monkeypatch.setattr(records, "MAX_LINE_BYTES", 1000)
    path = tmp_path / "events.jsonl"
    good = records.Transition(t=1.0).dumps() + "\n"
    path.write_text(good + '{"event": "warning", "message": "' + "x" * 5000 + '"}\n' + good)
    got = records.read_records_file(path)
    assert len(got.records) == 2 and [n for n, _ in got.malformed] == [2]
