"""The TUI in a real terminal (tmux), keys sent at machine speed: teach -> undo -> para ->
results -> continue -> teach another pose -> para -> results -> recognize, checking what the
screen shows (capture-pane) and the session folder (which `poseapp train` agrees with).

Textual draws on the terminal (its stderr): nothing is redirected. The frames come from the
steerable simulator, speech is typed (no Vosk model for Spanish here: the notice says so).
"""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
import time

import pytest
from tmuxkit import EXITED, Tmux

SIZE = (80, 24)


@pytest.fixture
def tmux_teach(tmp_path):
    out = tmp_path / "session"
    command = (f"{shlex.quote(sys.executable)} -m poseapp teach -o {shlex.quote(str(out))}"
               f"; echo {EXITED}$?; sleep 600")  # the pane stays: what the program printed is kept
    term = Tmux(command, str(tmp_path))
    yield term, out
    term.close()


def say(term: Tmux, phrase: str, typo: str = "") -> None:
    """Enter opens the phrase box; the words (with a typo taken back) and Enter, at once."""
    term.keys("Enter")
    term.text(phrase + typo)
    term.keys(*["BSpace"] * len(typo), "Enter")


def test_teach_undo_stop_results_recognize_in_a_terminal(tmux_teach):
    term, out = tmux_teach
    term.wait_for("waiting for a pose name")
    first = term.wait_for("^q quit")
    assert "^q quit" in first and "f1 help" in first  # how to leave and get help, at 80x24

    term.keys("j")  # the simulated body turns to its left
    say(term, "de pie girado a la izquierda", typo="xx")
    term.wait_for("● recording")
    term.wait_for("de pie y girado a la izquierda")
    time.sleep(5.0)  # a typed phrase "lasts" 0.38 s a word, then 0.5 s settle: hold the pose
    say(term, "cambio", typo="o")
    term.keys("l")  # typed right after Enter: a body key again, not a letter in the box
    term.wait_for("transition")
    say(term, "girado a la derecha")
    term.wait_for("de pie y girado a la derecha")
    time.sleep(2.0)
    term.keys("u")  # undo: the right-turned run is dropped
    term.wait_for("dropped (undo)")
    term.keys("s", "2", "k")  # sit, looking, forward
    time.sleep(1.0)
    say(term, "sentado mirando al frente")
    term.wait_for("sentado y mirando al frente")
    time.sleep(5.0)
    say(term, "para")
    term.wait_for("what was learnt", timeout=60)
    results = term.wait_for("recognize now")
    assert "recognize now" in results and "cv accuracy" in results
    assert "sentado y mirando al frente" in results
    assert "de pie y girado a la derecha" not in results  # undone

    term.keys("c")  # continue teaching this session: the cards of the poses taught are back
    term.wait_for("waiting for a pose name", "de pie y girado a la izquierda",
                  "sentado y mirando al frente")
    term.keys("t", "3", "j")  # stand, pointing, left
    time.sleep(1.0)
    say(term, "de pie apuntando a la izquierda")
    term.wait_for("de pie y señalando a la izquierda")  # the teller says pointing so
    time.sleep(5.0)
    say(term, "para")
    retrained = term.wait_for("what was learnt", "STAND_POINTING_LEFT", "recognize now",
                              timeout=60)
    assert "de pie y señalando a la izquierda" in retrained, retrained
    assert "sentado y mirando al frente" in retrained

    term.keys("g")  # recognize now with this model
    recognizing = term.wait_for("none of the taught")
    assert "person 1" in recognizing and "3 poses" in recognizing and "model.json" in recognizing
    term.wait_for("person 1: ")  # the announcement names the same person
    term.keys("C-q")
    term.wait_for(f"{EXITED}0")  # the program ends by itself, exit code 0

    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    heard = [e["text"] for e in events if e["event"] == "utterance"]
    assert heard == ["de pie girado a la izquierda", "cambio", "girado a la derecha",
                     "sentado mirando al frente", "para", "de pie apuntando a la izquierda",
                     "para"]  # every key, in order
    dropped = [(e["label"], e["why"]) for e in events if e["event"] == "segment_dropped"]
    assert dropped == [("STAND_TURNED_RIGHT", "undo")]
    assert [e["resumed"] for e in events if e["event"] == "session"] == [False, True]
    model = json.loads((out / "model.json").read_text())
    classes = ["SIT_LOOKING_FORWARD", "STAND_POINTING_LEFT", "STAND_TURNED_LEFT"]
    assert sorted(model["payload"]["classes"]) == classes
    assert (out / "frames.jsonl").stat().st_size > 0  # the dropped frames stay on disk
    # the folder agrees with the screen: `poseapp train SESSION_DIR` learns the same tree
    again = out.parent / "again.json"
    subprocess.run([sys.executable, "-m", "poseapp", "train", str(out), "-o", str(again)],
                   check=True, capture_output=True)
    retrained = json.loads(again.read_text())
    assert sorted(retrained["payload"]["classes"]) == classes
    assert retrained["payload"]["tree"] == model["payload"]["tree"]


def test_demo_json_in_a_terminal_prints_json_lines(tmp_path):
    """--json is honoured in a terminal: JSON lines, no TUI."""
    log = tmp_path / "out.jsonl"
    command = (f"{shlex.quote(sys.executable)} -m poseapp demo --json --no-voice "
               f"--transcript-only > {shlex.quote(str(log))}; echo DEMO-EXIT-$?; sleep 5")
    term = Tmux(command, str(tmp_path))
    try:
        term.wait_for("DEMO-EXIT-0", timeout=120)
    finally:
        term.close()
    lines = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(lines) > 10 and lines[-1]["event"] == "demo_result"
    assert {"utterance", "trained", "pose"} <= {r["event"] for r in lines}
