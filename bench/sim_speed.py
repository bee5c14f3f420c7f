"""Speed of the skeleton simulator: batch generation, Frame iteration, live step(), file writing.

Run: python bench/sim_speed.py
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from poseapp.events import ALL_LABELS
from poseapp.sim.people import Person
from poseapp.sim.recordings import simulate_batch, simulate_frames
from poseapp.sim.simulator import BodySimulator


def timed(fn) -> tuple[float, object]:
    start = time.perf_counter()
    result = fn()
    return time.perf_counter() - start, result


def main() -> None:
    rows = []
    for wander in (False, True):
        seconds, batch = timed(lambda w=wander: simulate_batch(12, ALL_LABELS, 5.0, w, seed=1))
        rows.append((f"simulate_batch 12 people x 18 labels x 5 s ({'wander' if wander else 'stay'})",
                     len(batch), seconds))
    seconds, count = timed(lambda: sum(1 for _ in simulate_frames(12, ALL_LABELS, 5.0, True, seed=1)))
    rows.append(("simulate_frames (Frame objects), same, wander", count, seconds))
    sim = BodySimulator(Person(seed=3), seed=5)
    sim.set_pose("STAND_POINTING_RIGHT")
    seconds, _ = timed(lambda: [sim.step() for _ in range(3000)])
    rows.append(("BodySimulator.step() one frame at a time", 3000, seconds))
    from poseapp.formats.jsonl import write_frames

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "sim.jsonl.gz"
        seconds, count = timed(lambda: write_frames(path, simulate_batch(3, ALL_LABELS, 5.0, True, seed=2)))
        rows.append(("simulate + write .jsonl.gz, 3 people x 18 labels", count, seconds))
    print(f"{'case':68s} {'frames':>8s} {'seconds':>8s} {'frames/s':>10s}")
    for name, frames, seconds in rows:
        print(f"{name:68s} {frames:8d} {seconds:8.2f} {frames / seconds:10,.0f}")


if __name__ == "__main__":
    main()
