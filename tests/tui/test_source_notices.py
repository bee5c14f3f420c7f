"""The TUI's recognize screen says how the source was fixed when it started (a mirrored
convention converted, a tilted sensor levelled), as the headless front end does."""

from __future__ import annotations

from tuikit import model_fixture, wait_for  # noqa: F401 (fixtures)

SIZE = (120, 40)


async def test_recognize_screen_shows_the_source_notices(model):
    from poseapp.sim.people import Person
    from poseapp.sim.recordings import simulate_batch
    from poseapp.sim.sensor import Sensor, observe
    from poseapp.tui.app import recognize_app, recognize_driver
    from poseapp.tui.drivers import ReplaySource

    batch = simulate_batch([Person(1.7, seed=3)], ("STAND_TURNED_FORWARD",
                                                   "STAND_POINTING_LEFT"), 3.0, seed=2)
    odd = observe(batch, Sensor(tilt_deg=15.0, convention="nite-mirrored"))
    driver = recognize_driver(model, ReplaySource(list(odd)), manual_clock=True)
    app = recognize_app(driver)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        bar = app.screen.query_one("#notice")
        assert not any("tilted" in n for n in bar.notices)  # nothing decided yet
        driver.advance(4.0)
        await wait_for(pilot, lambda: any("tilted" in n for n in bar.notices))
        said = " | ".join(bar.notices)
        assert "nite-mirrored" in said and "converted to NITE's" in said
        assert "tilted" in said and "down" in said and "levelled" in said
