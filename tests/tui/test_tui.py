"""The Textual front end, driven through App.run_test() and Pilot with the real parts:
the simulator, the Spanish grammar and labeler, the teaching session, PoseModel, the tracker.

Time is a manual session clock: ``driver.advance(seconds)`` steps the frame source and runs
the session thread, so a 15-second teaching session takes well under a second of frames.
"""

from __future__ import annotations

import json

import numpy as np
from rich.text import Text
from tuikit import (  # noqa: F401 (fixtures)
    grammar_fixture,
    log_text,
    model_fixture,
    open_view,
    simulator,
    type_phrase,
    wait_for,
)

from poseapp.skeleton import JOINT_INDEX
from poseapp.tui.widgets import BrailleCanvas, draw_front, draw_top

SIZE = (120, 40)


def events(folder) -> list[dict]:
    with open(folder / "events.jsonl", encoding="utf-8") as file:
        return [json.loads(line) for line in file]


# -- teaching ---------------------------------------------------------------------------------


async def test_teach_typed_phrases_train_a_model_and_show_the_tree(tmp_path, grammar):
    from poseapp.tui.app import teach_app, teach_driver
    from poseapp.tui.screens import ResultScreen

    out = tmp_path / "session"
    driver = teach_driver(out, grammar, simulator(), manual_clock=True)
    app = teach_app(driver)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        assert "type what you would say" in str(app.screen.query_one("#notice").render())
        await pilot.press("j")  # the simulated body turns to its left
        driver.advance(1.5)
        await type_phrase(pilot, "de pie girado a la izquierda")
        driver.advance(8.0)  # frames are committed to the dataset a few seconds late
        await pilot.pause()
        segment = str(app.screen.query_one("#segment").render())
        assert "recording" in segment and "de pie y girado a la izquierda" in segment
        card = app.screen.query_one("#card-STAND_TURNED_LEFT")
        assert card.has_class("-recording")
        assert driver.snapshot.counts["STAND_TURNED_LEFT"] > 30
        assert f"{driver.snapshot.counts['STAND_TURNED_LEFT']} frames" in str(card.render())
        heard = log_text(app.screen.query_one("#heard"))
        assert "de pie girado a la izquierda" in heard

        await type_phrase(pilot, "cambio")
        await pilot.press("l")  # now to its right
        driver.advance(2.0)
        await type_phrase(pilot, "girado a la derecha")  # the position is kept: STAND
        driver.advance(6.0)
        await type_phrase(pilot, "para")
        driver.advance(1.5)
        await wait_for(pilot, lambda: isinstance(app.screen, ResultScreen))
        # the tree view shows the pruned, cross-validated tree (it says so)
        await wait_for(pilot, lambda: app.screen.training.get("cross_validation") is not None)
        tree = await open_view(pilot, app.screen, "tree", "#tree")
        summary = str(app.screen.query_one("#summary").render())

    assert (out / "model.json").exists()
    assert app.teach_result.model_path == out / "model.json"
    assert set(app.teach_result.counts) == {"STAND_TURNED_LEFT", "STAND_TURNED_RIGHT"}
    assert "decision tree" in tree and "STAND_TURNED_RIGHT" in tree
    assert "model saved" in summary
    commands = [e for e in events(out) if e["event"] == "command"]
    assert [c["kind"] for c in commands] == ["LABEL", "CHANGE", "LABEL", "STOP"]
    assert commands[2]["label"] == "STAND_TURNED_RIGHT" and commands[2]["position_inferred"]


