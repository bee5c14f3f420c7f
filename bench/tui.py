"""TUI timings: first frame, the per-refresh cost of the frame path, whether training
stalls the screen (before: in the session thread; now: in a child process), and the teach
screen's CPU when nothing moves and while frames stream. Headless Textual (App.run_test),
real clock.

    python bench/tui.py [--only first|training|results|idle] [--kinds child] [--repeats 3]
"""

from __future__ import annotations

import argparse
import asyncio
import gc
import os
import statistics
import tempfile
import time
from pathlib import Path

SIZE = (120, 40)


def simulator():
    from poseapp.sim.people import Person
    from poseapp.sim.simulator import BodySimulator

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


def still_frames(rate: float = 30.0):
    """A body standing perfectly still: one simulated frame, again and again at ``rate``."""
    import dataclasses

    from poseapp.clock import shared_clock

    frame = simulator().step()
    t0 = shared_clock().now()  # the TUI's session clock: no backlog to catch up
    i = 0
    while True:
        yield dataclasses.replace(frame, t=t0 + i / rate)
        i += 1


def live_simulator():
    """The default simulated body, starting at the session clock's now."""
    from poseapp.clock import shared_clock
    from poseapp.sim.people import Person
    from poseapp.sim.simulator import BodySimulator

    return BodySimulator(Person(1.7, seed=1), seed=1, t0=shared_clock().now())


async def cpu_while_showing(workdir: Path, grammar, frames, seconds: float,
                            warm: float = 1.5) -> float:
    """Percent of one core the whole process (every thread) uses while the teach screen
    shows ``frames`` on the real clock, after ``warm`` seconds of start-up."""
    from poseapp.tui.app import teach_app, teach_driver

    driver = teach_driver(workdir, grammar, frames)
    app = teach_app(driver)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause(warm)
        c0, w0 = time.process_time(), time.perf_counter()
        await pilot.pause(seconds)
        c1, w1 = time.process_time(), time.perf_counter()
    return 100.0 * (c1 - c0) / (w1 - w0)


async def idle_costs(workdir: Path, grammar, seconds: float) -> dict[str, float]:
    """CPU % of the teach screen: a live source delivering nothing (UDP, no sender), a body
    standing still (the same frame at 30 frames/s) and the default simulator streaming."""
    import socket

    from poseapp.sources import open_source

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:  # a free port
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    udp = open_source(f"udp://127.0.0.1:{port}")
    try:
        quiet = await cpu_while_showing(workdir / "udp", grammar, udp, seconds)
    finally:
        udp.close()
    still = await cpu_while_showing(workdir / "still", grammar, still_frames(), seconds)
    moving = await cpu_while_showing(workdir / "sim", grammar, live_simulator(), seconds)
    return {"cpu_pct_nothing_arrives": quiet, "cpu_pct_still_body_30fps": still,
            "cpu_pct_simulator_30fps": moving}


