"""Sessions against bad options, bad folders, full disks, Ctrl+C and damaged folders: one
line each, and the folder stays trainable."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from poseapp.cli import main
from poseapp.formats.jsonl import write_frames
from poseapp.session import store
from poseapp.session.script import iter_script_frames, load_script
from poseapp.speech.transcript import write_transcript

DATA = Path(__file__).resolve().parents[1] / "data"


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> tuple[Path, Path]:
    """es-quick.script as a frame file and a transcript."""
    work = tmp_path_factory.mktemp("rec")
    script = load_script(DATA / "es-quick.script")
    write_frames(work / "frames.jsonl", list(iter_script_frames(script)))
    write_transcript(work / "said.tsv", script.transcript())
    return work / "frames.jsonl", work / "said.tsv"


def poseapp(*args: str, pre: str = "", timeout: float = 120, **kw) -> subprocess.CompletedProcess:
    command = f"{pre}exec {sys.executable} -m poseapp " + " ".join(f"'{a}'" for a in args)
    return subprocess.run(["bash", "-c", command], capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL, **kw)


def one_line_error(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("poseapp: "), proc.stderr
    assert "Traceback" not in proc.stderr
    return lines[0]


def test_a_bad_settle_is_refused_before_anything_is_read(tmp_path, capsys):
    code = main(["teach", "--headless", "--settle", "-1", "--frames", "missing.jsonl",
                 "--transcript", "missing.tsv", "-o", str(tmp_path / "s")])
    err = capsys.readouterr().err
    assert code == 2 and "--settle" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("command", ["teach", "demo"])
def test_an_impossible_output_folder_is_one_line(tmp_path, recording, command):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    frames, said = recording
    extra = ["--frames", str(frames), "--transcript", str(said)] if command == "teach" else []
    proc = poseapp(command, "--headless", *extra, "-o", str(blocker / "sub"))
    line = one_line_error(proc)
    assert str(blocker) in line


def test_an_impossible_output_folder_is_one_line_before_the_tui_starts(tmp_path, recording):
    from poseapp.cli import _frontends, build_parser
    from poseapp.errors import OutputError

    blocker = tmp_path / "a_file"
    blocker.write_text("")
    frames, said = recording
    args = build_parser().parse_args(["teach", "--frames", str(frames), "--transcript",
                                      str(said), "-o", str(blocker / "sub")])
    with pytest.raises(OutputError) as caught:
        _frontends.teach_tui(args)  # the TUI branch of run_front_end, before any screen
    assert "\n" not in str(caught.value) and str(blocker) in str(caught.value)


def test_a_full_disk_stops_teach_with_one_line_and_the_folder_still_trains(tmp_path, recording):
    frames, said = recording
    out = tmp_path / "s"
    # ulimit -f counts 1024-byte blocks: frames.jsonl hits the limit during the third pose
    limit = int(frames.stat().st_size * 0.8 / 1024)
    proc = poseapp("teach", "--headless", "--frames", str(frames), "--transcript", str(said),
                   "-o", str(out), pre=f"ulimit -f {limit}; ")
    line = one_line_error(proc)
    assert "File too large" in line and f"poseapp train {out}" in line
    trained = poseapp("train", str(out), "-o", str(tmp_path / "m.json"))
    assert trained.returncode == 0, trained.stderr


def test_ctrl_c_finalises_the_folder_and_says_how_to_train_it(tmp_path, recording):
    frames, said = recording
    out = tmp_path / "s"
    proc = subprocess.Popen(
        [sys.executable, "-m", "poseapp", "teach", "--headless", "--realtime", "--frames",
         str(frames), "--transcript", str(said), "-o", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # wait for the first segment: frames on disk
        line = proc.stdout.readline()
        if '"segment_open"' in line:
            break
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == [
        f"poseapp: interrupted: the session is kept in {out}; train it with: poseapp train {out}"]
    summary = json.loads((out / store.SUMMARY).read_text())
    assert summary["finished"] is False and summary["frames_recorded"] > 0
    assert (out / store.EVENTS).read_text().rstrip().endswith('"reason": "interrupted"}')
    trained = poseapp("train", str(out), "-o", str(tmp_path / "m.json"))
    assert trained.returncode in (0, 2), trained.stderr  # one pose so far: a clear refusal
    assert "Traceback" not in trained.stderr


@pytest.mark.parametrize("step", ["_quick", "_validated"])  # the tree, its cross-validation
def test_ctrl_c_during_the_final_training_keeps_a_trainable_folder(tmp_path, recording,
                                                                   capsys, monkeypatch, step):
    from poseapp.learning.model import PoseModel

    def interrupted(self, *args, **kwargs):  # the user presses Ctrl+C while the tree grows
        raise KeyboardInterrupt

    monkeypatch.setattr(PoseModel, step, interrupted)
    frames, said = recording
    out = tmp_path / "s"
    code = main(["teach", "--headless", "--frames", str(frames), "--transcript", str(said),
                 "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 130 and f"poseapp train {out}" in err
    assert json.loads((out / store.SUMMARY).read_text())["finished"] is False
    monkeypatch.undo()
    assert main(["train", str(out), "-o", str(tmp_path / "m.json")]) == 0


def test_train_survives_a_damaged_session_folder(tmp_path, recording, capsys):
    frames, said = recording
    out = tmp_path / "s"
    assert main(["teach", "--headless", "--frames", str(frames), "--transcript", str(said),
                 "-o", str(out)]) == 0
    events = out / store.EVENTS
    with open(events, "ab") as log:
        log.write(b"[1, 2, 3]\n\"just a string\"\n{\"event\": \"from_the_future\"}\n")
        log.write('{"event": "warning", "message": "se\u00f1al'.encode()[:-2])  # torn char
    capsys.readouterr()
    assert main(["train", str(out), "-o", str(tmp_path / "m.json")]) == 0
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / store.FRAMES).write_bytes(b"")
    (empty / store.EVENTS).write_bytes(b"\xff\xfe garbage\n")
    capsys.readouterr()
    code = main(["train", str(empty), "-o", str(tmp_path / "e.json")])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert err.strip().splitlines()[-1] == "poseapp: not enough labelled frames to train (need at least 2)"


def test_resume_of_a_read_only_or_missing_folder_is_one_line(tmp_path, recording):
    frames, said = recording
    proc = poseapp("teach", "--headless", "--frames", str(frames), "--transcript", str(said),
                   "--resume", str(tmp_path / "nothing"))
    assert "not a session folder" in one_line_error(proc)
    if os.geteuid() == 0:
        return  # root writes anywhere: the read-only case cannot be seen
