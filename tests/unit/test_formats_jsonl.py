"""Native frame files: round trips, byte identity, malformed lines, headers, gzip truncation."""

from __future__ import annotations

import gzip
import json
import os
import signal
import subprocess
import sys
import textwrap
import tracemalloc
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from poseapp.formats.jsonl import (
    CONF_DECIMALS,
    POS_DECIMALS,
    QUAT_DECIMALS,
    T_DECIMALS,
    FrameFileError,
    FrameReader,
    FrameWriter,
    header_dict,
    read_batch,
    write_frames,
)
from poseapp.skeleton import JOINTS, N_JOINTS, Frame, FrameBatch


def make_batch(n: int, seed: int = 0, users: int = 1, labels: bool = True) -> FrameBatch:
    """Random but valid frames: increasing time per user, unit quaternions, conf in [0, 1]."""
    rng = np.random.default_rng(seed)
    quats = rng.normal(size=(n, N_JOINTS, 4))
    quats /= np.linalg.norm(quats, axis=2, keepdims=True)
    conf = rng.uniform(size=(n, N_JOINTS))
    conf[:, 0] = 1.0
    names = np.empty(n, dtype=object)
    if labels:
        names[:] = [None if i % 7 == 0 else f"STAND_TURNED_{'LEFT' if i % 2 else 'RIGHT'}"
                    for i in range(n)]
    return FrameBatch(
        t=np.arange(n) / 30.0 + 0.0123456,
        user=(np.arange(n) % users + 1).astype(np.int64),
        pos=rng.normal(scale=1.5, size=(n, N_JOINTS, 3)),
        orient=quats,
        conf=conf,
        labels=names,
    )


def assert_close_to_rounding(read: FrameBatch, written: FrameBatch) -> None:
    """Equal within the writer's rounding (half a unit of the last kept decimal)."""
    assert len(read) == len(written)
    for name, decimals in (("t", T_DECIMALS), ("pos", POS_DECIMALS), ("orient", QUAT_DECIMALS),
                           ("conf", CONF_DECIMALS)):
        tol = 0.5 * 10.0 ** -decimals + 1e-12
        np.testing.assert_allclose(getattr(read, name), getattr(written, name), rtol=0, atol=tol,
                                   err_msg=name)
    np.testing.assert_array_equal(read.user, written.user)
    assert list(read.labels) == list(written.labels)


def frame_obj(t: float = 0.0, user: int = 1, label: str | None = None) -> dict:
    obj = {
        "t": t,
        "user": user,
        "pos": [[0.1 * i, 1.0, 2.0] for i in range(N_JOINTS)],
        "orient": [[0.0, 0.0, 0.0, 1.0] for _ in range(N_JOINTS)],
        "conf": [1.0] * N_JOINTS,
    }
    if label is not None:
        obj["label"] = label
    return obj


def header_line(**changes) -> str:
    header = header_dict()
    header.update(changes)
    return json.dumps(header)


@pytest.mark.parametrize("suffix", [".jsonl", ".jsonl.gz"])
def test_round_trip_within_rounding_and_byte_identical(tmp_path: Path, suffix: str) -> None:
    batch = make_batch(300, users=2)
    first = tmp_path / f"a{suffix}"
    assert write_frames(first, batch) == 300
    read, skipped = read_batch(first)
    assert skipped == []
    assert_close_to_rounding(read, batch)
    second = tmp_path / f"b{suffix}"
    write_frames(second, read)
    assert first.read_bytes() == second.read_bytes()
    # Same bytes again when written frame by frame (flush per frame) rather than as a batch.
    third = tmp_path / f"c{suffix}"
    with FrameWriter(third) as writer:
        for frame in FrameReader(first):
            writer.write(frame)
    if suffix == ".jsonl":
        assert third.read_bytes() == first.read_bytes()
    else:
        assert gzip.decompress(third.read_bytes()) == gzip.decompress(first.read_bytes())


