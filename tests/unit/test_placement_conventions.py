"""Levelling a tilted sensor and recognising orientation conventions (simulated people)."""

from __future__ import annotations

import numpy as np
import pytest
from builders import PEOPLE

from poseapp.events import ALL_LABELS
from poseapp.learning.conventions import CONVENTIONS, check_convention, from_nite, normalise
from poseapp.learning.features import compute_features, feature_names
from poseapp.learning.placement import estimate_up, level, levelling_rotation, rotate
from poseapp.sim.recordings import simulate_batch
from poseapp.skeleton import FrameBatch


@pytest.fixture(scope="module")
def walking() -> FrameBatch:
    b = simulate_batch(PEOPLE[:1], ALL_LABELS[9:], 2.0, wander=True, seed=6)
    return b.select(b.tracked)


def tilt(angle_deg: float) -> np.ndarray:
    a = np.radians(angle_deg)
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


@pytest.mark.parametrize("angle", [-15.0, 12.0])
def test_a_tilted_sensor_is_levelled(walking, angle):
    seen = rotate(walking, tilt(angle))
    up, how = estimate_up(seen)
    assert how in ("floor", "body")
    err = np.degrees(np.arccos(np.clip(up @ tilt(angle)[:, 1], -1, 1)))
    assert err < 3.0, (how, err)
    levelled = level(seen)
    names = feature_names("body")
    thigh = names.index("thigh_horizontal")
    x0, x1 = compute_features("body", walking), compute_features("body", levelled)
    assert np.nanmedian(np.abs(x1[:, thigh] - x0[:, thigh])) < 0.05


def test_a_level_stream_stays_level_and_rotation_is_exact(walking):
    up, _ = estimate_up(walking)
    assert np.degrees(np.arccos(np.clip(up[1], -1, 1))) < 3.0
    r = levelling_rotation(tilt(20)[:, 1])
    np.testing.assert_allclose(r @ tilt(20)[:, 1], [0, 1, 0], atol=1e-12)
    assert estimate_up(walking.select(slice(0, 3)))[1] == "camera"  # too few frames


@pytest.mark.parametrize("name", sorted(CONVENTIONS))
def test_each_convention_is_recognised_and_fixed(walking, name):
    source = from_nite(walking, name)
    verdict = check_convention(source)
    assert verdict.convention == name and "\n" not in verdict.message
    fixed, _ = normalise(source)
    np.testing.assert_allclose(np.abs(np.einsum("nji,nji->nj", fixed.orient, walking.orient)),
                               1.0, atol=1e-6)  # the same rotations (q or -q)
    head = feature_names("body").index("head_turn")
    np.testing.assert_allclose(compute_features("body", fixed)[:, head],
                               compute_features("body", walking)[:, head], atol=1e-3)


def test_positions_only_and_nonsense_orientations(walking):
    bare = FrameBatch(t=walking.t, user=walking.user, pos=walking.pos, orient=None,
                      conf=walking.conf, labels=walking.labels)
    assert check_convention(bare).convention is None
    assert "positions only" in check_convention(bare).message
    noise = np.random.default_rng(0).normal(size=walking.orient.shape)
    junk = FrameBatch(t=walking.t, user=walking.user, pos=walking.pos,
                      orient=noise / np.linalg.norm(noise, axis=2, keepdims=True),
                      conf=walking.conf, labels=walking.labels)
    fixed, verdict = normalise(junk)
    assert verdict.convention is None and "no known convention" in verdict.message
    assert not fixed.has_orient.any()  # dropped rather than read the wrong way round
