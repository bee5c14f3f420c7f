"""The teaching studio loop through App.run_test(): pose cards (committed and pending frames,
the cross-validated accuracy after training, undo / delete / re-record), and continuing a
session from the results screen, checked on the screen and in the session folder."""

from __future__ import annotations

import json

from tuikit import (  # noqa: F401 (fixtures)
    grammar_fixture,
    shown,
    simulator,
    type_phrase,
    wait_for,
)

SMALL = (80, 24)


def card_text(app, label: str) -> str:
    return str(app.screen.query_one(f"#card-{label}").render())


def studio_app(out, grammar, seed: int = 1):
    from poseapp.tui.app import Studio, teach_app, teach_driver

    studio = Studio(grammar=grammar, live_frames=lambda: simulator(seed=seed + 1),
                    manual_clock=True)
    driver = teach_driver(out, grammar, simulator(seed=seed), manual_clock=True)
    return teach_app(driver, studio=studio), driver


async def test_cards_count_pending_frames_apart_and_follow_undo_and_delete(tmp_path, grammar):
    from poseapp.tui.screens import ResultScreen, TeachScreen

    app, driver = studio_app(tmp_path / "s", grammar)
    async with app.run_test(size=SMALL) as pilot:
        driver.advance(0.5)
        await pilot.press("j")
        await type_phrase(pilot, "de pie girado a la izquierda")
        driver.advance(4.0)  # recording, nothing committed yet (the commit waits 3 s)
        await pilot.pause()
        snap = driver.snapshot
        (card,) = snap.cards
        assert card.current and card.frames == 0 and card.pending > 20
        text = card_text(app, "STAND_TURNED_LEFT")
        assert "0 frames" in text and f"+{card.pending} pending" in text
        driver.advance(3.0)
        await pilot.pause()
        (card,) = driver.snapshot.cards
        assert card.frames > 30 and card.pending > 0  # committed, and the newest still pending
        assert f"{card.frames} frames +{card.pending} pending" in card_text(app, "STAND_TURNED_LEFT")

        await type_phrase(pilot, "cambio")
        await pilot.press("s", "2", "k")
        driver.advance(1.5)
        await type_phrase(pilot, "sentado mirando al frente")
        driver.advance(2.0)
        await pilot.pause()
        screen = app.screen
        assert isinstance(screen, TeachScreen)
        cards = screen.query_one("#cards")
        assert cards.order == ["STAND_TURNED_LEFT", "SIT_LOOKING_FORWARD"]
        assert cards.selected == "SIT_LOOKING_FORWARD"  # the selection follows the recording
        assert app.screen.query_one("#card-SIT_LOOKING_FORWARD").has_class("-recording")
        await pilot.press("u")  # undo: the sitting run goes, its card too
        driver.advance(0.2)
        await pilot.pause()
        assert [c.label for c in driver.snapshot.cards] == ["STAND_TURNED_LEFT"]
        await wait_for(pilot, lambda: not app.screen.query("#card-SIT_LOOKING_FORWARD"))

        await type_phrase(pilot, "sentado mirando al frente")  # taught again
        driver.advance(6.0)
        await type_phrase(pilot, "cambio")
        await pilot.press("t", "3", "l")
        driver.advance(1.5)
        await type_phrase(pilot, "de pie apuntando a la derecha")
        driver.advance(5.0)
        await pilot.press("left_square_bracket")  # choose the sitting card, delete it
        assert cards.selected == "SIT_LOOKING_FORWARD"
        await pilot.press("x")
        driver.advance(0.2)
        await wait_for(pilot, lambda: not app.screen.query("#card-SIT_LOOKING_FORWARD"))
        assert cards.selected == "STAND_POINTING_RIGHT"  # the last card, once that one went
        await pilot.press("r")  # re-record the pointing one: it goes
        driver.advance(0.2)
        await wait_for(pilot, lambda: not app.screen.query("#card-STAND_POINTING_RIGHT"))
        await type_phrase(pilot, "de pie apuntando a la derecha")  # and it comes back
        driver.advance(6.0)
        await type_phrase(pilot, "para")
        driver.advance(1.0)
        await wait_for(pilot, lambda: isinstance(app.screen, ResultScreen))
        teach = app.screen_stack[-2]
        await wait_for(pilot, lambda: teach.accuracy)  # the cross-validation follows the tree
        await pilot.pause()
        accuracy = teach.accuracy
        assert set(accuracy) == {"STAND_TURNED_LEFT", "STAND_POINTING_RIGHT"}
        for label, value in accuracy.items():  # the cards on the teach screen show it too
            shown = str(teach.query_one(f"#card-{label}").render())
            assert f"cv {value:.0%}" in shown and "pending" not in shown
    dropped = [(e["label"], e["why"]) for e in map(json.loads, (tmp_path / "s" / "events.jsonl")
                                                    .read_text().splitlines())
               if e["event"] == "segment_dropped"]
    assert dropped == [("SIT_LOOKING_FORWARD", "undo"), ("SIT_LOOKING_FORWARD", "delete"),
                       ("STAND_POINTING_RIGHT", "rerecord")]


