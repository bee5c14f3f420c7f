import time

from poseapp.clock import SessionClock, shared_clock


def test_clock_counts_from_its_origin():
    ticks = iter([100.0, 100.25, 101.5])
    clock = SessionClock(time_fn=lambda: next(ticks))
    assert clock.now() == 0.25
    assert clock.now() == 1.5
    assert clock.at(103.0) == 3.0
    assert clock.monotonic(3.0) == 103.0


def test_real_clock_is_monotonic_and_starts_near_zero():
    clock = SessionClock()
    a = clock.now()
    time.sleep(0.01)
    b = clock.now()
    assert 0.0 <= a < b < 5.0


def test_shared_clock_is_one_object():
    assert shared_clock() is shared_clock()
