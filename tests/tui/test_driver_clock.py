"""The TUI's session time is the clock live frame sources and the microphone stamp on."""

from __future__ import annotations

import time

from poseapp.clock import shared_clock
from poseapp.tui.drivers import SessionClock


def test_at_normal_speed_the_tui_clock_is_the_process_session_clock():
    clock = SessionClock()
    clock.start()
    for _ in range(3):
        # bracketed by two readings of the process clock (no tolerance: the same origin,
        # the same time source; a thread switch between the readings cannot break it)
        before = shared_clock().now()
        now = clock.now()
        after = shared_clock().now()
        assert before <= now <= after
        time.sleep(0.02)


def test_a_faster_demo_clock_keeps_its_own_start():
    before = time.monotonic()
    clock = SessionClock(speed=4.0)
    clock.start()
    after_start = time.monotonic()
    time.sleep(0.05)
    low = time.monotonic() - after_start
    now = clock.now()
    high = time.monotonic() - before
    assert 4 * low <= now <= 4 * high  # four times the time since its own start()