async def test_a_cross_validation_that_arrives_later_reaches_the_cards_and_results(
        tmp_path, grammar):
    """The tree may come first and its cross-validation later: both screens show it then."""
    from poseapp.tui.screens import ResultScreen

    app, driver = studio_app(tmp_path / "s", grammar)
    async with app.run_test(size=SMALL) as pilot:
        driver.advance(0.5)
        await type_phrase(pilot, "de pie girado al frente")
        driver.advance(6.0)
        await type_phrase(pilot, "cambio")
        await pilot.press("s")
        driver.advance(1.5)
        await type_phrase(pilot, "sentado girado al frente")
        driver.advance(6.0)
        await type_phrase(pilot, "para")
        driver.advance(1.0)
        await wait_for(pilot, lambda: isinstance(app.screen, ResultScreen))
        results, teach = app.screen, app.screen_stack[-2]
        # the tree comes first; its own cross-validation follows (from a child process)
        await wait_for(pilot, lambda: results.training.get("cross_validation") is not None)
        await pilot.pause()
        training = dict(results.training)
        cv = dict(training["cross_validation"])
        # as a later cross-validation would say it: one sitting frame in ten taken for standing
        cv["confusion"] = [[90, 10], [0, 100]]
        cv["classes"] = ["SIT_TURNED_FORWARD", "STAND_TURNED_FORWARD"]
        cv["accuracy"] = 0.95
        app.show_training({**training, "cross_validation": cv},
                          model_path=results.record["result"].model_path)
        await pilot.pause()
        assert "cv 90%" in str(teach.query_one("#card-SIT_TURNED_FORWARD").render())
        assert "cv 100%" in str(teach.query_one("#card-STAND_TURNED_FORWARD").render())
        assert "95.0%" in str(results.query_one("#summary").render())
        assert "90%" in shown(results.query_one("#accuracy"))


async def test_continue_from_the_results_teaches_another_pose_and_retrains(tmp_path, grammar):
    """results -> continue -> teach another pose -> "para" -> the new results show it, and
    the folder trains to the same classes and tree with `poseapp train SESSION_DIR`."""
    from poseapp.cli import main
    from poseapp.learning.tree import PoseModel
    from poseapp.tui.screens import ResultScreen, TeachScreen, per_pose_accuracy

    out = tmp_path / "session"
    app, driver = studio_app(out, grammar)
    async with app.run_test(size=SMALL) as pilot:
        driver.advance(0.5)
        await pilot.press("j")
        await type_phrase(pilot, "de pie girado a la izquierda")
        driver.advance(6.0)
        await type_phrase(pilot, "cambio")
        await pilot.press("l")
        driver.advance(1.5)
        await type_phrase(pilot, "girado a la derecha")
        driver.advance(6.0)
        await type_phrase(pilot, "para")
        driver.advance(1.0)
        await wait_for(pilot, lambda: isinstance(app.screen, ResultScreen))
        first = app.screen
        await wait_for(pilot, lambda: len(per_pose_accuracy(first.training)) == 2)
        assert "SIT_LOOKING_FORWARD" not in shown(first.query_one("#accuracy"))

        await pilot.press("c")  # continue teaching this session
        await wait_for(pilot, lambda: isinstance(app.screen, TeachScreen)
                       and app.screen.driver is not driver)
        screen = app.screen
        second = screen.driver
        assert len(app.screen_stack) == 2  # the finished screens made way
        assert app.sub_title == str(out)
        await pilot.pause()
        # the poses taught before are on their cards with the last training's accuracy
        assert screen.query_one("#cards").order == ["STAND_TURNED_LEFT", "STAND_TURNED_RIGHT"]
        before = per_pose_accuracy(first.training)
        for label in ("STAND_TURNED_LEFT", "STAND_TURNED_RIGHT"):
            assert f"cv {before[label]:.0%}" in card_text(app, label)
        await pilot.press("s", "2", "k")
        second.advance(1.0)
        await type_phrase(pilot, "sentado mirando al frente")
        second.advance(6.0)
        await type_phrase(pilot, "para")
        second.advance(1.0)
        await wait_for(pilot, lambda: isinstance(app.screen, ResultScreen)
                       and app.screen is not first)
        results = app.screen
        # the tree comes first; its cross-validation follows (later on a loaded machine)
        await wait_for(pilot, lambda: "SIT_LOOKING_FORWARD" in per_pose_accuracy(
            results.training))
        await pilot.pause()
        accuracy = shown(results.query_one("#accuracy"))
        summary = str(results.query_one("#summary").render())
        per_pose = dict(results.training["frames_per_label"])
        cv = results.training["cross_validation"]
        cards = {label: str(screen.query_one(f"#card-{label}").render()) for label in per_pose}
    assert set(per_pose) == {"STAND_TURNED_LEFT", "STAND_TURNED_RIGHT", "SIT_LOOKING_FORWARD"}
    (row,) = [line for line in accuracy.splitlines() if "SIT_LOOKING_FORWARD" in line]
    new = per_pose_accuracy(results.training)["SIT_LOOKING_FORWARD"]
    assert "sentado y mirando al frente" in row and row.rstrip().endswith(f"{new:.0%}")
    assert f"{per_pose['SIT_LOOKING_FORWARD']}" in row
    assert f"{cv['accuracy']:.1%}" in summary and "model saved" in summary
    assert all("cv " in text for text in cards.values())

    saved = PoseModel.load(out / "model.json")
    assert main(["train", str(out), "-o", str(tmp_path / "again.json")]) == 0
    again = PoseModel.load(tmp_path / "again.json")
    assert sorted(saved.classes_) == sorted(again.classes_) == sorted(per_pose)
    assert saved.describe() == again.describe()
    assert dict(saved.training_summary["frames_per_label"]) == per_pose
    kinds = [e["event"] for e in map(json.loads, (out / "events.jsonl").read_text().splitlines())]
    assert kinds.count("session") == 2 and kinds.count("trained") == 2


