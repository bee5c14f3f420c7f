"""The results screen holds the automatic garbage collection while it is built and filled
in (a full collection of a session's heap stalled the refreshes as the results appeared),
and always gives it back: once the cross-validated model is shown, or when it goes."""

from __future__ import annotations

import gc

import pytest
from test_snapshots import result_record
from tuikit import model_fixture, wait_for  # noqa: F401 (fixtures)


@pytest.fixture(autouse=True)
def collection_back_on():
    was = gc.isenabled()
    yield
    if was:
        gc.enable()


def pending_record(model) -> dict:
    quick = dict(model.training_summary, cross_validation=None)
    return {**result_record(model), "training": quick, "pending": True}


async def test_held_while_the_first_tree_is_pruned_then_given_back(model):
    from poseapp.tui.app import PoseApp
    from poseapp.tui.screens import ResultScreen

    assert gc.isenabled()
    app = PoseApp(lambda app: ResultScreen(pending_record(model)))
    async with app.run_test(size=(80, 24)) as pilot:
        screen = app.screen
        await wait_for(pilot, lambda: not screen._steps)  # the overview filled in
        assert not gc.isenabled()  # still pending: the cross-validation is to come
        screen.record = {**screen.record, "pending": False}
        screen.show_training(model.training_summary, model.describe())
        await wait_for(pilot, gc.isenabled)
        assert "cross-validated" in str(screen.query_one("#overview-tree").render())


async def test_given_back_when_the_screen_goes_before_it_is_filled(model):
    from textual.screen import Screen

    from poseapp.tui.app import PoseApp
    from poseapp.tui.screens import ResultScreen

    app = PoseApp(lambda app: Screen())
    async with app.run_test(size=(80, 24)) as pilot:
        app.push_screen(ResultScreen(pending_record(model)))
        assert not gc.isenabled()
        await pilot.pause()
        app.pop_screen()
        await wait_for(pilot, gc.isenabled)


async def test_a_screen_with_nothing_to_wait_for_gives_it_back_once_filled(model):
    from poseapp.tui.app import PoseApp
    from poseapp.tui.screens import ResultScreen

    app = PoseApp(lambda app: ResultScreen(result_record(model)))
    async with app.run_test(size=(80, 24)) as pilot:
        await wait_for(pilot, gc.isenabled)
        assert not app.screen._steps
