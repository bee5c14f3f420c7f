"""Live skeleton streams end to end: real processes, real pipes, real loopback sockets."""

from __future__ import annotations

import json
import os
import queue
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from builders import PEOPLE

from poseapp.formats.jsonl import frame_line, write_frames
from poseapp.sim.simulator import BodySimulator
from poseapp.skeleton import FrameBatch

POSES = ("STAND_POINTING_LEFT", "SIT_TURNED_RIGHT")
RATE = 30.0

#: A stand-in tracker: writes a frame file to stdout at its recording's pace, line by line,
#: from when the app has taken the header line (it reads it once started: on a loaded
#: machine starting Python and numpy can take seconds, and a tracker already running would
#: have filled the pipe meanwhile, its backlog arriving at once: all stamped alike).
TRACKER = """
import array, fcntl, sys, termios, time
lines = open(sys.argv[1], "rb").readlines()
out = sys.stdout.buffer
out.write(lines[0]); out.flush()
pending, deadline = array.array("i", [0]), time.monotonic() + 120
while time.monotonic() < deadline:  # bytes still in the pipe (FIONREAD): 0 once read
    fcntl.ioctl(out.fileno(), termios.FIONREAD, pending)
    if pending[0] == 0:
        break
    time.sleep(0.01)
start = time.monotonic()
for i, line in enumerate(lines[1:]):
    delay = start + i / float(sys.argv[2]) - time.monotonic()
    if delay > 0:
        time.sleep(delay)
    out.write(line); out.flush()
"""


def poseapp(*args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "poseapp", *args], stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, **kwargs,
    )


def records(text: str) -> list[dict]:
    return [json.loads(line) for line in text.splitlines() if line.strip()]


@pytest.fixture(scope="module")
def model_file(tmp_path_factory, pose_model) -> Path:
    path = tmp_path_factory.mktemp("model") / "model.json"
    pose_model.save(path)
    return path


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    """2 s of one pose and 2.5 s of another (with the transition), one simulated person."""
    sim = BodySimulator(PEOPLE[0], 8, RATE, user=1, pose=POSES[0])
    first = sim.run(int(2.0 * RATE))
    sim.set_pose(POSES[1])
    batch = FrameBatch.concat([first, sim.run(int(2.5 * RATE))])
    path = tmp_path_factory.mktemp("frames") / "tracker.jsonl"
    write_frames(path, batch)
    return path


def test_a_tracker_piped_into_recognize(model_file, recording):
    """`tracker | poseapp recognize --frames - --headless`: two real processes, one pipe."""
    tracker = subprocess.Popen(
        [sys.executable, "-c", TRACKER, str(recording), str(RATE)], stdout=subprocess.PIPE
    )
    app = poseapp("recognize", "--frames", "-", "--headless", "--no-voice",
                  "--model", str(model_file), stdin=tracker.stdout)
    tracker.stdout.close()  # the app holds the pipe now
    out, err = app.communicate(timeout=60)
    assert tracker.wait(timeout=10) == 0
    assert app.returncode == 0, err.decode()
    got = records(out.decode())
    poses = [r for r in got if r["event"] == "pose"]
    assert [r["label"] for r in poses] == list(POSES)
    # stamped on arrival on the session clock: the second pose came after the first (2.9 s
    # at the recording's pace; less if the app fell behind and read a backlog at once)
    assert 0.2 < poses[1]["t"] - poses[0]["t"] < 4.5
    summary = got[-1]
    assert summary["event"] == "summary" and summary["frames"] == 135
    assert summary["source"] == {"received": 135, "malformed": 0, "oversized": 0, "dropped": 0}
    assert b"Traceback" not in err