async def test_keys_sent_in_one_burst_around_the_phrase_box_go_where_they_were_typed(
        tmp_path, grammar):
    """A body key right before Enter, a phrase, Enter and a body key right after, all
    queued at once (machine typing speed): the body turns left, the phrase is sent whole,
    then the body turns right; an undo key before Enter is not lost either, nor a phrase
    pasted into the box."""
    from textual import events

    app, driver = studio_app(tmp_path / "s", grammar)
    sim = driver.frames.sims[0]

    def burst(*keys: str) -> None:
        for key in keys:
            char = {"enter": "\r", "space": " "}.get(key, key)
            app.post_message(events.Key(key, char))

    async with app.run_test(size=SMALL) as pilot:
        driver.advance(0.5)
        burst("j", "enter", *[("space" if c == " " else c) for c in "de pie girado a la"],
              "space", *"izquierda", "enter", "l")
        await pilot.pause(0.5)
        assert sim.pose == "STAND_TURNED_RIGHT"  # j, then l: both reached the body
        driver.advance(6.0)
        assert [c.label for c in driver.snapshot.cards] == ["STAND_TURNED_LEFT"]
        burst("u", "enter")
        app.post_message(events.Paste("cambio"))  # pasted into the box, in order too
        burst("enter")
        await pilot.pause(0.5)
        driver.advance(1.0)
    kinds = [(e["event"], e.get("kind"), e.get("text")) for e in map(
        json.loads, (tmp_path / "s" / "events.jsonl").read_text().splitlines())
        if e["event"] in ("command", "segment_dropped")]
    assert kinds == [("command", "LABEL", "de pie girado a la izquierda"),
                     ("command", "UNDO", ""), ("segment_dropped", None, None),
                     ("command", "CHANGE", "cambio")]


async def test_from_the_results_recognize_then_come_back_and_continue(tmp_path, grammar):
    """results -> recognize now -> esc -> the same results -> continue teaching."""
    from poseapp.tui.screens import RecognizeScreen, ResultScreen, TeachScreen

    app, driver = studio_app(tmp_path / "s", grammar)
    async with app.run_test(size=SMALL) as pilot:
        driver.advance(0.5)
        await type_phrase(pilot, "de pie girado al frente")
        driver.advance(6.0)
        await type_phrase(pilot, "cambio")
        await pilot.press("s")
        driver.advance(1.5)
        await type_phrase(pilot, "sentado girado al frente")
        driver.advance(6.0)
        await type_phrase(pilot, "para")
        driver.advance(1.0)
        await wait_for(pilot, lambda: isinstance(app.screen, ResultScreen))
        results = app.screen
        await pilot.press("g")
        await wait_for(pilot, lambda: isinstance(app.screen, RecognizeScreen))
        recognizing = app.screen
        footer = " ".join(str(b.binding.description) for b in app.active_bindings.values()
                          if b.binding.show)
        assert "back to the results" in footer and "quit" in footer and "help" in footer
        await pilot.press("escape")
        await wait_for(pilot, lambda: app.screen is results)
        assert recognizing.driver.closed
        await pilot.press("c")
        await wait_for(pilot, lambda: isinstance(app.screen, TeachScreen))
        assert app.screen.driver is not driver and len(app.screen_stack) == 2
