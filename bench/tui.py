"""TUI timings: first frame, the per-refresh cost of the frame path, and whether training
(in the session thread) stalls the screen. Headless Textual (App.run_test), real clock.

    python bench/tui.py
"""

from __future__ import annotations

import asyncio
import statistics
import tempfile
import time
from pathlib import Path

SIZE = (120, 40)


def simulator():
    from poseapp.sim.simulator import BodySimulator, Person

    return BodySimulator(Person(1.7, seed=1), seed=1)


async def first_frame(workdir: Path, grammar) -> float:
    """Seconds from building the app to the first skeleton drawn on the screen."""
    from poseapp.tui.app import teach_app, teach_driver

    started = time.perf_counter()
    driver = teach_driver(workdir, grammar, simulator())
    app = teach_app(driver)
    async with app.run_test(size=SIZE) as pilot:
        view = app.screen.query_one("#front")
        while not view._frames:
            await pilot.pause(0.005)
        return time.perf_counter() - started


async def refreshes_during_training(workdir: Path, grammar) -> dict[str, float]:
    """A 4x-speed session with typed phrases; refresh cost, and the longest gap between
    screen refreshes while the tree is trained in the session thread."""
    from poseapp.tui.app import teach_app, teach_driver
    from poseapp.tui.screens import ResultScreen, TeachScreen

    driver = teach_driver(workdir, grammar, simulator(), speed=4.0)
    app = teach_app(driver)
    costs: list[float] = []
    stamps: list[float] = []
    original = TeachScreen.refresh_frame

    def timed(self: TeachScreen) -> None:
        t0 = time.perf_counter()
        original(self)
        stamps.append(t0)
        costs.append(time.perf_counter() - t0)

    TeachScreen.refresh_frame = timed  # type: ignore[method-assign]
    try:
        async with app.run_test(size=SIZE) as pilot:
            control = app.screen.control
            control.set_direction("LEFT")
            await pilot.pause(0.5)
            driver.say("de pie girado a la izquierda")
            await pilot.pause(4.0)
            driver.say("cambio")
            control.set_direction("RIGHT")
            await pilot.pause(1.0)
            driver.say("girado a la derecha")
            await pilot.pause(4.0)
            driver.say("para")
            stop_at = time.perf_counter()
            while not isinstance(app.screen, ResultScreen):
                await pilot.pause(0.01)
            trained_at = time.perf_counter()
            await pilot.pause(0.3)
    finally:
        TeachScreen.refresh_frame = original  # type: ignore[method-assign]
    during = [b - a for a, b in zip(stamps, stamps[1:], strict=False) if stop_at <= a <= trained_at]
    costs_ms = sorted(c * 1000 for c in costs)
    return {
        "refreshes": len(costs),
        "cost_p50_ms": statistics.median(costs_ms),
        "cost_p99_ms": costs_ms[int(0.99 * (len(costs_ms) - 1))],
        "stop_to_tree_s": trained_at - stop_at,
        "max_gap_while_training_ms": max(during, default=0.0) * 1000,
        "refreshes_while_training": len(during),
    }


def draw_cost() -> float:
    """Milliseconds to draw one skeleton into a 62 x 19 braille view."""
    from poseapp.tui.widgets import BrailleCanvas, draw_front

    frame = simulator().step()
    n = 300
    t0 = time.perf_counter()
    for _ in range(n):
        canvas = BrailleCanvas(62, 19)
        draw_front(canvas, [frame], floor_y=-1.0)
        canvas.render()
    return (time.perf_counter() - t0) / n * 1000


async def main() -> None:
    from poseapp.speech.grammar import Grammar

    grammar = Grammar.load("es")
    with tempfile.TemporaryDirectory() as tmp:
        firsts = [await first_frame(Path(tmp) / f"s{i}", grammar) for i in range(3)]
        stats = await refreshes_during_training(Path(tmp) / "train", grammar)
    print(f"{'measure':<40} {'value':>10}")
    print(f"{'first skeleton drawn (s, best of 3)':<40} {min(firsts):>10.3f}")
    print(f"{'first skeleton drawn (s, worst of 3)':<40} {max(firsts):>10.3f}")
    print(f"{'draw one skeleton, 62x19 braille (ms)':<40} {draw_cost():>10.3f}")
    for key, value in stats.items():
        print(f"{key:<40} {value:>10.3f}" if isinstance(value, float) else f"{key:<40} {value:>10}")


if __name__ == "__main__":
    asyncio.run(main())
