"""Live classifier: stable pose events from a stream with noise, a second user and losses."""

from __future__ import annotations

import numpy as np
import pytest
from builders import PEOPLE, RATE, scenario_frames
from sklearn.tree import DecisionTreeClassifier

from poseapp.events import ALL_LABELS, UNKNOWN
from poseapp.learning.features import needs_orientations
from poseapp.learning.tree import PoseModel
from poseapp.live.tracker import (
    IncompatibleStream,
    PoseTracker,
    ProbabilisticModel,
    TrackerSettings,
    check_stream,
    used_feature_names,
)
from poseapp.sim.recordings import simulate_batch
from poseapp.sim.simulator import BodySimulator
from poseapp.skeleton import JOINT_INDEX, JOINTS, N_JOINTS, Frame, FrameBatch

HAND = JOINT_INDEX["right_hand"]
POSES = ("STAND_TURNED_LEFT", "SIT_POINTING_FORWARD", "SIT_LOOKING_RIGHT", "STAND_POINTING_RIGHT",
         "SIT_TURNED_LEFT", "STAND_LOOKING_FORWARD")
_BASE = np.random.default_rng(7).normal(0, 0.3, size=(N_JOINTS, 3)) + [0.0, 1.0, 2.5]


def pose_frame(t: float, user: int, pose: str | None, rng, lost: bool = False) -> Frame:
    """A numpy-made skeleton whose right hand places it clearly in one of POSES."""
    pos = _BASE + rng.normal(0, 0.01, size=(N_JOINTS, 3))
    if pose is not None:
        pos[HAND] = [0.25 * POSES.index(pose), 1.4, 2.0] + rng.normal(0, 0.02, 3)
    rot = rng.normal(0, 0.2, size=(N_JOINTS, 4)) + [0, 0, 0, 1]
    conf = np.zeros(N_JOINTS) if lost else np.ones(N_JOINTS)
    return Frame(t, user, pos, rot / np.linalg.norm(rot, axis=1, keepdims=True), conf, pose)


class HandTreeModel:
    """Test adapter: a real scikit-learn decision tree over the flattened joint positions
    (a position-only model, which PoseModel's feature sets do not offer)."""

    feature_set = "test-positions"

    def __init__(self, seed: int = 0) -> None:
        rng = np.random.default_rng(seed)
        frames = [pose_frame(0.0, 1, p, rng) for p in POSES for _ in range(40)]
        batch = FrameBatch.from_frames(frames)
        self.tree = DecisionTreeClassifier(random_state=0).fit(self._x(batch.pos), batch.labels)
        self.classes_ = [str(c) for c in self.tree.classes_]

    @staticmethod
    def _x(pos: np.ndarray) -> np.ndarray:
        return pos.reshape(len(pos), -1)

    def used_feature_names(self) -> list[str]:
        return [f"{j}_pos_{a}" for j in JOINTS for a in "xyz"]

    def predict_proba(self, batch: FrameBatch) -> np.ndarray:
        return self.tree.predict_proba(self._x(batch.pos))

    def predict_proba_frame(self, frame: Frame) -> np.ndarray:
        return self.tree.predict_proba(frame.pos.reshape(1, -1))[0]


# --- the simulated scenario (H2's simulator, H5's PoseModel) ------------------------------

EXPECTED_EVENTS = [  # (user, label, earliest t, latest t)
    (1, "STAND_TURNED_LEFT", 0.35, 0.5),  # in the pose from the start: dwell 0.4 s
    (2, "STAND_POINTING_RIGHT", 3.4, 3.5),  # enters in the pose: dwell 0.4 s
    (1, "SIT_POINTING_FORWARD", 4.8, 6.2),  # sitting down takes ~1.4 s
    (2, None, 8.45, 8.55),  # last seen at 7.97 s, lost_timeout 0.5 s
    (1, UNKNOWN, 9.8, 10.4),  # nothing confident since ~9.1 s, unknown_after 1 s
    (1, "SIT_LOOKING_RIGHT", 11.4, 12.4),
    (1, None, 14.0, 14.0),  # the first tracking-lost frame
    (1, "STAND_TURNED_LEFT", 14.9, 15.6),  # re-found mid-transition to standing
]


def check_expected(events) -> None:
    got = [(e.user, e.label) for e in events]
    assert got == [(u, lab) for u, lab, _, _ in EXPECTED_EVENTS]
    for e, (_, _, lo, hi) in zip(events, EXPECTED_EVENTS, strict=True):
        assert lo <= e.t <= hi, (e.t, e.user, e.label, lo, hi)


