"""Training in the TUI: the tree reaches the results screen first (grown in a child process),
then its cross-validation fills in the accuracies and the confusion matrix; the screen shows
the very tree `poseapp train SESSION_DIR` gives; a killed training child loses nothing."""

from __future__ import annotations

import io
import os
import signal

from rich.console import Console
from tuikit import grammar_fixture, simulator, type_phrase, wait_for  # noqa: F401 (fixtures)

from poseapp import records
from poseapp.cli import main
from poseapp.learning.tree import PoseModel
from poseapp.session import store

SIZE = (120, 40)


def text_of(renderable) -> str:
    console = Console(width=200, file=io.StringIO(), record=True)
    console.print(renderable)
    return console.export_text()


async def teach_two_poses(pilot, driver) -> None:
    await pilot.pause()
    await pilot.press("j")  # the simulated body turns to its left
    driver.advance(1.5)
    await type_phrase(pilot, "de pie girado a la izquierda")
    driver.advance(6.0)
    await type_phrase(pilot, "cambio")
    await pilot.press("l")
    driver.advance(2.0)
    await type_phrase(pilot, "girado a la derecha")
    driver.advance(6.0)
    await type_phrase(pilot, "para")
    driver.advance(1.5)


async def test_the_tree_then_its_cross_validation_reach_the_results_screen(tmp_path, grammar):
    from poseapp.tui.app import teach_app, teach_driver
    from poseapp.tui.screens import ResultScreen

    out = tmp_path / "session"
    driver = teach_driver(out, grammar, simulator(), manual_clock=True)
    app = teach_app(driver)
    async with app.run_test(size=SIZE) as pilot:
        await teach_two_poses(pilot, driver)
        await wait_for(pilot, lambda: isinstance(app.screen, ResultScreen))
        screen = app.screen
        await wait_for(pilot, lambda: "cross-validated accuracy" in
                       str(screen.query_one("#summary").render()))
        tree = str(screen.query_one("#tree").render())
        confusion = text_of(screen.query_one("#confusion").content)
    assert screen.record["training"]["cross_validation"] is not None  # TrainingValidated
    log = store.read_events(out / store.EVENTS)
    kinds = [type(r).__name__ for r in log.records]
    assert kinds.index("Trained") < kinds.index("CrossValidated")  # the tree came first
    assert log.of(records.Trained)[0].cv_accuracy is None
    assert "STAND_TURNED_RIGHT" in confusion and "cross-validating" not in confusion
    assert app.teach_result.model_path == out / store.MODEL
    saved = PoseModel.load(out / store.MODEL)
    assert saved.training_summary["cross_validation"] is not None
    assert saved.describe() in tree
    assert main(["train", str(out), "-o", str(tmp_path / "m.json")]) == 0
    assert PoseModel.load(tmp_path / "m.json").describe() == saved.describe()


async def test_a_killed_training_child_keeps_the_session_and_says_so(tmp_path, grammar):
    from poseapp.session import training
    from poseapp.tui.app import teach_app, teach_driver
    from poseapp.tui.screens import ResultScreen

    out = tmp_path / "session"
    driver = teach_driver(out, grammar, simulator(), manual_clock=True)
    app = teach_app(driver)

    def killed(*args):
        stages = training.fit_in_child(*args)
        os.kill(stages.process.pid, signal.SIGKILL)  # e.g. the out-of-memory killer
        return stages

    driver.session._fit = killed
    async with app.run_test(size=SIZE) as pilot:
        await teach_two_poses(pilot, driver)
        await wait_for(pilot, lambda: isinstance(app.screen, ResultScreen))
        summary = " ".join(str(app.screen.query_one("#summary").render()).split())
    assert "no model was trained" in summary
    assert "the training process ended before the model was ready" in summary
    assert f"poseapp train {out}" in summary
    assert not (out / store.MODEL).exists()
    assert main(["train", str(out), "-o", str(tmp_path / "m.json")]) == 0  # nothing lost


async def test_teaching_many_poses_scrolls_the_cards_and_trains(tmp_path, grammar):
    """Eight poses at 80x24: the cards overflow their panel and follow the recording (the
    scrolling once crashed the app), and the 8-pose tree reaches the results screen."""
    from poseapp.events import ALL_LABELS
    from poseapp.tui.app import teach_app, teach_driver
    from poseapp.tui.screens import ResultScreen

    out = tmp_path / "session"
    driver = teach_driver(out, grammar, simulator(), manual_clock=True)
    app = teach_app(driver)
    labels = ALL_LABELS[:8]
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        control = app.screen.control
        for label in labels:
            control.sim.set_pose(label)
            driver.advance(1.0)
            await type_phrase(pilot, grammar.phrase(label))
            driver.advance(3.0)
            await pilot.pause()
        await type_phrase(pilot, "para")
        driver.advance(4.0)
        await wait_for(pilot, lambda: isinstance(app.screen, ResultScreen))
        await wait_for(pilot, lambda: app.screen.training.get("cross_validation") is not None)
    assert set(app.teach_result.counts) == set(labels)
    assert min(app.teach_result.counts.values()) >= 15  # every pose is in the model
    assert PoseModel.load(out / store.MODEL).classes_.tolist() == sorted(labels)
