"""Live classifier: per-frame class probabilities -> stable pose events per user.

Per user, the model's probabilities are smoothed (exponential moving average with a time
constant, so it behaves the same at any frame rate), and a hysteresis state machine turns
them into :class:`~poseapp.events.PoseEvent` s:

- a pose is announced when its smoothed probability is at least ``min_confidence`` and
  beats every other class (so in particular the current pose) by ``margin``, continuously
  for ``dwell`` seconds; the current pose is kept until another one wins that way;
- when no class reaches ``min_confidence`` for ``unknown_after`` seconds, ``UNKNOWN`` is
  announced;
- a user whose frame says tracking lost, or who has not been seen for ``lost_timeout``
  seconds (measured on the frame clock), is forgotten: a ``PoseEvent`` with ``label=None``
  is emitted if anything was announced for that user.

``update(frame)`` and ``update_batch(batch)`` give identical events; the batch form asks
the model for the whole batch's probabilities at once.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from poseapp.errors import InputError
from poseapp.events import UNKNOWN, PoseEvent
from poseapp.skeleton import JOINTS, N_JOINTS, TORSO, TRACKING_LOST_CONF, Frame, FrameBatch


@runtime_checkable
class ProbabilisticModel(Protocol):
    """What the tracker needs from a model (``poseapp.learning.model.PoseModel`` fits)."""

    classes_: Sequence[str]
    feature_set: str

    def predict_proba(self, batch: FrameBatch) -> np.ndarray: ...  # (n, k)

    def predict_proba_frame(self, frame: Frame) -> np.ndarray: ...  # (k,)


class IncompatibleStream(InputError):
    """The frame stream cannot give the features the model was trained on."""


@dataclass(frozen=True)
class TrackerSettings:
    """Smoothing and hysteresis of :class:`PoseTracker` (times in seconds).

    - ``smoothing`` (0.25): time constant of the moving average of the probabilities;
      0 disables smoothing.
    - ``min_confidence`` (0.6): smoothed probability a pose needs to be announced.
    - ``margin`` (0.15): lead it needs over every other class.
    - ``dwell`` (0.4): how long it must keep winning before it is announced.
    - ``unknown_after`` (1.0): how long nothing may be confident before UNKNOWN is announced.
    - ``lost_timeout`` (0.5): a user not seen for this long is forgotten (label None).
    - ``reject_untaught`` (True): frames the model calls untaught (far from every taught
      pose: ``PoseModel.untaught``) count as no pose at all, so UNKNOWN ("none of the
      taught poses") follows instead of the nearest taught pose.
    """

    smoothing: float = 0.25
    min_confidence: float = 0.6
    margin: float = 0.15
    dwell: float = 0.4
    unknown_after: float = 1.0
    lost_timeout: float = 0.5
    #: On by default: with 9 of 18 simulated poses taught, bench/untaught.py measures most
    #: untaught frames rejected and about 1 % of other people's taught frames (BENCHMARKS.md).
    #: ``poseapp recognize --no-reject-untaught`` turns it off.
    reject_untaught: bool = True

    def __post_init__(self) -> None:
        for name in ("smoothing", "margin", "dwell", "unknown_after", "lost_timeout"):
            if getattr(self, name) < 0:
                raise ValueError(f"TrackerSettings.{name} must be >= 0")
        if not 0.0 <= self.min_confidence <= 1.0:
            raise ValueError("TrackerSettings.min_confidence must be in [0, 1]")


def used_feature_names(model: Any) -> list[str]:
    """Features the model actually looks at: the tree's split features when it exposes its
    tree (``PoseModel.tree_``), else ``model.used_feature_names``, else its whole set."""
    used = getattr(model, "used_feature_names", None)
    if used is not None:
        return list(used() if callable(used) else used)
    names = getattr(model, "feature_names", None)
    tree = getattr(model, "tree_", None)
    if names is not None and tree is not None and hasattr(tree, "feature"):
        names = list(names() if callable(names) else names)
        splits = np.asarray(tree.feature)[~np.asarray(tree.is_leaf, dtype=bool)]
        return sorted({names[i] for i in splits.tolist()})
    try:
        from poseapp.learning.features import feature_names

        return feature_names(model.feature_set)
    except (ImportError, ValueError, AttributeError):
        return ["orient (unknown feature set)"]


def _uses_orientation(model: Any) -> bool:
    from poseapp.learning.features import needs_orientations

    return needs_orientations(used_feature_names(model))


def _refuse_positions_only(model: Any, why: str) -> None:
    raise IncompatibleStream(
        f"the model (feature set {getattr(model, 'feature_set', '?')!r}) needs joint "
        f"orientations, but {why}; use a model trained with --features body"
    )


def check_stream(model: Any, first: Frame | FrameBatch | Mapping[str, Any]) -> bool:
    """Refuse, with the reason, a stream that cannot produce the model's features.

    ``first`` is the first tracked frame (or a batch of the first frames, or a frame-file
    header dict). Frames whose tracking is lost say nothing about the stream and are not
    judged. Returns True when the stream was judged compatible, False when there was
    nothing to judge yet (a lost frame, an empty batch, a header: check again with the
    first tracked frame). Raises :class:`IncompatibleStream`.
    """
    if isinstance(first, Mapping):
        joints = first.get("joints")
        if joints is not None and list(joints) != list(JOINTS):
            raise IncompatibleStream(
                f"the stream's joints ({len(joints)}: {', '.join(map(str, joints[:4]))}...) are not "
                f"the model's {N_JOINTS} joints in OpenNI order"
            )
        sensor = first.get("sensor")
        if (isinstance(sensor, Mapping) and sensor.get("gives_orientations") is False
                and _uses_orientation(model)):
            _refuse_positions_only(model, "its header says the sensor gives none")
        return False
    if isinstance(first, FrameBatch):
        keep = first.tracked
        pos, orient, conf = first.pos[keep], first.orient[keep], first.conf[keep]
    else:
        orient = first.orient if first.orient is not None else np.full((N_JOINTS, 4), np.nan)
        pos, orient, conf = (np.asarray(a) for a in (first.pos, orient, first.conf))
        if pos.shape != (N_JOINTS, 3) or orient.shape != (N_JOINTS, 4) or conf.shape != (N_JOINTS,):
            raise IncompatibleStream(
                f"frame shapes pos {pos.shape}, orient {orient.shape}, conf {conf.shape} do not "
                f"match the {N_JOINTS}-joint skeleton the model expects"
            )
        if conf[TORSO] <= TRACKING_LOST_CONF:
            return False
        pos, orient, conf = pos[None], orient[None], conf[None]
    if len(pos) == 0:
        return False
    seen = conf > 0
    oriented = ~np.isnan(orient[..., 3]).all(axis=1)  # position-only frames: all NaN
    if not np.isfinite(pos[seen]).all() or not np.isfinite(orient[oriented][seen[oriented]]).all():
        raise IncompatibleStream("the stream has non-finite joint positions or orientations")
    if _uses_orientation(model):
        if not oriented.any():
            _refuse_positions_only(model, "this stream gives positions only")
        identity = np.isclose(np.abs(orient[..., 3]), 1.0) & np.isclose(orient[..., :3], 0).all(-1)
        if identity.all():
            _refuse_positions_only(
                model, "every orientation in this stream is the identity (the source records none)")
    return True


def _runner_up(s: np.ndarray, top: int) -> float:
    """The largest value of ``s`` other than ``s[top]``."""
    if len(s) < 2:
        return 0.0
    kept = s[top]
    s[top] = -np.inf
    second = float(s.max())
    s[top] = kept
    return second


@dataclass
class _UserState:
    smoothed: np.ndarray
    last_t: float
    current: str | None = None  # announced label, UNKNOWN, or None (nothing yet)
    current_index: int = -1  # column of ``current`` in the model's classes, -1 if none
    candidate: int = -1
    candidate_since: float = 0.0
    unconfident_since: float | None = None


@dataclass
class PoseTracker:
    """Classify every frame of every tracked user and emit stable pose events."""

    model: Any
    settings: TrackerSettings = field(default_factory=TrackerSettings)
    _users: dict[int, _UserState] = field(default_factory=dict, init=False, repr=False)
    _expired_at: float = field(default=float("nan"), init=False, repr=False)

    def __post_init__(self) -> None:
        self.classes: tuple[str, ...] = tuple(str(c) for c in self.model.classes_)
        if len(self.classes) < 1:
            raise ValueError("the model has no classes")
        # models that recognise untaught poses give them all-zero probabilities: UNKNOWN
        self._reject = self.settings.reject_untaught and hasattr(self.model, "predict_proba_live")

    @property
    def users(self) -> dict[int, str | None]:
        """Users currently tracked and their announced state (None: nothing yet)."""
        return {u: s.current for u, s in self._users.items()}

    def smoothed(self) -> dict[int, dict[str, float]]:
        """Per tracked user, the smoothed probability of every class (live confidence bars)."""
        return {u: dict(zip(self.classes, s.smoothed.tolist(), strict=True))
                for u, s in self._users.items()}

    def update(self, frame: Frame) -> list[PoseEvent]:
        """Events caused by one frame (possibly none)."""
        events = self.expire(frame.t, keep=frame.user)
        if frame.conf[TORSO] <= TRACKING_LOST_CONF:
            events += self.lost(frame.user, frame.t)
            return events
        if self._reject:
            probs = self.model.predict_proba_frame(frame, reject_untaught=True)
        else:
            probs = self.model.predict_proba_frame(frame)
        probs = np.asarray(probs, dtype=np.float64)
        event = self._step(frame.user, frame.t, probs)
        if event is not None:
            events.append(event)
        return events

    def update_batch(self, batch: FrameBatch, probs: np.ndarray | None = None
                     ) -> list[PoseEvent]:
        """Events of a whole batch (in frame order), the same as ``update`` frame by frame.

        ``probs`` (n, k) are the model's probabilities if the caller has them (untracked
        rows are ignored). Frames in time order take the vectorised path (smoothing as a
        blocked scan, the hysteresis per run of frames rather than per frame); frames out of
        time order take the per-frame loop.
        """
        if len(batch) == 0:
            return []
        from poseapp.live._batch import track_batch

        tracked = np.asarray(batch.tracked, dtype=bool)
        if probs is None:
            probs = self._probabilities(batch, tracked)
        else:
            probs = np.asarray(probs, dtype=np.float64)
        times = np.asarray(batch.t, dtype=np.float64)
        users = np.asarray(batch.user)
        in_order = bool((np.diff(times) >= 0).all())
        if in_order and self._users:
            in_order = times[0] >= max(s.last_t for s in self._users.values())
        if not in_order:
            return self._update_loop(times, users, tracked, probs)
        return track_batch(self, times, users, tracked, probs)

    def _probabilities(self, batch: FrameBatch, tracked: np.ndarray) -> Any:
        """The model's probabilities of the tracked frames (untracked rows: zeros): an (n, k)
        array, or a ``RowTable`` when the model gives a table of rows (``predict_rows``:
        the tree's nodes) and each frame's row, which spares the (n, k) matrix."""
        from poseapp.live._batch import RowTable

        k = len(self.classes)
        rows_of = getattr(self.model, "predict_rows", None)
        if rows_of is not None:
            if tracked.all():  # the usual case: no copy of the batch
                return RowTable(*rows_of(batch, reject_untaught=self._reject))
            table = np.zeros((1, k))
            index = np.zeros(len(batch), dtype=np.intp)
            if tracked.any():
                table, rows = rows_of(batch.select(tracked), reject_untaught=self._reject)
                table = np.vstack((table, np.zeros((1, k))))
                index[:] = len(table) - 1
                index[tracked] = rows
            return RowTable(table, index)
        live = self.model.predict_proba_live if self._reject else self.model.predict_proba
        if tracked.all():
            return np.asarray(live(batch), dtype=np.float64)
        probs = np.zeros((len(batch), k))
        if tracked.any():
            probs[tracked] = live(batch.select(tracked))
        return probs

    def _update_loop(self, times: np.ndarray, users: np.ndarray, tracked: np.ndarray,
                     probs: np.ndarray) -> list[PoseEvent]:
        """The per-frame path over a batch (reference semantics; any time order)."""
        events: list[PoseEvent] = []
        for i, (t, user) in enumerate(zip(times.tolist(), users.tolist(), strict=True)):
            events += self.expire(t, keep=user)
            if not tracked[i]:
                events += self.lost(user, t)
                continue
            event = self._step(user, t, probs[i])
            if event is not None:
                events.append(event)
        return events

    def lost(self, user: int, t: float) -> list[PoseEvent]:
        """Forget ``user``; a label-None event if something had been announced for them."""
        state = self._users.pop(user, None)
        if state is None or state.current is None:
            return []
        return [PoseEvent(t=t, user=user, label=None, confidence=0.0)]

    def expire(self, now: float, keep: int | None = None) -> list[PoseEvent]:
        """Forget users not seen for ``lost_timeout`` seconds before ``now``."""
        if now == self._expired_at or len(self._users) <= (keep in self._users):
            return []
        self._expired_at = now
        timeout = self.settings.lost_timeout
        stale = [u for u, s in self._users.items() if u != keep and now - s.last_t > timeout]
        events: list[PoseEvent] = []
        for user in stale:
            events += self.lost(user, now)
        return events

    def _step(self, user: int, t: float, probs: np.ndarray) -> PoseEvent | None:
        cfg = self.settings
        state = self._users.get(user)
        if state is None:
            state = _UserState(smoothed=np.array(probs, dtype=np.float64), last_t=t)
            self._users[user] = state
        else:
            dt = t - state.last_t
            if dt > 0:
                alpha = 1.0 if cfg.smoothing == 0 else -math.expm1(-dt / cfg.smoothing)
                state.smoothed += alpha * (probs - state.smoothed)
                state.last_t = t
        s = state.smoothed
        top = int(s.argmax())
        top_p = float(s[top])

        if top_p >= cfg.min_confidence:
            state.unconfident_since = None
            if top != state.current_index and top_p - _runner_up(s, top) >= cfg.margin:
                if state.candidate != top:
                    state.candidate, state.candidate_since = top, t
                if t - state.candidate_since >= cfg.dwell:
                    state.current, state.current_index = self.classes[top], top
                    state.candidate = -1
                    return self._event(t, user, state.current, top_p, s)
            else:
                state.candidate = -1
            return None

        state.candidate = -1
        if state.unconfident_since is None:
            state.unconfident_since = t
        if state.current != UNKNOWN and t - state.unconfident_since >= cfg.unknown_after:
            state.current, state.current_index = UNKNOWN, -1
            return self._event(t, user, UNKNOWN, top_p, s)
        return None

    def _event(self, t: float, user: int, label: str, confidence: float, s: np.ndarray):
        probabilities = {c: float(p) for c, p in zip(self.classes, s, strict=True)}
        return PoseEvent(t=t, user=user, label=label, confidence=confidence,
                         probabilities=probabilities)