@pytest.fixture(scope="module")
def model() -> HandTreeModel:
    return HandTreeModel()


def test_models_fit_the_protocol(model, pose_model):
    assert isinstance(model, ProbabilisticModel)
    assert isinstance(pose_model, ProbabilisticModel)


def test_scenario_gives_exactly_the_expected_events(pose_model):
    frames = scenario_frames()
    check_stream(pose_model, frames[0])
    tracker = PoseTracker(pose_model)
    events = []
    for frame in frames:
        events += tracker.update(frame)
    check_expected(events)
    pose_events = [e for e in events if e.label not in (None, UNKNOWN)]
    assert all(e.confidence >= 0.6 for e in pose_events)
    # a frame called untaught (here 3 mid-transition frames) counts as no pose: the smoothed
    # probabilities then sum to less than 1 for a while; without that they sum to 1
    assert all(0.6 <= sum(e.probabilities.values()) <= 1 + 1e-6 for e in pose_events)
    plain = PoseTracker(pose_model, TrackerSettings(reject_untaught=False))
    plain_events = [e for f in frames for e in plain.update(f)]
    check_expected(plain_events)
    assert all(abs(sum(e.probabilities.values()) - 1) < 1e-6 for e in plain_events
               if e.label not in (None, UNKNOWN))


def test_batch_update_gives_the_same_events(pose_model):
    frames = scenario_frames()
    one = PoseTracker(pose_model)
    expected = [e for f in frames for e in one.update(f)]
    batch = PoseTracker(pose_model)
    got = batch.update_batch(FrameBatch.from_frames(frames[:200]))
    got += batch.update_batch(FrameBatch.from_frames(frames[200:]))
    assert [(e.t, e.user, e.label) for e in got] == [(e.t, e.user, e.label) for e in expected]
    for a, b in zip(got, expected, strict=True):
        assert a.confidence == pytest.approx(b.confidence, abs=1e-9)


def test_without_hysteresis_the_same_stream_flickers(pose_model):
    """The stable-event machinery is what removes the noise bursts and unstable frames."""
    raw = TrackerSettings(smoothing=0.0, dwell=0.0, margin=0.0, unknown_after=0.0)
    tracker = PoseTracker(pose_model, raw)
    events = [e for f in scenario_frames() for e in tracker.update(f)]
    assert len(events) > 3 * len(EXPECTED_EVENTS)


def test_lost_and_expire_are_explicit(model):
    rng = np.random.default_rng(3)
    tracker = PoseTracker(model)
    for i in range(30):
        tracker.update(pose_frame(i / RATE, 4, "SIT_TURNED_LEFT", rng))
    assert tracker.users == {4: "SIT_TURNED_LEFT"}
    assert tracker.expire(1.2) == []  # last seen at 0.967 s: not yet 0.5 s ago
    (event,) = tracker.expire(1.5)
    assert (event.user, event.label) == (4, None)
    assert tracker.users == {} and tracker.lost(4, 2.0) == []


class ProbabilityFrames:
    """A model whose 'features' are the probabilities themselves, carried in the frame's
    head position (x = P(A), y = P(B)): it lets the tests set exact probabilities."""

    classes_ = ["A", "B"]
    feature_set = "test-probabilities"

    def used_feature_names(self) -> list[str]:
        return ["head_pos_x", "head_pos_y"]

    def predict_proba(self, batch: FrameBatch) -> np.ndarray:
        return batch.pos[:, 0, :2].copy()

    def predict_proba_frame(self, frame: Frame) -> np.ndarray:
        return frame.pos[0, :2].copy()


def prob_frame(t: float, p_a: float) -> Frame:
    pos = np.zeros((N_JOINTS, 3))
    pos[0, :2] = [p_a, 1.0 - p_a]
    return Frame(t, 1, pos, np.tile([0.0, 0, 0, 1], (N_JOINTS, 1)), np.ones(N_JOINTS))


def run_probs(settings: TrackerSettings, series):
    tracker = PoseTracker(ProbabilityFrames(), settings)
    return [(e.t, e.label) for t, p in series for e in tracker.update(prob_frame(t, p))]


def test_dwell_boundary_is_inclusive():
    cfg = TrackerSettings(smoothing=0.0, dwell=0.5)
    series = [(0.0, 0.9), (0.25, 0.9), (0.5, 0.9), (0.75, 0.9)]
    assert run_probs(cfg, series) == [(0.5, "A")]
    assert run_probs(cfg, series[:2]) == []


