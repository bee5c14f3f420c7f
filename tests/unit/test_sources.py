"""Frame sources: the --frames syntax, files of every format, and real loopback sockets."""

from __future__ import annotations

import gzip
import os
import socket
import threading
import time

import numpy as np
import pytest
from builders import PEOPLE
from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
from pythonosc.osc_message_builder import OscMessageBuilder
from pythonosc.udp_client import SimpleUDPClient

from poseapp.clock import SessionClock
from poseapp.errors import DeviceUnavailable, PoseappError
from poseapp.formats.columnar import write_archive
from poseapp.formats.jsonl import FrameFileError, frame_line, header_dict, read_batch, write_frames
from poseapp.sim.simulator import BodySimulator
from poseapp.skeleton import FrameBatch
from poseapp.sources import SourceError, SourceSpec, open_source, parse_spec
from poseapp.sources.files import read_frames
from poseapp.sources.lines import StdinSource, UdpSource
from poseapp.sources.osc import FRAME_ADDRESS, OscSource, frame_args


def frames(n: int = 60, user: int = 1, pose: str = "STAND_POINTING_LEFT") -> FrameBatch:
    return BodySimulator(PEOPLE[0], 4, 30.0, user=user, pose=pose).run(n)


def header_line() -> bytes:
    import json

    return (json.dumps(header_dict()) + "\n").encode()


def collect(source, count: int, timeout: float = 30.0) -> list:
    """Drain a live source until ``count`` frames came or ``timeout`` passed (a hang guard:
    the frames come in milliseconds when the machine is idle, later when it is loaded)."""
    got: list = []
    deadline = time.monotonic() + timeout
    while len(got) < count and time.monotonic() < deadline:
        got += source.due()
        time.sleep(0.01)
    return got


def wait_for(condition, timeout: float = 30.0) -> bool:
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.01)
    return condition()


# -- the --frames syntax -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("spec", "expected"),
    [
        ("-", SourceSpec("stdin")),
        ("udp://127.0.0.1:9000", SourceSpec("udp", host="127.0.0.1", port=9000)),
        ("udp://:9000", SourceSpec("udp", host="127.0.0.1", port=9000)),
        ("osc://9001", SourceSpec("osc", host="127.0.0.1", port=9001)),
        ("osc://0.0.0.0:9001", SourceSpec("osc", host="0.0.0.0", port=9001)),
        ("udp://[::1]:9002", SourceSpec("udp", host="::1", port=9002)),
        ("camera:2", SourceSpec("camera", index=2)),
        ("camera", SourceSpec("camera", index=0)),
        ("video:clips/a b.mp4", SourceSpec("video", path="clips/a b.mp4")),
        ("sim", SourceSpec("sim", index=0)),
        ("sim:7", SourceSpec("sim", index=7)),
        ("recordings/x.jsonl.gz", SourceSpec("file", path="recordings/x.jsonl.gz")),
    ],
)
def test_spec_syntax(spec, expected):
    assert parse_spec(spec) == expected


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ("udp://127.0.0.1", "port number"),
        ("udp://host:99999", "port number"),
        ("tcp://127.0.0.1:9000", "unknown scheme"),
        ("camera:front", "camera number"),
        ("", "empty"),
    ],
)
def test_bad_specs_say_why_in_one_line(spec, words):
    with pytest.raises(SourceError, match=words) as info:
        parse_spec(spec)
    assert "\n" not in str(info.value)


def test_missing_file_and_missing_video_are_one_line_errors(tmp_path):
    with pytest.raises(FrameFileError, match="nope.jsonl: no such file"):
        open_source(str(tmp_path / "nope.jsonl"))
    with pytest.raises(PoseappError, match=r"video|camera"):
        open_source(f"video:{tmp_path / 'nope.mp4'}")