def test_gzip_is_smaller_and_detected_by_content_not_name(tmp_path: Path) -> None:
    batch = make_batch(100)
    plain, packed = tmp_path / "f.jsonl", tmp_path / "f.jsonl.gz"
    write_frames(plain, batch)
    write_frames(packed, batch)
    assert packed.read_bytes()[:2] == b"\x1f\x8b"
    assert packed.stat().st_size < plain.stat().st_size / 2
    assert gzip.decompress(packed.read_bytes()) == plain.read_bytes()
    misnamed = tmp_path / "really_gzip.jsonl"
    misnamed.write_bytes(packed.read_bytes())
    read, skipped = read_batch(misnamed)
    assert skipped == [] and len(read) == 100


def test_lines_are_compact_and_rounded(tmp_path: Path) -> None:
    batch = make_batch(3)
    batch.pos[0, 0] = [0.123456789, -0.00001, 2.0]
    path = tmp_path / "f.jsonl"
    write_frames(path, batch)
    lines = path.read_text().splitlines()
    assert json.loads(lines[0]) == header_dict()
    assert " " not in lines[1]
    obj = json.loads(lines[1])
    assert list(obj) == ["t", "user", "pos", "orient", "conf"]  # frame 0 has no label
    assert obj["pos"][0] == [0.1235, 0.0, 2.0]  # -0.0 written as 0.0
    assert lines[1].startswith('{"t":0.0123,"user":1,"pos":[[0.1235,0.0,2.0],')
    assert json.loads(lines[2])["label"] == "STAND_TURNED_LEFT"


def test_header_extras_are_kept(tmp_path: Path) -> None:
    path = tmp_path / "f.jsonl"
    write_frames(path, make_batch(2), meta={"source": "test", "format": "ignored"})
    reader = FrameReader(path)
    assert reader.header["source"] == "test"
    assert reader.header["format"] == "poseapp-frames"


# Each malformed line, the reason text expected for it.
BAD_LINES: list[tuple[str, str]] = [
    ('{"t": 1.0, "user": 1, "pos": [', "invalid JSON"),
    ("[1, 2, 3]", "not a JSON object"),
    (json.dumps({k: v for k, v in frame_obj(2.0).items() if k != "conf"}), "missing field 'conf'"),
    (json.dumps({**frame_obj(2.0), "pos": frame_obj()["pos"][:14]}), "has 14 joints"),
    (json.dumps({**frame_obj(2.0), "orient": [[0, 0, 1]] * N_JOINTS}), "'orient' has shape"),
    (json.dumps({**frame_obj(2.0), "pos": [[0, 0, 1]] * 14 + [[0, 1]]}), "'pos' is not a 15x3"),
    (json.dumps(frame_obj(2.0)).replace("[0.0, 1.0, 2.0]", "[NaN, 1.0, 2.0]"), "NaN"),
    (json.dumps(frame_obj(2.0)).replace("[0.0, 0.0, 0.0, 1.0]", "[0.0, 0.0, 0.0, Infinity]", 1),
     "NaN or infinite"),
    (json.dumps({**frame_obj(2.0), "orient": [[0, 0, 0, 0]] + [[0, 0, 0, 1]] * 14}),
     "quaternion of zero norm"),
    (json.dumps({**frame_obj(2.0), "conf": [1.5] + [1.0] * 14}), "outside [0, 1]"),
    (json.dumps({**frame_obj(2.0), "conf": [-0.1] + [1.0] * 14}), "outside [0, 1]"),
    (json.dumps({**frame_obj(2.0), "pos": [["a", 0, 1]] + [[0, 0, 1]] * 14}), "non-numeric"),
    (json.dumps({**frame_obj(2.0), "pos": [["1.0", 0, 1]] + [[0, 0, 1]] * 14}), "non-numeric"),
    (json.dumps({**frame_obj(2.0), "conf": [True] + [1.0] * 14}), "non-numeric"),
    (json.dumps({**frame_obj(2.0), "conf": None}), "'conf' is not a list"),
    (json.dumps({**frame_obj(), "t": "2.0"}), "'t' is not a finite number"),
    (json.dumps({**frame_obj(2.0), "user": 1.5}), "'user' is not a non-negative integer"),
    (json.dumps({**frame_obj(2.0), "user": True}), "'user' is not a non-negative integer"),
    (json.dumps({**frame_obj(2.0), "label": 3}), "'label' is not a string"),
    ("", "empty line"),
    (json.dumps(frame_obj(0.5)), "time goes backwards for user 1"),
]