async def refreshes_while_training(workdir: Path, grammar, frames: list, said: list,
                                   child: str, speed: float) -> dict[str, float | str]:
    """An 18 poses x 20 s session replayed at ``speed`` with its transcript; the screen's
    refreshes from "para" to the tree on screen, and the app's 24 Hz probe timer from
    "para" to the cross-validated figures (the results screen has no timer of its own).

    ``child``: ``child`` trains as the TUI does now (a child process, the tree first);
    ``thread`` the same steps in the session thread (in process, cross-validated before the
    tree is shown); ``before`` as the session did before this round, in its thread.
    """
    from poseapp.session.runner import TranscriptFeed
    from poseapp.session.teach import TeachSession
    from poseapp.session.training import fit_in_child, warm_up
    from poseapp.tui.app import frame_source, teach_app
    from poseapp.tui.drivers import SessionClock, TeachDriver
    from poseapp.tui.screens import TeachScreen

    warm_up()
    collections: list[tuple[float, float]] = []  # full garbage collections: (start, ms)

    def collected(phase: str, info: dict, started: list = [0.0]) -> None:  # noqa: B006
        if phase == "start":
            started[0] = time.perf_counter()
        elif info["generation"] == 2:
            collections.append((started[0], (time.perf_counter() - started[0]) * 1000))

    def as_before(batch, feature_set, language):
        """What the session did before this round, in its own thread: re-read the folder,
        rewrite dataset.arff, cross-validate, and only then the tree."""
        from poseapp.learning.tree import PoseModel
        from poseapp.session import store

        again, _ = store.load_session(workdir)
        store.rewrite_dataset(workdir / store.DATASET, again,
                              labels=store.dataset_labels(grammar, None, again))
        model = PoseModel(feature_set=feature_set, language=language).fit(batch)
        yield model
        yield model

    fits = {"child": fit_in_child, "thread": None, "before": as_before}

    def make_session(emit):
        return TeachSession(workdir, grammar, emit=emit, fit=fits[child],
                            validate_later=child == "child")

    driver = TeachDriver(make_session, frame_source(iter(frames)), TranscriptFeed(said),
                         SessionClock(speed=speed))
    app = teach_app(driver)
    marks: dict[str, float] = {}
    refreshes: list[float] = []
    probes: list[float] = []
    emit = driver.emit

    def stamped(record):
        kind = record.get("event")
        if kind == "command" and record.get("kind") == "STOP":
            marks["stop"] = time.perf_counter()
        elif kind in ("result", "validated") and kind not in marks:
            marks[kind] = time.perf_counter()
        emit(record)

    driver.emit = stamped  # type: ignore[method-assign]  # the driver's own messages
    driver.session._emit_fn = stamped  # the session's records (it holds the bound emit)
    original = TeachScreen.refresh_frame

    def timed(self: TeachScreen) -> None:
        refreshes.append(time.perf_counter())
        original(self)

    TeachScreen.refresh_frame = timed  # type: ignore[method-assign]
    from poseapp.tui.screens import ResultScreen

    def probe() -> None:
        now = time.perf_counter()
        probes.append(now)
        if "mounted" not in marks and isinstance(app.screen, ResultScreen) \
                and app.screen.is_mounted:
            marks["mounted"] = now

    gc.callbacks.append(collected)
    try:
        async with app.run_test(size=SIZE) as pilot:
            app.set_interval(1 / 24, probe)
            end = "validated" if child == "child" else "result"
            while end not in marks:
                await pilot.pause(0.05)
            await pilot.pause(0.2)
    finally:
        TeachScreen.refresh_frame = original  # type: ignore[method-assign]
        gc.callbacks.remove(collected)
    stop, tree, done = marks["stop"], marks["result"], marks[end]

    def rate(stamps: list[float], a: float, b: float) -> tuple[float, float]:
        inside = [s for s in stamps if a <= s <= b]
        edges = [a, *inside, b]
        gap = max(y - x for x, y in zip(edges, edges[1:], strict=False))
        return len(inside) / max(b - a, 1e-9), gap * 1000

    def gap_start(stamps: list[float], a: float, b: float) -> float:
        edges = [a, *[s for s in stamps if a <= s <= b], b]
        x, _ = max(zip(edges, edges[1:], strict=False), key=lambda p: p[1] - p[0])
        return (x - a) * 1000

    screen_rate, screen_gap = rate(refreshes, stop, tree)
    probe_rate, probe_gap = rate(probes, stop, tree)
    rows = {"stop_to_tree_s": tree - stop,
            "screen_refreshes_per_s_stop_to_tree": screen_rate,
            "screen_longest_gap_ms_stop_to_tree": screen_gap,
            "timer_ticks_per_s_stop_to_tree": probe_rate,
            "timer_longest_gap_ms_stop_to_tree": probe_gap}
    if child == "child":
        after_rate, after_gap = rate(probes, tree, done)
        whole_rate, whole_gap = rate(probes, stop, done)
        rows.update({"stop_to_cross_validated_s": done - stop,
                     "timer_ticks_per_s_stop_to_validated": whole_rate,
                     "timer_longest_gap_ms_stop_to_validated": whole_gap,
                     "timer_ticks_per_s_tree_to_validated": after_rate,
                     "timer_longest_gap_ms_tree_to_validated": after_gap,
                     "  (it starts this many ms after the tree)": gap_start(probes, tree, done),
                     "results screen mounted, ms after the tree": (
                         marks.get("mounted", tree) - tree) * 1000,
                     "full garbage collections in it (ms each)": " ".join(
                         f"{ms:.0f}" for t, ms in collections if stop <= t <= done) or "none"})
    return rows


def trained_session(seconds: float) -> tuple[dict, dict]:
    """The 18-pose session trained headlessly: the results screen's record for the first
    tree (pending its cross-validation) and for the cross-validated model."""
    from para_to_tree import script_text

    from poseapp.session.runner import TranscriptFeed, feed_frames
    from poseapp.session.script import iter_script_frames, parse_script
    from poseapp.session.teach import TeachSession
    from poseapp.speech.grammar import Grammar

    script = parse_script(script_text(seconds))
    frames, said = list(iter_script_frames(script)), script.transcript()
    with tempfile.TemporaryDirectory() as tmp:
        session = TeachSession(Path(tmp) / "s", Grammar.load("es"), validate_later=True)
        feed_frames(session, frames, TranscriptFeed(said), frames[-1].t + 5.0)
        session.finish("stop")
        first = {"event": "result", "result": session.result(), "pending": True,
                 "tree": session.model.describe(), "training": dict(session.model.training_summary)}
        session.complete_training()
        final = {"event": "validated", "result": session.result(), "pending": False,
                 "tree": session.model.describe(), "training": dict(session.model.training_summary)}
    return first, final