def test_ctrl_c_on_a_listening_udp_source_exits_cleanly(model_file, recording):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    app = poseapp("recognize", "--frames", f"udp://127.0.0.1:{port}", "--headless",
                  "--no-voice", "--model", str(model_file))
    lines = recording.read_bytes().splitlines(keepends=True)[1:]
    notice = app.stderr.readline().decode()  # it says so once it listens
    assert notice.strip() == f"poseapp: listening on udp://127.0.0.1:{port} (Ctrl+C to stop)"
    printed: queue.Queue[bytes] = queue.Queue()
    reader = threading.Thread(target=lambda: [printed.put(x) for x in app.stdout], daemon=True)
    reader.start()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as out:
        for i, line in enumerate(lines):
            if i == 30:
                out.sendto(b"garbage, not a frame", ("127.0.0.1", port))
            out.sendto(line, ("127.0.0.1", port))
            time.sleep(1 / RATE)
    # Wait until the app has worked through the stream (a condition, not a pause): the
    # second pose is announced from the last second of frames, after the garbage.
    poses = 0
    while poses < 2:
        try:
            poses += b'"event": "pose"' in printed.get(timeout=60)  # a hang guard only
        except queue.Empty:
            pytest.fail("the second pose was never announced")
    app.send_signal(signal.SIGINT)  # while it waits on a silent socket
    assert app.wait(timeout=30) == 130
    reader.join(timeout=30)
    stderr = app.stderr.read()
    assert b"Traceback" not in stderr
    summary = json.loads(list(printed.queue)[-1])
    assert summary["event"] == "summary" and summary["interrupted"] is True
    assert summary["source"]["malformed"] == 1 and summary["frames"] >= 60
    assert summary["pose_events"] >= 1


def test_frames_info_on_a_pipe_counts_what_came(tmp_path, recording):
    lines = recording.read_bytes().splitlines(keepends=True)
    feed = lines[0] + b"".join(lines[1:31]) + b"{broken\n" + frame_line(
        BodySimulator(PEOPLE[1], 1, RATE, user=2).step())
    app = subprocess.run([sys.executable, "-m", "poseapp", "frames", "info", "-", "--json"],
                         input=feed, capture_output=True, timeout=60)
    assert app.returncode == 0, app.stderr.decode()
    summary = json.loads(app.stdout)
    assert summary["kind"] == "stdin" and summary["frames"] == 31
    assert sorted(summary["users"]) == ["1", "2"]
    assert summary["source"]["malformed"] == 1 and summary["skipped_lines"][0][0] == 32


def test_frames_convert_then_every_command_reads_the_archive(tmp_path, recording, model_file):
    for name in ("rec.parquet", "rec.npz"):
        out = tmp_path / name
        done = subprocess.run(
            [sys.executable, "-m", "poseapp", "frames", "convert", str(recording), "-o",
             str(out)], capture_output=True, timeout=60,
        )
        assert done.returncode == 0, done.stderr.decode()
        info = subprocess.run([sys.executable, "-m", "poseapp", "frames", "info", str(out),
                               "--json"], capture_output=True, timeout=60)
        assert json.loads(info.stdout)["frames"] == 135
        assert json.loads(info.stdout)["kind"] == name.split(".")[1]
        app = subprocess.run(
            [sys.executable, "-m", "poseapp", "recognize", "--frames", str(out), "--headless",
             "--no-voice", "--model", str(model_file)], capture_output=True, timeout=60,
        )
        assert app.returncode == 0, app.stderr.decode()
        poses = [r["label"] for r in records(app.stdout.decode()) if r["event"] == "pose"]
        assert poses == list(POSES)
    back = tmp_path / "back.jsonl"
    done = subprocess.run([sys.executable, "-m", "poseapp", "frames", "convert",
                           str(tmp_path / "rec.parquet"), "-o", str(back)], capture_output=True)
    assert done.returncode == 0
    # JSON Lines -> Parquet -> JSON Lines gives the same frame lines
    assert back.read_bytes().splitlines()[1:] == recording.read_bytes().splitlines()[1:]
    again = subprocess.run([sys.executable, "-m", "poseapp", "frames", "convert", str(recording),
                            "-o", str(tmp_path / "rec.npz")], capture_output=True)
    assert again.returncode == 2 and b"--force" in again.stderr


def test_no_traceback_for_a_busy_port(model_file):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        done = subprocess.run(
            [sys.executable, "-m", "poseapp", "recognize", "--frames", f"osc://127.0.0.1:{port}",
             "--headless", "--no-voice", "--model", str(model_file)],
            capture_output=True, timeout=60, env={**os.environ},
        )
    assert done.returncode == 2
    assert done.stderr.decode().strip().startswith("poseapp: cannot listen on osc://")
    assert len(done.stderr.decode().strip().splitlines()) == 1
