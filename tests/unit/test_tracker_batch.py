"""The vectorised ``update_batch`` gives the per-frame path's events (property test)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from poseapp.live.tracker import PoseTracker, TrackerSettings
from poseapp.skeleton import N_JOINTS, FrameBatch


class _Classes:
    classes_ = ("A", "B", "C")
    feature_set = "body"


def _batch(t, user, tracked) -> FrameBatch:
    n = len(t)
    conf = np.where(np.asarray(tracked)[:, None], 1.0, 0.0) * np.ones((n, N_JOINTS))
    orient = np.zeros((n, N_JOINTS, 4))
    orient[..., 3] = 1.0
    return FrameBatch(t=np.asarray(t, dtype=float), user=np.asarray(user, dtype=np.int64),
                      pos=np.zeros((n, N_JOINTS, 3)), orient=orient, conf=conf,
                      labels=np.full(n, None, dtype=object))


@st.composite
def streams(draw):
    n = draw(st.integers(1, 160))
    steps = draw(st.lists(st.sampled_from([0.0, 1 / 30, 1 / 30, 1 / 30, 0.1, 0.7, 3.0]),
                          min_size=n, max_size=n))
    t = np.cumsum(steps) + draw(st.sampled_from([0.0, 5.0]))
    user = draw(st.lists(st.sampled_from([1, 2, 3]), min_size=n, max_size=n))
    tracked = draw(st.lists(st.booleans().map(lambda b: b or True) | st.just(False),
                            min_size=n, max_size=n))
    levels = [0.0, 0.1, 0.2, 0.25, 0.4, 0.5, 0.6, 0.75, 0.9, 1.0]
    raw = np.array(draw(st.lists(st.lists(st.sampled_from(levels), min_size=3, max_size=3),
                                 min_size=n, max_size=n))) + 1e-3
    probs = raw / raw.sum(axis=1, keepdims=True)
    sticky = draw(st.integers(0, 4))  # poses held for several frames, as a tree gives them
    if sticky:
        probs = probs[(np.arange(n) // sticky) * sticky]
    cfg = TrackerSettings(smoothing=draw(st.sampled_from([0.0, 0.1, 0.25])),
                          dwell=draw(st.sampled_from([0.0, 0.1, 0.4])),
                          unknown_after=draw(st.sampled_from([0.0, 0.5, 1.0])),
                          min_confidence=draw(st.sampled_from([0.4, 0.6])))
    split = draw(st.integers(0, n))
    return t, np.array(user), np.array(tracked), probs, cfg, split


def _key(events):
    return [(e.t, e.user, e.label) for e in events]


@settings(max_examples=120, deadline=None)
@given(streams())
def test_batch_events_equal_frame_by_frame_events(stream):
    t, user, tracked, probs, cfg, split = stream
    one = PoseTracker(_Classes(), cfg)
    expected = one._update_loop(t, user, tracked, probs)
    many = PoseTracker(_Classes(), cfg)
    got = []
    for part in (slice(0, split), slice(split, len(t))):
        if part.start < part.stop:
            got += many.update_batch(_batch(t[part], user[part], tracked[part]), probs[part])
    assert _key(got) == _key(expected)
    for a, b in zip(got, expected, strict=True):
        assert a.confidence == pytest.approx(b.confidence, abs=1e-9)
    assert many.users == one.users


def test_out_of_order_times_take_the_per_frame_path():
    t = np.array([0.0, 1.0, 0.5, 2.0])
    probs = np.tile([0.9, 0.05, 0.05], (4, 1))
    cfg = TrackerSettings(dwell=0.0)
    got = PoseTracker(_Classes(), cfg).update_batch(_batch(t, [1] * 4, [True] * 4), probs)
    expected = PoseTracker(_Classes(), cfg)._update_loop(t, np.ones(4, int), np.ones(4, bool),
                                                         probs)
    assert _key(got) == _key(expected) and _key(got)[0] == (0.0, 1, "A")


@pytest.fixture(scope="module")
def taught():
    """A real model (features + tree + novelty) taught 4 of the 18 poses by one person, and a
    stream of 3 other people showing 6 poses (2 untaught), with lost-tracking glitches."""
    from poseapp.learning.tree import PoseModel
    from poseapp.sim.recordings import simulate_batch

    poses = ["STAND_TURNED_LEFT", "STAND_TURNED_RIGHT", "SIT_LOOKING_FORWARD",
             "STAND_POINTING_LEFT"]
    model = PoseModel("body").fit(simulate_batch(1, poses, 3.0, seed=11))
    stream = simulate_batch(3, [*poses, "SIT_POINTING_RIGHT", "STAND_LOOKING_LEFT"], 2.0,
                            seed=12, together=True, shuffle=True, glitch_rate=2.0, wander=True)
    return model, stream


@pytest.mark.parametrize("reject", [False, True])
@pytest.mark.parametrize("parts", [1, 3])
def test_a_real_model_gives_the_same_events_per_frame_and_in_batch(taught, reject, parts):
    """The whole live path: per-frame features and tree walk (``update``) against batch
    features and the vectorised tree (``update_batch``), untaught rejection on and off."""
    model, stream = taught
    cfg = TrackerSettings(reject_untaught=reject)
    one = PoseTracker(model, cfg)
    expected = [e for i in range(len(stream)) for e in one.update(stream.frame(i))]
    many = PoseTracker(model, cfg)
    got = []
    for chunk in np.array_split(np.arange(len(stream)), parts):
        got += many.update_batch(stream.select(chunk))
    assert len(expected) > 10 and (~stream.tracked).any()
    assert _key(got) == _key(expected)
    for a, b in zip(got, expected, strict=True):
        assert a.confidence == pytest.approx(b.confidence, abs=1e-9)
        assert a.probabilities.keys() == b.probabilities.keys()
    assert many.users == one.users
    if reject:  # rejection changed something here, or the test proves nothing about it
        plain = PoseTracker(model, TrackerSettings(reject_untaught=False))
        assert _key(plain.update_batch(stream)) != _key(got)


@pytest.mark.parametrize("rate", [30.0, 3.0, 0.5])
def test_the_closed_form_scan_follows_the_frame_by_frame_smoothing(rate):
    """The vectorised smoothing (pieces of a cumulative sum) against the per-frame
    arithmetic, over more frames than one piece, with repeated times and long pauses, at
    frame rates where a piece ends at its length or at its decay limit."""
    from poseapp.live import _batch

    rng = np.random.default_rng(int(rate * 10))
    m, k = 3 * _batch._CHUNK + 17, 5
    dt = rng.exponential(1.0 / rate, m)
    dt[rng.random(m) < 0.05] = 0.0  # repeated times: no update
    dt[rng.random(m) < 0.002] = 30.0  # long pauses: the state is forgotten
    t = np.cumsum(dt)
    p = rng.dirichlet(np.ones(k), m)
    prev = rng.dirichlet(np.ones(k))
    for start, last_t in ((None, 0.0), (prev, t[0] - 0.01)):
        got = _batch._smooth(start, t, p, last_t, 0.25)
        want = _batch._smooth_exact(start, t, p, last_t, 0.25)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


@pytest.mark.parametrize("ids", [[3, 0, 5], list(range(40)), [-7, 2**40, 12]])
def test_frames_are_grouped_by_user_in_frame_order(ids):
    """A few small ids take the comparison path, many users or wide ids the sort: the same
    groups either way."""
    from poseapp.live._batch import _rows_by_user

    users = np.random.default_rng(len(ids)).choice(np.array(ids, dtype=np.int64), 5000)
    found, rows = _rows_by_user(users)
    assert found == sorted(set(users.tolist()))
    for user, r in zip(found, rows, strict=True):
        np.testing.assert_array_equal(r, np.flatnonzero(users == user))


def test_ties_below_confidence_keep_the_vectorised_path(monkeypatch):
    """Untaught frames (all-zero probabilities) and exact ties between unconfident classes:
    the same events as frame by frame, and no life recomputed frame by frame for them (a
    frame clearly not confident is judged on its confidence alone)."""
    from poseapp.live import _batch as vectorised

    rows = {"zero": [0.0, 0.0, 0.0], "tie": [0.5, 0.5, 0.0], "A": [0.9, 0.05, 0.05],
            "B": [0.1, 0.8, 0.1]}
    pattern = ["zero"] * 20 + ["tie"] * 15 + ["A"] * 40 + ["zero"] * 50 + ["B"] * 40 \
        + ["tie"] * 30 + ["A"] * 5
    n = len(pattern)
    t = np.arange(n) / 30.0
    batch = _batch(t, np.ones(n, dtype=np.int64), np.ones(n, dtype=bool))
    probs = np.array([rows[name] for name in pattern])
    one = PoseTracker(_Classes())
    expected = one._update_loop(batch.t, batch.user, batch.tracked, probs)
    calls = []
    exact = vectorised._smooth_exact
    monkeypatch.setattr(vectorised, "_smooth_exact", lambda *a: calls.append(1) or exact(*a))
    got = PoseTracker(_Classes()).update_batch(batch, probs)
    assert _key(got) == _key(expected)
    assert [e.label for e in got] == ["UNKNOWN", "A", "UNKNOWN", "B"]
    for a, b in zip(got, expected, strict=True):
        assert a.confidence == pytest.approx(b.confidence, abs=1e-9)
    assert calls == []


@pytest.mark.parametrize("k", [1, 2, 3, 18])
def test_the_ranking_by_columns_is_the_ranking_by_rows(k):
    """The ranking on (k, m) columns (a running maximum) gives the best class (the first
    of ties), its value and the runner-up's (equal on ties) of the ranking on rows, with
    ties, zeros, infinities and missing values."""
    from poseapp.live._batch import _ranked, _ranked_columns

    rng = np.random.default_rng(k)
    s = rng.integers(0, 4, (500, k)) / 4.0  # many ties
    s[rng.random(s.shape) < 0.02] = -np.inf
    s[rng.random(s.shape) < 0.02] = np.inf
    for table in (s, np.where(rng.random(s.shape) < 0.01, np.nan, s)):
        want = _ranked(table)
        got = _ranked_columns(np.ascontiguousarray(table.T))
        for a, b in zip(got, want, strict=True):
            np.testing.assert_array_equal(a, b)
