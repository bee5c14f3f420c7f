"""Internal errors in the TUI: the results screen left before it was filled in (a crash CI
found in a real terminal), and what any bug that escapes a handler leaves the user: one line
and a report file, no traceback on the terminal."""

from __future__ import annotations

import pytest
from test_studio import SMALL, studio_app
from test_training_tui import teach_two_poses
from tuikit import grammar_fixture, wait_for  # noqa: F401 (fixtures)


async def test_leaving_the_results_screen_before_it_is_filled_in(tmp_path, grammar):
    """The results screen fills its parts one per refresh; leaving it (c, g, q) in between
    must not crash the app on the parts that are gone."""
    from poseapp.tui.screens import ResultScreen, TeachScreen

    app, driver = studio_app(tmp_path / "s", grammar)
    async with app.run_test(size=SMALL) as pilot:
        await teach_two_poses(pilot, driver)
        await wait_for(pilot, lambda: isinstance(app.screen, ResultScreen))
        results = app.screen
        results._show_all()  # a training arrives: its parts are queued, one per refresh...
        assert results._steps
        await app.pop_screen()  # ...and the screen is left (its widgets removed) before
        results._next_step()  # the queued step runs: nothing to fill in, no error
        assert not results._steps
        for _ in range(3):
            await pilot.pause()
        assert isinstance(app.screen, TeachScreen) and app.crash is None


async def test_an_internal_error_gives_one_line_and_a_report(tmp_path, monkeypatch):
    from textual.screen import Screen

    from poseapp.errors import InternalError
    from poseapp.tui.app import PoseApp

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))

    def boom() -> None:
        raise RuntimeError("a bug\nover two lines")

    app = PoseApp(lambda app: Screen())
    with pytest.raises(RuntimeError):  # run_test re-raises what closed the app
        async with app.run_test(size=SMALL) as pilot:
            app.call_later(boom)
            await pilot.pause()
    report = app.crash_report
    assert report is not None and report.parent == tmp_path / "poseapp" / "crashes"
    details = report.read_text()
    assert "Traceback" in details and "RuntimeError: a bug" in details and "boom" in details
    with pytest.raises(InternalError) as said:
        app.raise_if_crashed()
    line = str(said.value)
    assert "\n" not in line and "RuntimeError: a bug over two lines" in line
    assert str(report) in line