async def results_screen(first: dict, final: dict, size: tuple[int, int]) -> dict[str, float]:
    """The results screen alone (no training running): the longest gap of a 24 Hz timer
    while it mounts with the first tree, while the cross-validated model replaces it, and
    while each view is shown for the first time (the arrow keys)."""
    from textual.screen import Screen

    from poseapp.tui.app import PoseApp
    from poseapp.tui.phrases import label_phrase
    from poseapp.tui.screens import ResultScreen

    label_phrase("SIT_LOOKING_LEFT")  # the teller's phrases, loaded by the teach screen
    app = PoseApp(lambda app: Screen())
    ticks: list[float] = []

    def gap(a: float, b: float) -> float:
        edges = [a, *[t for t in ticks if a <= t <= b], b]
        return max(y - x for x, y in zip(edges, edges[1:], strict=False)) * 1000

    async with app.run_test(size=size) as pilot:
        app.set_interval(1 / 24, lambda: ticks.append(time.perf_counter()))
        await pilot.pause(0.5)
        t0 = time.perf_counter()
        screen = ResultScreen(dict(first), [])
        app.push_screen(screen)
        await pilot.pause(0.5)
        t1 = time.perf_counter()
        screen.record = {**screen.record, "result": final["result"], "pending": False}
        screen.show_training(final["training"], final["tree"])
        await pilot.pause(0.5)
        t2 = time.perf_counter()
        for _ in range(3):
            await pilot.press("right")
            await pilot.pause(0.3)
        t3 = time.perf_counter()
    return {f"mount, longest gap ms ({size[0]}x{size[1]})": gap(t0, t1),
            "cross-validated model shown, longest gap ms": gap(t1, t2),
            "each view shown once, longest gap ms": gap(t2, t3)}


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


def show(rows: dict[str, object]) -> None:
    for key, value in rows.items():
        print(f"{key:<44} {value:>10.3f}" if isinstance(value, float) else f"{key:<44} {value:>10}")


async def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", choices=("all", "first", "training", "results", "idle"),
                        default="all")
    parser.add_argument("--seconds", type=float, default=20.0,
                        help="seconds per pose of the training session (18 poses)")
    parser.add_argument("--speed", type=float, default=40.0,
                        help="replay speed of the training session")
    parser.add_argument("--idle-seconds", type=float, default=10.0)
    parser.add_argument("--kinds", default="before,thread,child",
                        help="which trainings of --only training to run (comma separated)")
    parser.add_argument("--repeats", type=int, default=1,
                        help="runs of each training kind (the machine is shared: say how many)")
    args = parser.parse_args()

    from poseapp.speech.grammar import Grammar

    grammar = Grammar.load("es")
    print(f"load average {os.getloadavg()[0]:.1f} (2 cores)")
    with tempfile.TemporaryDirectory() as tmp:
        if args.only in ("all", "first"):
            firsts = [await first_frame(Path(tmp) / f"s{i}", grammar) for i in range(3)]
            show({"first skeleton drawn (s, best of 3)": min(firsts),
                  "first skeleton drawn (s, worst of 3)": max(firsts),
                  "draw one skeleton, 62x19 braille (ms)": draw_cost()})
            show(await refreshes_during_training(Path(tmp) / "train", grammar))
        if args.only in ("all", "training"):
            from para_to_tree import script_text

            from poseapp.session.script import iter_script_frames, parse_script

            script = parse_script(script_text(args.seconds))
            frames, said = list(iter_script_frames(script)), script.transcript()
            print(f"\n18 poses x {args.seconds:g} s ({len(frames)} frames) replayed at "
                  f"{args.speed:g}x; load average {os.getloadavg()[0]:.1f}")
            titles = {"before": "before this round: re-read, ARFF rewrite, cross-validation "
                                "and tree in the session thread",
                      "thread": "this round's steps in the session thread (headless-like)",
                      "child": "now: a child process, the tree first"}
            kinds = [k for k in args.kinds.split(",") if k in titles]
            for kind in kinds:
                for i in range(args.repeats):
                    print(f"-- {titles[kind]}" + (f" (run {i + 1})" if args.repeats > 1 else ""))
                    show(await refreshes_while_training(Path(tmp) / f"{kind}{i}", grammar,
                                                        frames, said, kind, args.speed))
        if args.only in ("all", "results"):
            first, final = trained_session(args.seconds)
            print(f"\nthe results screen alone: first tree {first['training']['tree']}, "
                  f"cross-validated {final['training']['tree']}; "
                  f"load average {os.getloadavg()[0]:.1f}")
            for _ in range(args.repeats):
                for size in ((120, 40), (80, 24)):
                    show(await results_screen(first, final, size))
        if args.only in ("all", "idle"):
            print(f"\nteach screen CPU over {args.idle_seconds:g} s (whole process, every "
                  f"thread); load average {os.getloadavg()[0]:.1f}")
            show(await idle_costs(Path(tmp) / "idle", grammar, args.idle_seconds))


if __name__ == "__main__":
    asyncio.run(main())
