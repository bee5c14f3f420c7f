"""What a session does when a source starts: the convention check and levelling, held back
for the first seconds, then applied to every frame (learning/source_check.py), and wired into
the teach and recognize sessions (headless CLI)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from poseapp.cli import main
from poseapp.formats.jsonl import FrameWriter, read_batch
from poseapp.learning.placement import estimate_up
from poseapp.learning.source_check import MIN_TILT_DEG, WINDOW, SourceCheck
from poseapp.session.script import iter_script_frames, load_script
from poseapp.sim.people import Person
from poseapp.sim.recordings import simulate_batch
from poseapp.sim.sensor import Sensor, observe
from poseapp.skeleton import FrameBatch
from poseapp.speech.transcript import write_transcript

SCRIPT = """poseapp-script 1
grammar es
seed 4
rate 30
person 1 height=1.72 arm=right

0.0   place 0.1 2.5
0.0   pose STAND_TURNED_FORWARD
0.8   say "de pie girado al frente"
4.0   say cambio
4.3   pose STAND_LOOKING_LEFT
5.0   say "de pie mirando a la izquierda"
8.5   say cambio
8.8   pose STAND_LOOKING_RIGHT
9.5   say "de pie mirando a la derecha"
13.0  say cambio
13.3  pose STAND_POINTING_RIGHT
14.0  say "de pie señalando a la derecha"
17.5  say para
18.0  end
"""


def run_through(check: SourceCheck, batch: FrameBatch) -> list:
    out = []
    for frame in batch:
        out += check(frame)
    return out + check.flush()


@pytest.fixture(scope="module")
def standing() -> FrameBatch:
    return simulate_batch([Person(1.74, seed=2)], ("STAND_TURNED_FORWARD", "STAND_POINTING_LEFT"),
                          3.0, seed=5)


def test_frames_are_held_until_the_decision_then_released_in_order(standing):
    check = SourceCheck()
    seen = []
    for i, frame in enumerate(standing):
        ready = check(frame)
        if i < WINDOW - 1:
            assert ready == [] and check.verdict is None and check.holding == i + 1
        seen += ready
    seen += check.flush()
    assert len(seen) == len(standing)
    assert [f.t for f in seen] == list(standing.t)
    # a level NITE sensor: nothing to say, frames untouched
    assert check.verdict is not None and not check.verdict.levelled
    assert check.take_notices() == []
    np.testing.assert_array_equal(FrameBatch.from_frames(seen).pos, standing.pos)


def test_a_tilted_sensor_is_levelled_and_said_once(standing):
    tilted = observe(standing, Sensor(tilt_deg=15.0))
    check = SourceCheck()
    out = FrameBatch.from_frames(run_through(check, tilted))
    notices = check.take_notices()
    assert len(notices) == 1 and "tilted" in notices[0] and "down" in notices[0]
    assert "\n" not in notices[0] and check.take_notices() == []
    assert 10.0 < check.verdict.tilt_deg < 20.0
    up, _ = estimate_up(out)
    assert np.degrees(np.arccos(up[1])) < 3.0  # levelled: up is y again
    # the person's height above... the body is upright again, as the level sensor saw it
    spine = out.pos[:, 1] - out.pos[:, 2]  # neck - torso
    assert np.median(spine[:, 1] / np.linalg.norm(spine, axis=1)) > 0.98


def test_a_mirrored_convention_is_converted_and_said(standing):
    mirrored = observe(standing, Sensor(convention="nite-mirrored"))
    check = SourceCheck()
    out = FrameBatch.from_frames(run_through(check, mirrored))
    notices = check.take_notices()
    assert len(notices) == 1 and "nite-mirrored" in notices[0]
    np.testing.assert_allclose(np.abs(np.einsum("nji,nji->nj", out.orient, standing.orient)),
                               1.0, atol=1e-6)


def test_position_only_sources_and_short_streams_need_no_notice(standing):
    bare = observe(standing, Sensor(orientations=False))
    check = SourceCheck()
    out = run_through(check, bare)
    assert len(out) == len(bare) and check.take_notices() == []
    short = SourceCheck()
    assert [f.t for f in run_through(short, standing.select(slice(0, 10)))] == list(
        standing.t[:10])


def test_a_seated_person_does_not_tilt_a_level_sensor():
    """Seated, people lean and tilt their shins: their own up can be 10-20 degrees off. Only
    frames of a person standing straight give the body's up."""
    from poseapp.learning.placement import body_up, standing_straight

    people = [Person(1.7, seed=s, sit_lean_deg=18.0, sit_shin_deg=-12.0) for s in range(3)]
    seated = simulate_batch(people, ("SIT_TURNED_FORWARD",), 6.0, seed=1)
    seated = seated.select(np.array([lab is not None for lab in seated.labels]))
    ups = body_up(seated.pos)
    assert np.median(np.degrees(np.arccos(ups[:, 1]))) > MIN_TILT_DEG  # what it would say
    assert not standing_straight(seated.pos).any()
    up, how = estimate_up(seated)
    assert how != "body"
    check = SourceCheck()
    run_through(check, seated)
    assert not check.verdict.levelled and check.take_notices() == []