@pytest.mark.parametrize("chunk_lines", [1, 4, 512])
def test_malformed_lines_are_skipped_with_line_numbers(tmp_path: Path, chunk_lines: int) -> None:
    good_times = []
    lines = [header_line()]
    expected: list[tuple[int, str]] = []
    t = 1.0
    for bad, reason in BAD_LINES:
        lines.append(json.dumps(frame_obj(t, label="SIT_TURNED_LEFT")))
        good_times.append(t)
        t += 0.1
        lines.append(bad)
        expected.append((len(lines), reason))
    # Backwards in time for user 2 is fine: each user has their own clock.
    lines.append(json.dumps(frame_obj(0.1, user=2)))
    good_times.append(0.1)
    lines.append(json.dumps(frame_obj(t)))
    good_times.append(t)
    for suffix in (".jsonl", ".jsonl.gz"):
        path = tmp_path / f"bad{suffix}"
        data = ("\n".join(lines) + "\n").encode()
        path.write_bytes(gzip.compress(data) if suffix.endswith(".gz") else data)
        reader = FrameReader(path, chunk_lines=chunk_lines)
        frames = list(reader)
        assert [f.t for f in frames] == good_times
        assert [line for line, _ in reader.skipped] == [line for line, _ in expected]
        for (line, reason), (_, wanted) in zip(reader.skipped, expected, strict=True):
            assert wanted in reason, (line, reason, wanted)
        assert frames[0].label == "SIT_TURNED_LEFT" and frames[-1].label is None
        # Iterating again gives the same result (skipped is reset, not appended).
        assert len(list(reader)) == len(good_times)
        assert len(reader.skipped) == len(expected)
        batch, skipped = read_batch(path)
        assert skipped == reader.skipped and list(batch.t) == good_times


def test_incomplete_last_line_is_reported(tmp_path: Path) -> None:
    path = tmp_path / "cut.jsonl"
    write_frames(path, make_batch(5))
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - 40])  # cut inside the last frame line
    batch, skipped = read_batch(path)
    assert len(batch) == 4
    assert skipped == [(6, "incomplete last line (file cut off while writing?)")]


def test_quaternions_far_from_unit_are_normalised(tmp_path: Path) -> None:
    obj = frame_obj(0.0)
    obj["orient"][2] = [0.0, 0.0, 0.0, 2.0]
    path = tmp_path / "q.jsonl"
    path.write_text(header_line() + "\n" + json.dumps(obj) + "\n")
    batch, skipped = read_batch(path)
    assert skipped == []
    np.testing.assert_allclose(batch.orient[0, 2], [0, 0, 0, 1])


@pytest.mark.parametrize(
    ("first_line", "message"),
    [
        (None, "empty file"),
        (json.dumps(frame_obj()), 'no "format": "poseapp-frames"'),
        ("hello world", "not JSON"),
        (header_line(format="other-frames"), 'no "format"'),
        (header_line(version=2), "version 2 is newer"),
        (header_line(version=0), "unsupported file format version 0"),
        (header_line(version="1"), "no integer version"),
        (header_line(joints=list(JOINTS[:14])), "do not match"),
        (header_line(joints=list(reversed(JOINTS))), "do not match"),
        (header_line(units="mm"), "units 'mm'"),
    ],
)
def test_bad_header_refuses_the_file(tmp_path: Path, first_line: str | None, message: str) -> None:
    path = tmp_path / "f.jsonl"
    body = "" if first_line is None else first_line + "\n" + json.dumps(frame_obj()) + "\n"
    path.write_text(body)
    with pytest.raises(FrameFileError) as info:
        FrameReader(path)
    assert message in str(info.value)
    assert str(path) in str(info.value)


def test_unreadable_files_raise_frame_file_error(tmp_path: Path) -> None:
    with pytest.raises(FrameFileError, match="no such file"):
        FrameReader(tmp_path / "missing.jsonl")
    with pytest.raises(FrameFileError, match="is a directory"):
        FrameReader(tmp_path)
    garbage = tmp_path / "garbage.jsonl"
    garbage.write_bytes(b"\x1f\x8b" + os.urandom(64))
    with pytest.raises(FrameFileError):
        FrameReader(garbage)
    binary = tmp_path / "binary.jsonl"
    binary.write_bytes(b"\xff\xfe\x00garbage\n")
    with pytest.raises(FrameFileError, match="not JSON"):
        FrameReader(binary)


