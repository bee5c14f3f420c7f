"""``sim``: the built-in simulator as a live source (one person, steered by the TUI's keys).

Headless, it paces itself to the session clock (30 frames/s of a person standing in one
pose); the TUI takes ``.simulator`` and steps it with its own clock.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

from poseapp.clock import SessionClock, shared_clock
from poseapp.skeleton import Frame
from poseapp.sources.base import FrameSource


class SimSource(FrameSource):
    kind = "sim"
    live = True

    def __init__(self, seed: int = 0, clock: SessionClock | None = None) -> None:
        from poseapp.sim.people import Person
        from poseapp.sim.simulator import BodySimulator

        super().__init__("simulator" if not seed else f"simulator (seed {seed})")
        self.simulator = BodySimulator(Person(), seed=seed)
        self.clock = clock or shared_clock()
        self.rate = float(self.simulator.rate)
        self.header = {"source": "poseapp simulator", "seed": seed}

    def __iter__(self) -> Iterator[Frame]:
        start = self.clock.now()
        while True:
            frame = self.simulator.step()
            delay = start + frame.t - self.clock.now()
            if delay > 0:
                time.sleep(delay)
            frame.t = self.clock.now()
            self.stats.received += 1
            yield frame