async def test_rejected_phrase_is_shown_with_its_reason(tmp_path, grammar):
    from poseapp.tui.app import teach_app, teach_driver

    driver = teach_driver(tmp_path / "s", grammar, simulator(), manual_clock=True)
    app = teach_app(driver)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        await type_phrase(pilot, "girado a la izquierda")  # no position known yet
        driver.advance(4.0)  # past the labeler's joining window
        await pilot.pause()
        heard = log_text(app.screen.query_one("#heard"))
        assert "not understood" in heard
        assert "waiting for a pose name" in str(app.screen.query_one("#segment").render())
        await type_phrase(pilot, "de pie girado a la derecha y a la izquierda")
        driver.advance(2.0)
        await pilot.pause()
        heard = log_text(app.screen.query_one("#heard"))
    # one interface language: the Spanish session's reasons are shown in English words
    assert "not understood: say sitting or standing first" in heard
    assert "not understood: two directions: right and left" in heard
    assert "di primero" not in heard
    rejected = [e for e in events(tmp_path / "s") if e["event"] == "rejected"]
    assert [(e["reason_code"], e["reason_args"]) for e in rejected] == [
        ("position_first", {}), ("two_values", {"slot": "DIRECTION", "values": ["right", "left"]})]


async def test_keys_steer_the_simulated_body(tmp_path, grammar):
    from poseapp.tui.app import teach_app, teach_driver

    sim = simulator()
    driver = teach_driver(tmp_path / "s", grammar, sim, manual_clock=True)
    app = teach_app(driver)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        driver.advance(0.5)
        assert driver.latest[1].label == "STAND_TURNED_FORWARD"
        before = driver.latest[1].pos[JOINT_INDEX["head"], 1]
        await pilot.press("s", "3", "l")
        assert sim.pose == "SIT_POINTING_RIGHT"
        await pilot.press("t")
        assert sim.pose == "STAND_POINTING_RIGHT"
        await pilot.press("s")
        driver.advance(3.5)
        assert driver.latest[1].label == "SIT_POINTING_RIGHT"
        assert driver.latest[1].pos[JOINT_INDEX["head"], 1] < before - 0.2  # sitting is lower
        await pilot.press("2", "j")
        assert sim.pose == "SIT_LOOKING_LEFT"
        x0, z0 = sim.position
        await pilot.press("right", "right", "up")
        x1, z1 = sim.position
        assert x1 > x0 and z1 > z0
        driver.advance(4.0)
        torso = driver.latest[1].pos[JOINT_INDEX["torso"]]
        assert torso[0] > x0 + 0.3
        await pilot.pause()
        assert "SIT_LOOKING_LEFT" in str(app.screen.query_one("#body-pose").render())


async def test_quitting_before_stop_keeps_a_trainable_session(tmp_path, grammar):
    from poseapp.session.store import load_session
    from poseapp.tui.app import teach_app, teach_driver

    out = tmp_path / "s"
    driver = teach_driver(out, grammar, simulator(), manual_clock=True)
    app = teach_app(driver)
    async with app.run_test(size=SIZE) as pilot:
        driver.advance(0.5)
        await type_phrase(pilot, "de pie girado al frente")
        driver.advance(5.0)
        await pilot.press("ctrl+q")
    driver.wait()
    assert app.teach_result is None and not (out / "model.json").exists()
    batch, skipped = load_session(out)
    assert skipped == [] and len(batch) > 60
    assert set(batch.labels) == {"STAND_TURNED_FORWARD"}


async def test_speech_that_cannot_start_falls_back_to_typing(tmp_path, grammar):
    from poseapp.speech.vosk_models import resolve_model
    from poseapp.tui.app import teach_app, teach_driver

    def no_model():
        return resolve_model(tmp_path / "no-such-model", language="es")

    driver = teach_driver(tmp_path / "s", grammar, simulator(), speech=no_model,
                          manual_clock=True)
    app = teach_app(driver)
    async with app.run_test(size=SIZE) as pilot:
        driver.advance(0.2)
        await pilot.pause()
        notice = str(app.screen.query_one("#notice").render())
        assert notice.startswith("no speech recognition: press ⏎ and type")  # the action first
        assert "is not a directory" in log_text(app.screen.query_one("#heard"))  # all of it
        await type_phrase(pilot, "de pie mirando al frente")
        driver.advance(2.0)
        assert driver.snapshot.frames_seen > 0
        assert any(e["event"] == "utterance" for e in events(tmp_path / "s"))