def test_gzip_cut_inside_the_header_is_refused(tmp_path: Path) -> None:
    whole = tmp_path / "whole.jsonl.gz"
    write_frames(whole, make_batch(3))
    cut = tmp_path / "cut.jsonl.gz"
    cut.write_bytes(whole.read_bytes()[:30])
    with pytest.raises(FrameFileError, match="cut.jsonl.gz"):
        FrameReader(cut)


def complete_lines_in_prefix(data: bytes) -> int:
    """Frame lines (after the header) fully present in what can be decompressed of ``data``."""
    text = zlib.decompressobj(wbits=31).decompress(data)
    return text.count(b"\n") - 1


@pytest.mark.parametrize("cut", [3, 9, 100, 3000, 20000])
def test_truncated_gzip_yields_complete_lines_then_notice(tmp_path: Path, cut: int) -> None:
    whole = tmp_path / "whole.jsonl.gz"
    with FrameWriter(whole) as writer:
        for frame in make_batch(200):
            writer.write(frame)  # sync flush per frame, like a live recording
    data = whole.read_bytes()
    truncated = tmp_path / "cut.jsonl.gz"
    truncated.write_bytes(data[: len(data) - cut])
    expected = complete_lines_in_prefix(data[: len(data) - cut])
    assert 0 < expected <= 200
    if cut >= 100:
        assert expected < 200
    reader = FrameReader(truncated)
    frames = list(reader)
    assert len(frames) == expected
    assert reader.skipped[-1][0] == expected + 2
    assert "truncated" in reader.skipped[-1][1]
    reference, _ = read_batch(whole)
    np.testing.assert_array_equal(FrameBatch.from_frames(frames).pos, reference.pos[:expected])