def test_margin_and_min_confidence_are_both_needed():
    # 0.58 vs 0.42: margin 0.16 is enough but 0.58 < min_confidence 0.6 -> nothing, then UNKNOWN
    cfg = TrackerSettings(smoothing=0.0, dwell=0.0, unknown_after=1.0)
    assert run_probs(cfg, [(0.0, 0.58), (0.5, 0.58), (1.0, 0.58)]) == [(1.0, UNKNOWN)]
    # 0.62 vs 0.38 with margin 0.3 -> confident but not clear: nothing announced, no UNKNOWN
    cfg = TrackerSettings(smoothing=0.0, dwell=0.0, margin=0.3)
    assert run_probs(cfg, [(0.0, 0.62), (1.0, 0.62), (2.0, 0.62)]) == []
    # the current pose is kept until another wins clearly
    cfg = TrackerSettings(smoothing=0.0, dwell=0.0, margin=0.3, unknown_after=5.0)
    assert run_probs(cfg, [(0.0, 0.9), (1.0, 0.4), (2.0, 0.36), (3.0, 0.3)]) == [
        (0.0, "A"), (3.0, "B")]


def test_smoothing_uses_a_time_constant():
    cfg = TrackerSettings(smoothing=0.5, dwell=0.0, margin=0.0, min_confidence=0.6)
    # from P(B)=1 to P(A)=1: s_A(t) = 1 - exp(-t / 0.5) reaches 0.6 at t = 0.458 s
    series = [(0.0, 0.0)] + [(i / 100, 1.0) for i in range(1, 100)]
    events = run_probs(cfg, series)
    assert events[0] == (0.0, "B")
    assert events[1][1] == "A" and abs(events[1][0] - 0.46) < 0.011


def test_settings_are_validated():
    with pytest.raises(ValueError, match="min_confidence"):
        TrackerSettings(min_confidence=1.5)
    with pytest.raises(ValueError, match="dwell"):
        TrackerSettings(dwell=-1)


@pytest.fixture(scope="module")
def orientation_model() -> PoseModel:
    batch = simulate_batch(PEOPLE[:1], ALL_LABELS[:3], seconds_per_pose=2.0, seed=2)
    return PoseModel("orientation", ccp_alpha=0.0).fit(batch)


def identity_frame() -> Frame:
    """A simulated frame from a source that records no orientations (all identity)."""
    f = BodySimulator(PEOPLE[0], 0, RATE).step()
    return Frame(f.t, f.user, f.pos, np.tile([0.0, 0, 0, 1], (N_JOINTS, 1)), f.conf)


def test_check_stream_refuses_missing_orientations(model, orientation_model, pose_model):
    with pytest.raises(IncompatibleStream, match="orientations"):
        check_stream(orientation_model, identity_frame())
    with pytest.raises(IncompatibleStream, match="orientations"):
        check_stream(orientation_model, FrameBatch.from_frames([identity_frame()] * 3))
    assert check_stream(orientation_model, BodySimulator(PEOPLE[0], 0, RATE).step()) is True
    lost = identity_frame()
    lost.conf[:] = 0.0
    assert check_stream(orientation_model, lost) is False  # a lost frame is not judged
    assert check_stream(orientation_model, FrameBatch.from_frames([lost])) is False
    check_stream(model, identity_frame())  # a position-only model does not need them
    # the body model is refused only if its tree really splits on orientation features
    used = used_feature_names(pose_model)
    assert used and set(used) <= set(pose_model.feature_names)
    if needs_orientations(used):
        with pytest.raises(IncompatibleStream, match="orientations"):
            check_stream(pose_model, identity_frame())
    else:
        check_stream(pose_model, identity_frame())


def test_check_stream_refuses_other_skeletons(model):
    f = identity_frame()
    with pytest.raises(IncompatibleStream, match="20-joint|shapes"):
        check_stream(model, Frame(0.0, 1, np.zeros((20, 3)), np.zeros((20, 4)), np.ones(20)))
    with pytest.raises(IncompatibleStream, match="joints"):
        check_stream(model, {"format": "poseapp-frames", "joints": ["head", "neck"]})
    check_stream(model, {"format": "poseapp-frames", "joints": list(JOINTS)})
    bad = Frame(0.0, 1, f.pos.copy(), f.orient, f.conf)
    bad.pos[3, 1] = np.nan
    with pytest.raises(IncompatibleStream, match="non-finite"):
        check_stream(model, bad)