# -- wired into the sessions: the headless CLI -----------------------------------------------

def run(capsys, *args: str) -> tuple[int, list[dict], str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, [json.loads(line) for line in out.splitlines() if line.strip()], err


@pytest.fixture(scope="module")
def recordings(tmp_path_factory) -> tuple[Path, FrameBatch, list]:
    work = tmp_path_factory.mktemp("source-check")
    script = work / "looking.script"
    script.write_text(SCRIPT, encoding="utf-8")
    parsed = load_script(script)
    batch = FrameBatch.from_frames(list(iter_script_frames(parsed)))
    return work, batch, parsed.transcript()


def write(path: Path, batch: FrameBatch) -> Path:
    with FrameWriter(path) as writer:
        for frame in batch:
            writer.write(frame, flush=False)
    return path


def teach(capsys, work: Path, frames: Path, said: list, name: str) -> tuple[list[dict], Path]:
    transcript = work / "speech.tsv"
    write_transcript(transcript, said)
    code, records, err = run(capsys, "teach", "--headless", "--frames", str(frames),
                             "--transcript", str(transcript), "-o", str(work / name))
    assert code == 0, err
    return records, work / name


def test_teach_and_recognize_check_the_source_when_it_starts(recordings, capsys):
    work, level, said = recordings
    # Taught in front of a level NITE sensor: no notice at all (never a false one).
    records, session = teach(capsys, work, write(work / "level.jsonl", level), said, "level")
    assert [r for r in records if r["event"] == "notice"] == []
    model = str(session / "model.json")

    # Recognised through a sensor tilted 15 degrees down that reports mirrored NITE.
    odd = observe(level, Sensor(tilt_deg=15.0, convention="nite-mirrored"))
    odd_path = write(work / "odd.jsonl", odd)
    code, records, err = run(capsys, "recognize", "--headless", "--model", model, "--frames",
                             str(odd_path), "--no-voice")
    assert code == 0, err
    notices = [r["message"] for r in records if r["event"] == "notice"]
    assert len(notices) == 2
    assert "nite-mirrored" in notices[0] and "tilted" in notices[1] and "down" in notices[1]
    said_first = [r["event"] for r in records if r["event"] in ("notice", "pose")]
    assert said_first[:2] == ["notice", "notice"]  # before the poses they concern
    poses = [r["label"] for r in records if r["event"] == "pose"]
    assert poses == ["STAND_TURNED_FORWARD", "STAND_LOOKING_LEFT", "STAND_LOOKING_RIGHT",
                     "STAND_POINTING_RIGHT"]

    # Taught through the odd sensor: the same notices, the frames stored level and in NITE's
    # convention, and the model reads the level recording.
    records, odd_session = teach(capsys, work, odd_path, said, "odd")
    notices = [r["message"] for r in records if r["event"] == "notice"]
    assert len(notices) == 2 and "nite-mirrored" in notices[0] and "tilted" in notices[1]
    stored, _ = read_batch(odd_session / "frames.jsonl")
    up, _ = estimate_up(stored)
    assert np.degrees(np.arccos(up[1])) < 3.0
    code, records, _ = run(capsys, "recognize", "--headless", "--model",
                           str(odd_session / "model.json"), "--frames",
                           str(work / "level.jsonl"), "--no-voice")
    assert code == 0
    assert [r for r in records if r["event"] == "notice"] == []
    assert [r["label"] for r in records if r["event"] == "pose"] == poses


def test_position_only_teaching_says_once_what_it_cannot_see(recordings, capsys):
    """Taught from a position-only recording, the session says in one line which taught
    poses differ only in the head's turn; taught with orientations it does not."""
    work, level, said = recordings
    bare = observe(level, Sensor(orientations=False))
    records, _ = teach(capsys, work, write(work / "bare.jsonl", bare), said, "bare")
    lines = [r["message"] for r in records if r["event"] == "warning"
             and "head's turn" in r["message"]]
    assert lines == ["STAND_LOOKING_LEFT, STAND_LOOKING_RIGHT and STAND_TURNED_FORWARD differ "
                     "only in the head's turn, which this sensor does not report (no joint "
                     "orientations): they cannot be told apart"]
    assert not [r for r in records if r["event"] == "warning" and "teach them again" in
                r["message"] and "LOOKING" in r["message"]]
    records, _ = teach(capsys, work, write(work / "level-again.jsonl", level), said,
                       "level-again")
    assert not [r for r in records if "head's turn" in str(r.get("message", ""))]