async def test_teach_app_draws_its_first_frame(tmp_path, grammar):
    """The first skeleton is drawn from the real clock (its time: bench/tui.py)."""
    from poseapp.tui.app import teach_app, teach_driver
    from poseapp.tui.widgets import SkeletonView

    driver = teach_driver(tmp_path / "s", grammar, simulator())  # real clock
    app = teach_app(driver)
    async with app.run_test(size=SIZE) as pilot:
        await wait_for(pilot, lambda: bool(driver.latest), timeout=10.0)
        await pilot.pause()
        view = app.screen.query_one("#front", SkeletonView)
        assert any("\u2800" < ch <= "\u28ff" for ch in str(view.render()))


# -- recognition ------------------------------------------------------------------------------


async def test_recognize_shows_each_users_pose_and_the_announcements(model):
    from poseapp.tui.app import recognize_app, recognize_driver
    from poseapp.tui.widgets import UserPanel

    sim = simulator(seed=5, height=1.64)  # someone the model never saw
    driver = recognize_driver(model, sim, manual_clock=True)
    app = recognize_app(driver)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        assert "text only" in str(app.screen.query_one("#notice").render())
        driver.advance(2.0)
        await pilot.pause()
        panels = list(app.screen.query(UserPanel))
        assert [p.user for p in panels] == [1]
        assert panels[0].label == "STAND_TURNED_FORWARD"
        await pilot.press("j")  # turn left
        driver.advance(3.0)
        await pilot.pause()
        assert panels[0].label == "STAND_TURNED_LEFT"
        shown = str(panels[0].render())
        assert "Estás de pie y girado a la izquierda" in shown
        # a bar per taught pose and one for none of them, the winner nearly full
        assert "none of the taught poses" in shown
        row = next(line for line in shown.splitlines()
                   if line.startswith("de pie y girado a la izquierda"))
        assert row.count("█") >= 9
        log = log_text(app.screen.query_one("#announcements"))
        assert "girado al frente" in log and "girado a la izquierda" in log


async def test_recognize_panels_follow_people_entering_and_leaving(model):
    from poseapp.sim.people import Person
    from poseapp.sim.simulator import BodySimulator
    from poseapp.tui.app import recognize_app, recognize_driver
    from poseapp.tui.widgets import UserPanel

    one = BodySimulator(Person(1.7, seed=2), seed=2, user=1, position=(-0.5, 2.4))
    two = BodySimulator(Person(1.8, seed=3), seed=3, user=2, position=(0.5, 3.0))
    frames = [f for f in _interleave(one, two, 90) if f.user == 1 or f.t < 1.5]
    driver = recognize_driver(model, frames, manual_clock=True)
    app = recognize_app(driver)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        driver.advance(1.2)
        await pilot.pause()
        assert sorted(p.user for p in app.screen.query(UserPanel)) == [1, 2]
        driver.advance(1.5)  # user 2 left at 1.5 s
        await pilot.pause()
        await pilot.pause()
        assert sorted(p.user for p in app.screen.query(UserPanel)) == [1]


def _interleave(a, b, n):
    for _ in range(n):
        yield a.step()
        yield b.step()


# -- the demo ---------------------------------------------------------------------------------


async def test_demo_runs_teach_tree_recognize_and_scores(tmp_path):
    from poseapp.tui.app import demo_app
    from poseapp.tui.screens import DemoEndScreen, RecognizeScreen, ResultScreen

    app = demo_app(tmp_path / "demo", voice="none", prefer_audio=False, tree_seconds=0,
                   manual_clock=True)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        teach = app.drivers[0]
        teach.advance(20.0)
        await pilot.press("u", "x", "enter")  # the teacher is scripted: no undo, no box
        teach.advance(30.0)
        # (the results screen first, then its parts: wait until the tree is cross-validated)
        await wait_for(pilot, lambda: isinstance(app.screen, ResultScreen)
                       and app.screen.is_mounted
                       and app.screen.training.get("cross_validation") is not None)
        assert "decision tree" in await open_view(pilot, app.screen, "tree", "#tree")
        await pilot.press("enter")
        await wait_for(pilot, lambda: isinstance(app.screen, RecognizeScreen))
        recognize = app.drivers[1]
        recognize.advance(41.0)
        await wait_for(pilot, lambda: isinstance(app.screen, DemoEndScreen)
                       and bool(app.screen.query("#demo-lines")))
        lines = str(app.screen.query_one("#demo-lines").render())
    assert "announcements" in lines and "frame by frame" in lines
    assert "de pie y girado al frente" in lines and "STAND_TURNED_FORWARD" in lines
    assert len(app.teach_result.counts) == 6
    kinds = [e["event"] for e in events(tmp_path / "demo" / "teach")]
    assert "segment_dropped" not in kinds
    assert any(e.get("sentence") for e in app.recognize_events)


