"""Taking poses back through the TUI's TeachDriver (what an undo key or a pose card calls)."""

from __future__ import annotations

import json
from pathlib import Path

from poseapp.session.script import iter_script_frames, load_script
from poseapp.speech.grammar import Grammar
from poseapp.tui.app import teach_driver

DATA = Path(__file__).resolve().parents[1] / "data"


def test_the_driver_takes_a_pose_back_in_the_session_thread(tmp_path):
    script = load_script(DATA / "es-quick.script")
    driver = teach_driver(tmp_path / "s", Grammar.load("es"), iter_script_frames(script),
                          manual_clock=True)
    driver.start()
    driver.say("de pie girado a la izquierda")
    driver.advance(5.0)
    assert driver.session_snapshot.segment == "STAND_TURNED_LEFT"
    driver.undo()
    driver.advance(0.5)
    snap = driver.session_snapshot
    assert snap.segment is None and "STAND_TURNED_LEFT" not in snap.counts
    driver.say("sentado apuntando a la derecha")
    driver.advance(4.0)
    driver.delete_pose("SIT_POINTING_RIGHT")
    driver.advance(0.5)
    assert driver.session_snapshot.counts == {}
    driver.close()
    driver.wait()
    lines = (tmp_path / "s" / "events.jsonl").read_text().splitlines()
    dropped = [json.loads(x) for x in lines if '"segment_dropped"' in x]
    assert [(d["label"], d["why"]) for d in dropped] == [
        ("STAND_TURNED_LEFT", "undo"), ("SIT_POINTING_RIGHT", "delete")]
