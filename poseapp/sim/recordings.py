"""Labelled recordings of simulated people: each performs the poses in turn, or all at once.

``simulate_batches`` yields a recording as consecutive ``FrameBatch`` es (one per move or pose),
``simulate_batch`` gives it as one, ``simulate_frames`` frame by frame. Each person is a
``poseapp.sim.simulator.BodySimulator``; a ``poseapp.sim.sensor.Sensor`` reports the scene from
another placement, convention or without orientations.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

import numpy as np

from poseapp.defaults import FRAME_RATE
from poseapp.events import ALL_LABELS, split_label
from poseapp.sim.people import DEFAULT_AREA, NEUTRAL_LABEL, Person, UserArea, random_people
from poseapp.sim.sensor import Sensor, observe
from poseapp.sim.simulator import BodySimulator
from poseapp.skeleton import Frame, FrameBatch


def simulate_batches(
    people: Sequence[Person] | int,
    labels: Sequence[str] = ALL_LABELS,
    seconds_per_pose: float = 5.0,
    wander: bool = False,
    seed: int = 0,
    *,
    rate: float = FRAME_RATE,
    together: bool = False,
    shuffle: bool = False,
    area: UserArea = DEFAULT_AREA,
    place: tuple[float, float] | None = None,
    glitch_rate: float = 0.0,
    noise: float = 1.0,
    sign_flip_rate: float = 0.01,
    first_user: int = 1,
    gap_seconds: float = 2.0,
    t0: float = 0.0,
    sensor: Sensor | None = None,
) -> Iterator[FrameBatch]:
    """The recording of :func:`simulate_frames` as consecutive batches (one per move/pose),
    as ``sensor`` (placement, convention, orientations or not) reports it."""
    if sensor is not None and not sensor.is_reference:
        for batch in simulate_batches(
            people, labels, seconds_per_pose, wander, seed, rate=rate, together=together,
            shuffle=shuffle, area=area, place=place, glitch_rate=glitch_rate, noise=noise,
            sign_flip_rate=sign_flip_rate, first_user=first_user, gap_seconds=gap_seconds,
            t0=t0,
        ):
            yield observe(batch, sensor)
        return
    if seconds_per_pose <= 0:
        raise ValueError("seconds_per_pose must be positive")
    if rate <= 0:
        raise ValueError("rate must be positive")
    for label in labels:
        if label not in ALL_LABELS:
            raise ValueError(f"unknown pose {label!r}; expected one of {', '.join(ALL_LABELS)}")
    crowd = random_people(people, seed) if isinstance(people, int) else list(people)
    if not crowd or not labels:
        return
    rngs = np.random.default_rng([seed, 104729]).spawn(len(crowd))
    areas = area.lanes(len(crowd)) if together else [area] * len(crowd)

    def script(i: int, start: float) -> Iterator[FrameBatch]:
        rng = rngs[i]
        order = list(labels)
        if shuffle:
            order = [order[k] for k in rng.permutation(len(order))]
        if wander:
            start_xz = areas[i].sample(rng)
        else:
            centre = place if place is not None else areas[i].centre
            start_xz = (centre[0] + rng.normal(0, 0.05), centre[1] + rng.normal(0, 0.05))
        sim = BodySimulator(
            crowd[i], rng, rate, user=first_user + i, t0=start, position=start_xz,
            area=areas[i], noise=noise, glitch_rate=glitch_rate, sign_flip_rate=sign_flip_rate,
        )
        return _perform(sim, order, seconds_per_pose, wander, rng)

    if not together:
        start = t0
        for i in range(len(crowd)):
            last = None
            for batch in script(i, start):
                last = batch
                yield batch
            if last is not None:
                start = float(last.t[-1]) + 1.0 / rate + gap_seconds
        return
    # together: everyone at once, frames interleaved in time order
    scripts = [script(i, t0) for i in range(len(crowd))]
    pending = [next(s, None) for s in scripts]
    while any(b is not None for b in pending):
        horizon = min(float(b.t[-1]) for b in pending if b is not None)
        parts = []
        for k, b in enumerate(pending):
            if b is None:
                continue
            take = b.t <= horizon + 1e-9
            parts.append(b.select(take))
            rest = b.select(~take)
            pending[k] = rest if len(rest) else next(scripts[k], None)
        merged = FrameBatch.concat(parts)
        yield merged.select(np.lexsort((merged.user, merged.t)))


def _perform(
    sim: BodySimulator,
    labels: Sequence[str],
    seconds_per_pose: float,
    wander: bool,
    rng: np.random.Generator,
) -> Iterator[FrameBatch]:
    """One person's recording: each pose after its transition, walking about if ``wander``."""
    rate = sim.rate
    for label in labels:
        sitting = split_label(label)[0] == "SIT"
        if wander and sitting and rng.random() < 0.8:
            # walk to the next chair standing (unlabelled frames), then sit down there
            stand_up = sim.set_pose(NEUTRAL_LABEL) if sim.pose.startswith("SIT") else 0.0
            sim.set_target_position(*sim.area.sample(rng))
            between = sim.run(int(math.ceil(max(stand_up, sim.walking_time_left) * rate)))
            between.labels[:] = None
            if len(between):
                yield between
        duration = sim.set_pose(label)
        if wander and not sitting and rng.random() < 0.8:
            sim.set_target_position(*sim.area.sample(rng))
        frames_left = int(math.ceil(duration * rate)) + int(round(seconds_per_pose * rate))
        while frames_left > 0:
            if wander and not sitting:
                chunk = min(frames_left, max(1, int(rng.uniform(1.5, 4.0) * rate)))
            else:
                chunk = frames_left
            yield sim.run(chunk)
            frames_left -= chunk
            if wander and not sitting and frames_left > 0 and rng.random() < 0.7:
                sim.set_target_position(*sim.area.sample(rng))


def simulate_batch(*args, **kwargs) -> FrameBatch:
    """The whole recording of :func:`simulate_frames` as one FrameBatch (the fast path)."""
    return FrameBatch.concat(list(simulate_batches(*args, **kwargs)))


def simulate_frames(
    people: Sequence[Person] | int,
    labels: Sequence[str] = ALL_LABELS,
    seconds_per_pose: float = 5.0,
    wander: bool = False,
    seed: int = 0,
    **options,
) -> Iterator[Frame]:
    """Labeled frames of several people taking poses, in time order.

    ``people`` is a list of Person or a count of random people (``random_people(count, seed)``).
    Each person gets their own user id (``first_user``, +1, ...) and performs ``labels`` in
    order (``shuffle=True``: a random order per person), each pose held for
    ``seconds_per_pose`` after a transition of about 1 s whose frames have label None.
    People come one after another (``gap_seconds`` apart), or all at once in side-by-side
    lanes of the area with ``together=True``. ``wander=False`` is the thesis's D2 (everyone
    stays near the centre of the area, or ``place``); ``wander=True`` is D1 (people walk to
    random spots between and, when standing, during poses). Options: ``rate`` (Hz), ``area``,
    ``glitch_rate`` (tracking losses per minute), ``noise`` (measurement noise scale), ``t0``,
    ``sensor`` (``poseapp.sim.sensor.Sensor``: another placement, convention or no
    orientations).
    """
    for batch in simulate_batches(people, labels, seconds_per_pose, wander, seed, **options):
        yield from batch


__all__ = ["simulate_batch", "simulate_batches", "simulate_frames"]