def test_a_busy_port_is_a_device_error(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        with pytest.raises(DeviceUnavailable, match=f"cannot listen on udp://127.0.0.1:{port}"):
            open_source(f"udp://127.0.0.1:{port}")


# -- files ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["f.jsonl", "f.jsonl.gz", "f.parquet", "f.npz"])
def test_every_file_format_reads_the_same_frames(tmp_path, name):
    batch = FrameBatch.concat([frames(40, user=1), frames(40, user=2, pose="SIT_LOOKING_RIGHT")])
    batch.labels[:10] = "STAND_POINTING_LEFT"
    reference = tmp_path / "ref.jsonl"
    write_frames(reference, batch)
    expected, _ = read_batch(reference)
    path = tmp_path / name
    if name.startswith("f.jsonl"):
        write_frames(path, expected)
    else:
        write_archive(path, expected, meta={"rate": 30})
    source = open_source(str(path))
    assert not source.live and source.header["format"] == "poseapp-frames"
    got, skipped = source.read_all()
    assert skipped == [] and source.stats.received == len(expected)
    np.testing.assert_array_equal(got.t, expected.t)
    np.testing.assert_array_equal(got.user, expected.user)
    np.testing.assert_allclose(got.pos, expected.pos, atol=2e-7)
    np.testing.assert_allclose(got.orient, expected.orient, atol=2e-7)
    np.testing.assert_allclose(got.conf, expected.conf, atol=2e-7)
    assert list(got.labels) == list(expected.labels)
    # the frames iterate one by one as well
    assert sum(1 for _ in open_source(str(path))) == len(expected)


def test_a_columnar_archive_skips_and_counts_bad_rows(tmp_path):
    batch = frames(20)
    batch.conf[3, 0] = 1.5
    batch.pos[7, 2, 1] = np.nan
    write_archive(tmp_path / "bad.npz", batch)
    got, skipped = read_frames(tmp_path / "bad.npz")
    assert len(got) == 18
    assert skipped == [(4, "'conf' has values outside [0, 1]"),
                       (8, "'pos' has NaN or infinite values")]


def test_a_damaged_archive_is_refused_in_one_line(tmp_path):
    write_archive(tmp_path / "a.parquet", frames(20))
    data = (tmp_path / "a.parquet").read_bytes()
    (tmp_path / "cut.parquet").write_bytes(data[: len(data) // 2])
    with pytest.raises(FrameFileError, match="not a readable Parquet file") as info:
        open_source(str(tmp_path / "cut.parquet"))
    assert "\n" not in str(info.value)
    (tmp_path / "x.npz").write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(FrameFileError, match="not a readable .npz"):
        open_source(str(tmp_path / "x.npz"))


# -- stdin (a real pipe) ---------------------------------------------------------------------


def test_stdin_frames_are_stamped_on_arrival_and_garbage_is_counted():
    read_end, write_end = os.pipe()
    reader, writer = os.fdopen(read_end, "rb"), os.fdopen(write_end, "wb")
    batch = frames(5)
    # A session clock 100 s old: arrival times are nowhere near the file's t (0-0.13 s).
    clock = SessionClock(origin=time.monotonic() - 100.0)
    writer.write(header_line())
    writer.flush()
    source = StdinSource(reader, clock=clock).start()
    windows = []  # (session time before the line was written, after it was received)
    lines = 0
    for i in range(5):
        if i == 2:
            writer.write(b"not json\n" + b'{"t": 1, "user": 1, "pos": [1, 2]}\n')
            lines += 2
        before = clock.now()
        if i == 3:
            writer.write(b"x" * 70000 + b"\n")  # an oversized line
            lines += 1
        writer.write(frame_line(batch.frame(i)))
        writer.flush()
        lines += 1
        # received counts a line after its frame was stamped: wait for it (a condition, not
        # a pause), so each stamp lies between the two readings whatever the machine's load
        assert wait_for(lambda n=lines: source.stats.received == n)
        windows.append((before, clock.now()))
    writer.close()
    got = list(source)  # ends at end of file (taken only now: the stamps are not when taken)
    assert len(got) == 5
    for frame, (before, after) in zip(got, windows, strict=True):
        assert before <= frame.t <= after  # the arrival time, not the file's t
    np.testing.assert_allclose(got[4].pos, batch.pos[4], atol=1e-4)
    assert source.stats.malformed == 2 and source.stats.oversized == 1
    assert source.stats.received == 8
    assert [n for n, _ in source.skipped] == [4, 5, 7]  # line numbers of the stream


def test_stdin_without_a_header_is_refused():
    read_end, write_end = os.pipe()
    with os.fdopen(write_end, "wb") as writer:
        writer.write(frame_line(frames(1).frame(0)))
    with os.fdopen(read_end, "rb") as reader, pytest.raises(FrameFileError, match="header"):
        StdinSource(reader)


# -- UDP -------------------------------------------------------------------------------------


def test_udp_frames_garbage_and_oversized_datagrams():
    clock = SessionClock()
    source = UdpSource("127.0.0.1", 0, clock=clock, max_datagram=8192).start()
    batch = frames(6)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as out:
        out.sendto(header_line(), source.address)
        for i in range(3):
            out.sendto(frame_line(batch.frame(i)), source.address)
        out.sendto(b"\x00\xff garbage", source.address)
        out.sendto(b'{"t": 0, "user": -1}', source.address)
        out.sendto(b"{" + b" " * 9000 + b"}", source.address)  # over the 8192-byte limit
        before = clock.now()
        for i in range(3, 6):
            out.sendto(frame_line(batch.frame(i)), source.address)
        got = collect(source, 6)
    after = clock.now()
    try:
        assert len(got) == 6
        assert source.header["format"] == "poseapp-frames"
        assert before <= got[-1].t <= after
        np.testing.assert_allclose(got[5].pos, batch.pos[5], atol=1e-4)
        assert wait_for(lambda: source.stats.received == 9)
        assert (source.stats.malformed, source.stats.oversized) == (2, 1)
    finally:
        source.close()
    assert source.done


def test_udp_default_limit_is_64_kib_and_a_full_size_datagram_passes():
    source = UdpSource("127.0.0.1", 0).start()
    try:
        assert source.max_datagram == 65536
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as out:
            # the largest IPv4 datagram (65,507 bytes) is under the limit: malformed, not oversized
            out.sendto(b"[" + b"0," * 32752 + b"0]", source.address)
        assert wait_for(lambda: source.stats.received == 1)
        assert (source.stats.malformed, source.stats.oversized) == (1, 0)
    finally:
        source.close()


def test_a_slow_consumer_loses_the_oldest_frames_not_the_newest():
    source = UdpSource("127.0.0.1", 0, clock=SessionClock())
    source._queue.maxsize = 4  # a tiny queue
    source.start()
    batch = frames(10)
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as out:
            for i in range(10):
                out.sendto(frame_line(batch.frame(i)), source.address)
        # received counts a datagram before its frame is queued (and the oldest dropped):
        # wait until the last one is in the queue, not only counted
        assert wait_for(lambda: source.stats.dropped + source._queue.qsize() == 10)
        got = source.due()
        assert source.stats.received == 10
        assert source.stats.dropped == 6 and len(got) == 4
        np.testing.assert_allclose(got[-1].pos, batch.pos[9], atol=1e-4)
    finally:
        source.close()


# -- OSC (python-osc sends real packets) -----------------------------------------------------


def test_osc_messages_bundles_and_bad_packets():
    source = OscSource("127.0.0.1", 0, clock=SessionClock()).start()
    host, port = source.address
    client = SimpleUDPClient(host, port)
    batch = frames(4)
    try:
        client.send_message(FRAME_ADDRESS, frame_args(batch.frame(0)))  # 121 values
        client.send_message(FRAME_ADDRESS, frame_args(batch.frame(1), orientations=False))  # 61
        bundle = OscBundleBuilder(IMMEDIATELY)
        for i in (2, 3):
            msg = OscMessageBuilder(FRAME_ADDRESS)
            for value in frame_args(batch.frame(i)):
                msg.add_arg(value)
            bundle.add_content(msg.build())
        client.send(bundle.build())
        client.send_message("/other/address", [1, 2.0])
        client.send_message(FRAME_ADDRESS, [1, 0.5, 0.5])  # too few values
        client.send_message(FRAME_ADDRESS, ["me", *frame_args(batch.frame(0))[1:]])
        client._sock.sendto(b"\x01\x02 not osc", (host, port))
        got = collect(source, 4)
        assert wait_for(lambda: source.stats.received == 7)  # packets
    finally:
        source.close()
    assert len(got) == 4
    assert [f.user for f in got] == [1, 1, 1, 1]
    np.testing.assert_allclose(got[0].pos, batch.pos[0], atol=1e-6)
    np.testing.assert_allclose(got[0].orient, batch.orient[0], atol=1e-6)
    assert got[1].orient is None  # positions and confidences only
    np.testing.assert_allclose(got[3].conf, batch.conf[3], atol=1e-6)
    assert source.stats.malformed == 4 and source.stats.oversized == 0
    reasons = " | ".join(reason for _, reason in source.skipped)
    assert "/other/address" in reasons and "values after the user" in reasons
    assert "user" in reasons and "not an OSC packet" in reasons


def test_closing_a_listening_source_stops_its_thread_at_once():
    source = OscSource("127.0.0.1", 0).start()
    consumer = threading.Thread(target=lambda: list(source))
    consumer.start()
    source.close()
    # Nothing is ever sent: without the wake-up on close() the receiver (and so the
    # consumer) would wait forever; 30 s is only a hang guard.
    consumer.join(timeout=30.0)
    source._thread.join(timeout=30.0)
    assert not consumer.is_alive()
    assert not source._thread.is_alive()


def test_gzip_stdin_is_not_special():
    # a pipe carries plain lines; compressed bytes are refused at the header, in one line
    read_end, write_end = os.pipe()
    with os.fdopen(write_end, "wb") as writer:
        writer.write(gzip.compress(header_line()))
    with os.fdopen(read_end, "rb") as reader, pytest.raises(FrameFileError) as info:
        StdinSource(reader)
    assert "\n" not in str(info.value)


def test_archives_refuse_bad_labels_and_normalise_quaternions(tmp_path):
    batch = frames(12)
    batch.labels[:] = "STAND_POINTING_LEFT"
    batch.labels[5] = "bad\x1b[31mlabel"  # a terminal escape: refused by the label alphabet
    batch.orient[2] *= 2.0  # unnormalised, as a foreign writer might leave them
    for name in ("a.parquet", "a.npz"):
        write_archive(tmp_path / name, batch)
        got, skipped = read_frames(tmp_path / name)
        assert len(got) == 11 and [row for row, _ in skipped] == [6]
        np.testing.assert_allclose(np.linalg.norm(got.orient, axis=2), 1.0, atol=1e-6)
        assert set(got.labels) == {"STAND_POINTING_LEFT"}
        streamed = FrameBatch.concat(list(open_source(str(tmp_path / name)).batches()))
        assert len(streamed) == 11