@pytest.mark.parametrize("suffix", [".jsonl", ".jsonl.gz"])
def test_killed_writer_leaves_every_written_frame_readable(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"killed{suffix}"
    script = textwrap.dedent(
        f"""
        import os, signal, sys
        import numpy as np
        from poseapp.formats.jsonl import FrameWriter
        from poseapp.skeleton import Frame
        writer = FrameWriter({str(path)!r})
        for i in range(123):
            writer.write(Frame(t=i / 30, user=1, pos=np.full((15, 3), i / 1000),
                               orient=np.tile([0.0, 0.0, 0.0, 1.0], (15, 1)),
                               conf=np.ones(15), label="STAND_LOOKING_FORWARD"))
        os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=60)
    assert result.returncode == -signal.SIGKILL, result.stderr.decode()
    reader = FrameReader(path)
    frames = list(reader)
    assert len(frames) == 123
    assert frames[-1].pos[0, 0] == pytest.approx(0.122)
    if suffix == ".jsonl":
        assert reader.skipped == []
    else:
        assert len(reader.skipped) == 1 and "truncated" in reader.skipped[0][1]


def peak_memory_of_reading(path: Path) -> tuple[int, int]:
    tracemalloc.start()
    count = 0
    for _frame in FrameReader(path, chunk_lines=32):
        count += 1
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return count, peak


def test_reader_streams_without_loading_the_file(tmp_path: Path) -> None:
    small, big = tmp_path / "small.jsonl.gz", tmp_path / "big.jsonl.gz"
    write_frames(small, make_batch(300, labels=False))
    write_frames(big, make_batch(1800, labels=False))
    count_small, peak_small = peak_memory_of_reading(small)
    count_big, peak_big = peak_memory_of_reading(big)
    assert (count_small, count_big) == (300, 1800)
    # Six times the frames, about the same memory: bounded by the chunk, not the file.
    assert peak_big < 1.5 * peak_small, (peak_small, peak_big)
    unpacked = len(gzip.decompress(big.read_bytes()))
    assert peak_big < unpacked / 3, (peak_big, unpacked)


def test_writer_refuses_frames_the_reader_would_skip(tmp_path: Path) -> None:
    path = tmp_path / "w.jsonl"
    good = make_batch(2)
    with FrameWriter(path) as writer:
        writer.write(good.frame(1))
        bad = good.frame(0)
        with pytest.raises(ValueError, match="backwards"):
            writer.write(bad)
        nan = good.frame(1)
        nan.pos = nan.pos.copy()
        nan.pos[3, 1] = np.nan
        with pytest.raises(ValueError, match="NaN"):
            writer.write(nan)
        with pytest.raises(ValueError, match="shape"):
            writer.write(Frame(t=5.0, user=1, pos=np.zeros((14, 3)), orient=good.orient[0],
                               conf=good.conf[0]))
        zero = good.frame(1)
        zero.orient = np.zeros((N_JOINTS, 4))
        with pytest.raises(ValueError, match="zero norm"):
            writer.write(zero)
        high = good.frame(1)
        high.conf = np.full(N_JOINTS, 1.2)
        with pytest.raises(ValueError, match=r"\[0, 1\]"):
            writer.write(high)
        assert writer.count == 1
    batch, skipped = read_batch(path)
    assert len(batch) == 1 and skipped == []


def test_empty_file_with_header_only(tmp_path: Path) -> None:
    path = tmp_path / "empty.jsonl.gz"
    assert write_frames(path, FrameBatch.empty()) == 0
    batch, skipped = read_batch(path)
    assert len(batch) == 0 and skipped == []


frame_strategy = st.builds(
    lambda pos, quat, conf, label: (pos, quat, conf, label),
    st.lists(st.floats(-20, 20, allow_nan=False), min_size=45, max_size=45),
    st.lists(st.floats(-1, 1, allow_nan=False), min_size=60, max_size=60),
    st.lists(st.floats(0, 1), min_size=15, max_size=15),
    st.one_of(st.none(), st.from_regex(r"[A-Z0-9_]{1,12}", fullmatch=True)),
)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    frames=st.lists(frame_strategy, min_size=1, max_size=8),
    steps=st.lists(st.floats(0, 5, allow_nan=False), min_size=8, max_size=8),
    gz=st.booleans(),
)
def test_round_trip_property(tmp_path: Path, frames, steps, gz: bool) -> None:
    n = len(frames)
    quats = np.array([f[1] for f in frames]).reshape(n, N_JOINTS, 4)
    quats[np.linalg.norm(quats, axis=2) < 0.1] = [0.0, 0.0, 0.0, 1.0]
    quats /= np.linalg.norm(quats, axis=2, keepdims=True)
    labels = np.empty(n, dtype=object)
    labels[:] = [f[3] for f in frames]
    batch = FrameBatch(
        t=np.cumsum(steps[:n]) - 3.0,
        user=np.ones(n, dtype=np.int64),
        pos=np.array([f[0] for f in frames]).reshape(n, N_JOINTS, 3),
        orient=quats,
        conf=np.array([f[2] for f in frames]).reshape(n, N_JOINTS),
        labels=labels,
    )
    path = tmp_path / ("p.jsonl.gz" if gz else "p.jsonl")
    write_frames(path, batch)
    read, skipped = read_batch(path)
    assert skipped == []
    assert_close_to_rounding(read, batch)
    again = tmp_path / ("q.jsonl.gz" if gz else "q.jsonl")
    write_frames(again, read)
    assert again.read_bytes() == path.read_bytes()


def _with(**changes) -> bytes:
    obj = frame_obj(1.0)
    obj.update(changes)
    return json.dumps(obj).encode()


@pytest.mark.parametrize(
    ("line", "reason"),
    [
        (b'{"t": 1' + b"0" * 309 + b', "user": 1, "pos": [], "orient": [], "conf": []}',
         "'t' is beyond"),
        (_with(user=2**63), "'user' is not a non-negative integer"),
        (_with(user=1e30), "'user' is not a non-negative integer"),
        (b"[" * 1000 + b"]" * 1000, "not a JSON object"),
        (b"[" * 100_000 + b"]" * 100_000, "longer than"),
        (b"[" * 30_000, "invalid JSON"),
        (b'{"t": ' + b"[" * 1000 + b"]" * 1000 + b"}", "missing field"),
        (b'{"t": 1, "user": 1, "pos": ' + b"[" * 1000 + b"]" * 1000 + b', "orient": [], "conf": []}',
         "'pos'"),
        (_with(t=float("nan")), "'t' is not a finite number"),
        (_with(t=1e300), "'t' is beyond"),
        (_with(pos=[[1e308, 0, 0]] * N_JOINTS), "'pos' has a coordinate beyond"),
        (_with(pos=[[10**400, 0, 0]] * N_JOINTS), "non-numeric"),
        (_with(conf=[5.0] * N_JOINTS), "'conf' has values outside [0, 1]"),
        (_with(conf=[-3] * N_JOINTS), "'conf' has values outside [0, 1]"),
        (_with(orient=[[0, 0, 0, 0]] * N_JOINTS), "quaternion of zero norm"),
        (_with(orient=[[1e308, 0, 0, 0]] * N_JOINTS), "norm above"),
        (_with(orient=[[1e300, 1e300, 0, 0]] * N_JOINTS), "norm above"),
        (_with(label="A\x1b]0;pwned\x07"), "outside A-Z"),
        (_with(label="A\nB"), "outside A-Z"),
        (_with(label=""), "label is empty"),
        (_with(label="X" * 65), "longer than 64"),
    ],
)
def test_bad_values_skip_the_line_with_a_reason(tmp_path: Path, line: bytes, reason: str) -> None:
    path = tmp_path / "f.jsonl"
    good = json.dumps(frame_obj(0.0, label="stand ")).encode()
    path.write_bytes(header_line().encode() + b"\n" + good + b"\n" + line + b"\n" + good + b"\n")
    reader = FrameReader(path)
    frames = list(reader)
    assert len(frames) == 2 and frames[0].label == "STAND"  # labels are normalised
    assert [n for n, _ in reader.skipped] == [3]
    assert reason in reader.skipped[0][1]
    assert "\x1b" not in reader.skipped[0][1] and "\n" not in reader.skipped[0][1]


def test_deeply_nested_or_huge_header_is_refused_in_one_line(tmp_path: Path) -> None:
    path = tmp_path / "f.jsonl"
    for first in (b"[" * 1000 + b"]" * 1000, b'{"format": ' + b"[" * 100_000, b" " * 100_000 + b"{}"):
        path.write_bytes(first + b"\n")
        with pytest.raises(FrameFileError) as info:
            FrameReader(path)
        assert "\n" not in str(info.value)


def test_a_huge_compressed_line_is_skipped_in_bounded_memory(tmp_path: Path) -> None:
    path = tmp_path / "bomb.jsonl.gz"
    good = json.dumps(frame_obj(0.0)).encode() + b"\n"
    with gzip.open(path, "wb") as stream:
        stream.write(header_line().encode() + b"\n" + good)
        chunk = b" " * (1 << 20)
        for _ in range(48):  # one 48 MB line (the file itself is ~50 KB)
            stream.write(chunk)
        stream.write(b"\n" + good)
    assert path.stat().st_size < 1 << 20
    tracemalloc.start()
    try:
        reader = FrameReader(path)
        frames = list(reader)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(frames) == 2
    assert [n for n, _ in reader.skipped] == [3] and "longer than" in reader.skipped[0][1]
    assert peak < 8 << 20, peak


def test_writer_refuses_what_the_reader_would_skip(tmp_path: Path) -> None:
    batch = make_batch(3)
    batch.labels[1] = "bad label"
    with pytest.raises(ValueError, match="outside A-Z"):
        write_frames(tmp_path / "x.jsonl", batch)
    batch = make_batch(3)
    batch.pos[1, 0, 0] = 1e9
    with pytest.raises(ValueError, match="beyond"):
        write_frames(tmp_path / "x.jsonl", batch)


def test_a_gigantic_line_stops_the_reading_with_a_notice(tmp_path: Path) -> None:
    from poseapp.formats.jsonl import MAX_SKIP_BYTES

    path = tmp_path / "huge.jsonl.gz"
    good = json.dumps(frame_obj(0.0)).encode() + b"\n"
    with gzip.open(path, "wb", compresslevel=1) as stream:
        stream.write(header_line().encode() + b"\n" + good)
        for _ in range((MAX_SKIP_BYTES >> 20) + 4):
            stream.write(b" " * (1 << 20))
        stream.write(b"\n" + good)
    reader = FrameReader(path)
    assert len(list(reader)) == 1
    assert reader.skipped[-1][0] == 3 and "the rest was not read" in reader.skipped[-1][1]
