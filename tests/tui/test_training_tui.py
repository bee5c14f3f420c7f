"""Training in the TUI: the tree reaches the results screen first (grown in a child process),
then its cross-validation fills in the accuracies and the confusion matrix; the screen shows
the very tree `poseapp train SESSION_DIR` gives; a killed training child loses nothing."""

from __future__ import annotations

import os
import signal
import threading

from tuikit import (  # noqa: F401 (fixtures)
    grammar_fixture,
    open_view,
    shown,
    simulator,
    teach_poses,
    type_phrase,
    wait_for,
)

from poseapp import records
from poseapp.cli import main
from poseapp.learning.tree import PoseModel
from poseapp.session import store

SIZE = (120, 40)


async def teach_two_poses(pilot, driver, wait: bool = True) -> None:
    """Two poses and "para"; ``wait``: until the session thread has done everything (else
    the clock moves on and the screen's own timer feeds the session, as in a live run)."""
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
    if wait:
        driver.advance(1.5)
    else:
        driver.clock.advance(1.5)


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
        tree = await open_view(pilot, screen, "tree", "#tree")
        confusion = await open_view(pilot, screen, "confusion", "#confusion")
    assert screen.record["training"]["cross_validation"] is not None  # TrainingValidated
    log = store.read_events(out / store.EVENTS)
    kinds = [type(r).__name__ for r in log.records]
    assert kinds.index("Trained") < kinds.index("CrossValidated")  # the tree came first
    assert log.of(records.Trained)[0].cv_accuracy is None
    assert "STAND_TURNED_RIGHT" in confusion and "cross-validating" not in confusion
    assert app.teach_result.model_path == out / store.MODEL
    saved = PoseModel.load(out / store.MODEL)
    assert saved.training_summary["cross_validation"] is not None
    assert " ".join(saved.describe().split()) in " ".join(tree.split())
    assert main(["train", str(out), "-o", str(tmp_path / "m.json")]) == 0
    assert PoseModel.load(tmp_path / "m.json").describe() == saved.describe()


async def test_the_first_tree_is_not_shown_until_it_is_pruned_and_cross_validated(
        tmp_path, grammar):
    """What a user sees between "para" and the cross-validated model: the overview says what
    is known (the frames, the first tree's size) and that it is being pruned; the tree view
    shows no tree until the pruned one arrives, marked cross-validated, and that tree is the
    one `poseapp train SESSION_DIR` gives. (The cross-validation is held back here until the
    first screen is checked: no timing involved.)"""
    from poseapp.session.training import fit_here
    from poseapp.tui.app import teach_app, teach_driver
    from poseapp.tui.screens import ResultScreen

    release = threading.Event()

    def held(*args):
        stages = fit_here(*args)
        yield next(stages)  # the first tree
        assert release.wait(timeout=60)  # a hang guard only
        yield from stages

    out = tmp_path / "session"
    driver = teach_driver(out, grammar, simulator(), manual_clock=True)
    driver.session._fit = held
    app = teach_app(driver)
    async with app.run_test(size=SIZE) as pilot:
        await teach_two_poses(pilot, driver, wait=False)  # (advance would wait for the end)
        await wait_for(pilot, lambda: isinstance(app.screen, ResultScreen)
                       and app.screen.is_mounted)
        screen = app.screen
        await pilot.pause()
        summary = str(screen.query_one("#summary").render())
        overview_tree = str(screen.query_one("#overview-tree").render())
        first_tree = await open_view(pilot, screen, "tree", "#tree")
        release.set()
        await wait_for(pilot, lambda: "cross-validated accuracy" in
                       str(screen.query_one("#summary").render()))
        await pilot.pause()
        final_tree = shown(screen.query_one("#tree"), width=200)
    assert "first tree" in summary and "pruning and cross-validating" in summary
    assert "pruning the first tree" in overview_tree and "decision tree" not in overview_tree
    assert "pruning the first tree" in first_tree and "decision tree" not in first_tree
    saved = PoseModel.load(out / store.MODEL)
    assert saved.training_summary["cross_validation"] is not None
    assert "cross-validated" in final_tree.splitlines()[0]
    assert " ".join(saved.describe().split()) in " ".join(final_tree.split())
    assert main(["train", str(out), "-o", str(tmp_path / "m.json")]) == 0
    assert PoseModel.load(tmp_path / "m.json").describe() == saved.describe()


async def test_a_killed_training_child_keeps_the_session_and_says_so(tmp_path, grammar):
    from poseapp.session import training
    from poseapp.tui.app import teach_app, teach_driver
    from poseapp.tui.screens import ResultScreen

    out = tmp_path / "session"
    driver = teach_driver(out, grammar, simulator(), manual_clock=True)
    app = teach_app(driver)

    def killed(batch, *rest):
        # The child gets the session's frames 50 times over: it is still fitting when it is
        # killed, however slowly this process gets to the kill (a small fit could already
        # have sent its tree on a loaded machine).
        from poseapp.skeleton import FrameBatch

        stages = training.fit_in_child(FrameBatch.concat([batch] * 50), *rest)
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
        await teach_poses(pilot, driver, grammar, labels)
        await type_phrase(pilot, "para")
        driver.advance(4.0)
        await wait_for(pilot, lambda: isinstance(app.screen, ResultScreen))
        await wait_for(pilot, lambda: app.screen.training.get("cross_validation") is not None)
    assert set(app.teach_result.counts) == set(labels)
    assert min(app.teach_result.counts.values()) >= 15  # every pose is in the model
    assert PoseModel.load(out / store.MODEL).classes_.tolist() == sorted(labels)
