"""The TUI's session time is the clock live frame sources and the microphone stamp on."""

from __future__ import annotations

import time

from poseapp.clock import shared_clock
from poseapp.tui.drivers import SessionClock


def test_at_normal_speed_the_tui_clock_is_the_process_session_clock():
    clock = SessionClock()
    clock.start()
    for _ in range(3):
        assert abs(clock.now() - shared_clock().now()) < 0.01
        time.sleep(0.02)


def test_a_faster_demo_clock_keeps_its_own_start():
    clock = SessionClock(speed=4.0)
    clock.start()
    time.sleep(0.05)
    assert 0.15 <= clock.now() < 2.0  # four times 0.05 s from its own start
