"""A session killed politely (SIGTERM, or SIGHUP when its terminal closes) ends as Ctrl+C
does: what it recorded stays on disk, the summary is written and the user is told how to go
on. Real processes and real signals; the TUI in a real terminal (tmux)."""

from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from tmuxkit import EXITED, Tmux

POSEAPP = [sys.executable, "-m", "poseapp"]


def start(args: list[str], cwd: Path) -> subprocess.Popen[str]:
    return subprocess.Popen([*POSEAPP, *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True)


def wait_for_file_lines(path: Path, lines: int, timeout: float = 90.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and path.read_text(encoding="utf-8").count("\n") >= lines:
            return
        time.sleep(0.1)
    raise AssertionError(f"{path} never reached {lines} lines")


@pytest.mark.parametrize("signame", ["SIGTERM", "SIGHUP"])
def test_headless_teach_killed_keeps_its_recording(tmp_path, signame):
    transcript = tmp_path / "said.tsv"
    transcript.write_text("1.0\t1.8\tde pie girado a la izquierda\n", encoding="utf-8")
    out = tmp_path / "session"
    proc = start(["teach", "--headless", "--frames", "sim", "--transcript", str(transcript),
                  "-o", str(out)], tmp_path)
    wait_for_file_lines(out / "frames.jsonl", 40)
    proc.send_signal(getattr(signal, signame))
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    assert f"the session is kept in {out}" in stderr and f"poseapp train {out}" in stderr
    kinds = [json.loads(line)["event"] for line in stdout.splitlines()]
    assert kinds[0] == "session" and kinds[-1] == "abandoned"
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    frames = (out / "frames.jsonl").read_text(encoding="utf-8").splitlines()
    assert summary and len(frames) >= 40
    assert all(json.loads(line) for line in frames)  # every line whole, none cut


def test_headless_recognize_killed_prints_its_summary(tmp_path, pose_model):
    model_path = tmp_path / "model.json"
    pose_model.save(model_path)
    proc = start(["recognize", "--headless", "--no-voice", "--model", str(model_path),
                  "--frames", "sim"], tmp_path)
    assert proc.stdout is not None
    first = proc.stdout.readline()  # the session has started
    assert first, proc.stderr.read() if proc.stderr else ""
    time.sleep(1.0)
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    summary = json.loads(stdout.splitlines()[-1])
    assert summary["event"] == "summary" and summary["interrupted"] is True
    assert summary["frames"] > 0


def test_tui_teach_killed_restores_the_terminal_and_says_how_to_go_on(tmp_path):
    out = tmp_path / "session"
    command = (f"{shlex.quote(sys.executable)} -m poseapp teach -o {shlex.quote(str(out))}; "
               f"echo {EXITED}$?; sleep 60")
    term = Tmux(command, str(tmp_path))
    try:
        wait_for_file_lines(out / "frames.jsonl", 40)
        term.wait_for("f1 help", timeout=60)  # and the screen is up (its handlers installed)
        # The pane runs the shell; its child is poseapp.
        children = subprocess.run(["pgrep", "-P", str(term.pane_pid())], capture_output=True,
                                  text=True, check=True).stdout.split()
        os.kill(int(children[0]), signal.SIGTERM)
        screen = term.wait_for(EXITED, timeout=60, joined=True)
        assert f"{EXITED}1" in screen, screen
        assert "Traceback" not in screen
        assert f"poseapp teach --resume {out}" in screen.replace("\n", "")
        assert (out / "summary.json").exists()
        assert len((out / "frames.jsonl").read_text(encoding="utf-8").splitlines()) >= 40
    finally:
        term.close()


def test_tui_recognize_sends_pose_events_out_too(tmp_path, pose_model):
    """`poseapp recognize --events-out udp://...` in a terminal: the screen says where the
    events go and a real loopback socket receives the pose records the screen shows."""
    import socket

    model_path = tmp_path / "model.json"
    pose_model.save(model_path)
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    receiver.settimeout(90.0)  # a hang guard: a loaded machine starts the TUI in seconds
    port = receiver.getsockname()[1]
    command = (f"{shlex.quote(sys.executable)} -m poseapp recognize --no-voice "
               f"--model {shlex.quote(str(model_path))} --events-out udp://127.0.0.1:{port}; "
               f"echo {EXITED}$?; sleep 60")
    term = Tmux(command, str(tmp_path), size=(120, 40))
    try:
        record = json.loads(receiver.recv(65536))
        assert record["event"] == "pose" and record["label"] in pose_model.classes_
        # The event is sent from the session thread; the screen may not have been drawn
        # yet: wait for the line (a condition), 30 s as a hang guard.
        term.wait_for(f"pose events also go to udp://127.0.0.1:{port}", joined=True)
        term.keys("C-q")
        screen = term.wait_for(EXITED, timeout=60, joined=True)
        assert f"{EXITED}0" in screen and "Traceback" not in screen, screen
    finally:
        receiver.close()
        term.close()