# -- drawing ----------------------------------------------------------------------------------


def test_front_view_draws_the_person_where_they_stand():
    sim = simulator()
    sim.set_target_position(0.9, 2.6)
    for _ in range(150):
        frame = sim.step()
    canvas = BrailleCanvas(60, 20)
    draw_front(canvas, [frame], floor_y=float(frame.pos[:, 1].min()) - 0.05)
    rows = str(canvas.render()).split("\n")
    assert len(rows) == 20 and all(len(r) == 60 for r in rows)
    columns = [i for row in rows for i, ch in enumerate(row) if "\u2800" < ch <= "\u28ff"]
    assert np.mean(columns) > 35  # x > 0 is to the right of the view
    head_row = min(i for i, row in enumerate(rows) if any(ch > "\u2800" for ch in row))
    foot_row = max(i for i, row in enumerate(rows) if any(ch > "\u2800" for ch in row))
    assert foot_row - head_row >= 12  # a 1.7 m person fills most of the 2 m high view


def test_top_view_marks_the_area_and_the_user():
    sim = simulator()
    sim.set_target_position(-0.8, 1.6)
    for _ in range(200):
        frame = sim.step()
    canvas = BrailleCanvas(40, 12)
    draw_top(canvas, [frame], ((-0.9, 0.9), (1.4, 3.8)))
    text = canvas.render()
    assert isinstance(text, Text)
    rows = str(text).split("\n")
    marker = next((i, row.index("1")) for i, row in enumerate(rows) if "1" in row)
    assert marker[1] < 20 and marker[0] > 5  # left half, near the sensor (bottom)
    assert "sensor" in rows[-1]


# -- real speech ------------------------------------------------------------------------------


async def test_teach_by_real_korean_speech_through_vosk(tmp_path, korean_model, espeak):
    """espeak-ng Korean audio decoded by Vosk in the session thread (loaded off the UI)."""
    from poseapp.session.runner import AudioFeed
    from poseapp.speech.asr import VoskRecognizer
    from poseapp.speech.grammar import Grammar
    from poseapp.speech.synth import render_timeline
    from poseapp.tui.app import teach_app, teach_driver
    from poseapp.tui.screens import ResultScreen

    ko = Grammar.load("ko")
    samples, _ = render_timeline([(1.5, "일어서 돌아서 왼쪽"), (9.0, "변경"), (11.0, "돌아서 오른쪽"),
                                  (19.0, "정지")], "ko")

    def speech():
        return AudioFeed(VoskRecognizer(korean_model, ko), samples)

    out = tmp_path / "ko"
    driver = teach_driver(out, ko, simulator(), speech=speech, manual_clock=True)
    app = teach_app(driver)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("j")
        driver.advance(9.5)
        await pilot.press("l")
        driver.advance(11.0)
        await wait_for(pilot, lambda: isinstance(app.screen, ResultScreen), timeout=60)
        await pilot.pause(0.2)  # let the results screen finish mounting before the app exits
    kinds = [(e["kind"], e["label"]) for e in events(out) if e["event"] == "command"]
    assert kinds == [("LABEL", "STAND_TURNED_LEFT"), ("CHANGE", None),
                     ("LABEL", "STAND_TURNED_RIGHT"), ("STOP", None)]
    assert (out / "model.json").exists()
