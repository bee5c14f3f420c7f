"""Teaching from the microphone on a real sound server, frames piped in live, one clock.

`poseapp teach --headless --mic --frames -` reads skeleton frames from its stdin (stamped on
arrival with the session clock) and speech from the default source of the PulseAudio
server, the monitor of the null sink. Once it says `listening`, the test plays the Korean
session's WAV into the sink with paplay and sends the script's frames at 30 frames/s in
step with it. Every command must be recognized, and each segment must open within 0.3 s of
the true end of its utterance + settle, measured on the test's own clock: the frames the
session wrote carry its session time, the test knows when it sent them and when it started
the WAV.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from audio_server import PLAY_LEAD
from conftest import require, require_program

from poseapp.formats.jsonl import FrameReader, frame_line, header_dict
from poseapp.session import store

DATA = Path(__file__).resolve().parents[1] / "data"
SETTLE = 0.5
RATE = 30.0
COMMANDS = [
    ("LABEL", "STAND_TURNED_LEFT"),
    ("CHANGE", None),
    ("LABEL", "STAND_TURNED_FORWARD"),
    ("CHANGE", None),
    ("LABEL", "STAND_TURNED_RIGHT"),
    ("STOP", None),
]


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    require_program("espeak-ng")
    work = tmp_path_factory.mktemp("mic")
    done = subprocess.run(
        [sys.executable, "-m", "poseapp", "script", "render", str(DATA / "ko-teach.script"),
         "-o", str(work), "--audio", "--word-by-word"],
        capture_output=True, text=True, timeout=300,
    )
    assert done.returncode == 0, done.stderr
    return work


class FrameSender(threading.Thread):
    """Writes the header, then the first frame again and again until ``go`` (waiting for the
    microphone), then the recording's frames at their own pace from ``go``'s time on.
    ``sent``: (time.monotonic() when written, index in the recording)."""

    def __init__(self, stream, frames: list) -> None:
        super().__init__(daemon=True)
        self.stream, self.frames = stream, frames
        self.go = threading.Event()
        self.start_at = 0.0
        self.sent: list[tuple[float, int]] = []
        self.stop = threading.Event()

    def write(self, frame, index: int) -> None:
        self.stream.write(frame_line(frame))
        self.stream.flush()
        self.sent.append((time.monotonic(), index))

    def run(self) -> None:
        try:
            self.stream.write((json.dumps(header_dict()) + "\n").encode())
            next_at = time.monotonic()
            while not self.go.is_set() and not self.stop.is_set():
                self.write(self.frames[0], 0)
                next_at += 1 / RATE
                time.sleep(max(0.0, next_at - time.monotonic()))
            first = self.frames[0].t
            for index, frame in enumerate(self.frames):
                due = self.start_at + (frame.t - first)
                time.sleep(max(0.0, due - time.monotonic()))
                if self.stop.is_set():
                    break
                self.write(frame, index)
        except (BrokenPipeError, ValueError, OSError):
            pass  # the session ended (STOP) and closed its end of the pipe


#: Load average per core above which live audio is not reliable here: PulseAudio (not
#: real-time scheduled) and PortAudio then lose audio (seen at 5 per core: a command
#: misheard), which says nothing about poseapp. Passed at 3-4 per core (paplay with 1 s
#: queued, tests/audio_server.py).
MAX_LOAD_PER_CORE = 4.0


def quiet_enough(patience: float = 120.0) -> bool:
    """True once the 1-minute load per core is under MAX_LOAD_PER_CORE: a passing peak (a
    test before this one) is waited out (a condition), for up to ``patience`` seconds."""
    deadline = time.monotonic() + patience
    while os.getloadavg()[0] / (os.cpu_count() or 1) >= MAX_LOAD_PER_CORE:
        if time.monotonic() > deadline:
            return False
        time.sleep(5.0)
    return True


def test_teaching_from_the_microphone_labels_frames_on_one_clock(
        audio_server, rendered, korean_model, tmp_path):
    require(quiet_enough(), "machine too loaded for live audio timing "
            f"(load {os.getloadavg()[0] / (os.cpu_count() or 1):.1f} per core for 2 minutes)")
    frames = list(FrameReader(rendered / "frames.jsonl"))
    truth = [line.split("\t") for line in (rendered / "transcript.tsv").read_text().splitlines()]
    truth_ends = [float(end) for _, end, _ in truth]
    session_dir = tmp_path / "session"
    child = subprocess.Popen(
        [sys.executable, "-m", "poseapp", "teach", "--headless", "--mic", "--frames", "-",
         "--grammar", "ko", "--asr-model", korean_model, "--settle", str(SETTLE),
         "-o", str(session_dir)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        env=audio_server.env,
    )
    sender = FrameSender(child.stdin, frames)
    sender.start()
    out: list[dict] = []
    player = None
    try:
        deadline = time.monotonic() + 120
        for line in child.stdout:
            record = json.loads(line)
            out.append(record)
            if record["event"] == "listening" and player is None:
                launched = time.monotonic()
                player = audio_server.play(rendered / "audio.wav")
                sender.start_at = launched + PLAY_LEAD  # the WAV's start, in the sink
                sender.go.set()
            assert time.monotonic() < deadline, "the session did not end"
        child.wait(60)
    finally:
        sender.stop.set()
        if child.poll() is None:
            child.kill()
        if player is not None:
            player.wait(30)
    stderr = child.stderr.read().decode()
    assert child.returncode == 0, stderr
    assert player is not None, "no listening record"
    kinds = [r["event"] for r in out]
    assert kinds.index("listening") < kinds.index("utterance")
    assert [(r["kind"], r.get("label")) for r in out if r["event"] == "command"] == COMMANDS

    # The session's clock -> the test's: the session stamps each frame when it reads it, so
    # (test time sent) - (session time stamped) <= the clocks' offset for every frame, equal
    # for a frame read at once. The largest is the offset (frames the live source dropped
    # when the session was busy, or read late in a burst, only give smaller values).
    written = np.array([f.t for f in FrameReader(session_dir / store.FRAMES)])
    sent_at = np.array([when for when, _ in sender.sent[: len(written)]])
    offset = float(np.max(sent_at - written))
    opens = [r for r in out if r["event"] == "segment_open"]
    labels = [c for c in out if c["event"] == "command" and c["kind"] == "LABEL"]
    assert len(opens) == len(labels) == 3
    label_ends = [truth_ends[i] for i, (kind, _) in enumerate(COMMANDS) if kind == "LABEL"]
    errors = {  # when the segment opened, on the WAV's clock, - (true end + settle)
        record["label"]: round(record["t"] + offset - sender.start_at - (end + SETTLE), 3)
        for record, end in zip(opens, label_ends, strict=True)
    }
    heard = [r for r in out if r["event"] == "utterance"]
    assert all(abs(e) <= 0.3 for e in errors.values()), (errors, [r["end"] for r in heard])
    assert (session_dir / store.MODEL).is_file()
