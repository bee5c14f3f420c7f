"""``poseapp/live/_batch.py`` as the previous round (batch2, issue 14) left it: the smoothing
scan and the ranking on (m, k) rows of probabilities (today's module works on (k, m) columns).
Kept for bench/live_latency.py, which times the whole update_batch call the previous round's
way side by side with today's and checks that the events are the same. Not used by poseapp
itself."""

from __future__ import annotations

import bisect
import math
from typing import Any

import numpy as np

from poseapp.events import UNKNOWN, PoseEvent


class RowTable:
    """An (n, k) matrix held as a small table of distinct rows and each frame's row index
    (``table[index]``): the tree's node probabilities and the frames' nodes. Indexing it
    by frames gives those frames' rows, as indexing the matrix would."""

    def __init__(self, table: np.ndarray, index: np.ndarray) -> None:
        self.table = np.asarray(table, dtype=np.float64)
        self.index = np.asarray(index, dtype=np.intp)

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, rows: Any) -> np.ndarray:
        return self.table[self.index[rows]]

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        out = self.table[self.index]
        return out if dtype is None else out.astype(dtype, copy=False)


_MAX_STEP = 10.0  # -log q above which a frame starts a new scan (keeps exp() in range)
_MAX_DECAY = 600.0  # -log of the smallest decay within one piece of the scan (exp(600) ~ 1e260)
_CHUNK = 4096  # frames per piece of the scan and the ranking (their temporaries in cache)


def track_batch(tracker: Any, t: np.ndarray, users: np.ndarray, tracked: np.ndarray,
                probs: np.ndarray | RowTable) -> list[PoseEvent]:
    """Events of frames with non-decreasing times ``t`` (at or after every user's last)."""
    from poseapp.live.tracker import _UserState

    cfg = tracker.settings
    n = len(t)
    keyed: list[tuple[int, int, tuple[int, int], PoseEvent]] = []  # (frame, phase, order, ev)
    order = {u: (-1, i) for i, u in enumerate(tracker._users)}
    states: dict[int, _UserState] = dict(tracker._users)

    def first_after(index: int, last: float) -> int:
        """First frame after ``index`` whose time is more than lost_timeout past ``last``."""
        j = int(np.searchsorted(t, last + cfg.lost_timeout, side="right"))
        j = max(j, index + 1)
        while j > index + 1 and t[j - 1] - last > cfg.lost_timeout:
            j -= 1
        while j < n and not t[j] - last > cfg.lost_timeout:
            j += 1
        return j

    def forget(user: int, frame: int, phase: int) -> None:
        state = states.pop(user)
        if state.current is not None:
            keyed.append((frame, phase, order.get(user, (frame, 0)),
                          PoseEvent(t=float(t[frame]), user=user, label=None, confidence=0.0)))

    all_users, user_rows = _rows_by_user(users)
    for user in set(states) - set(all_users):  # not in this batch: may expire
        j = first_after(-1, states[user].last_t)
        if j < n:
            forget(user, j, 0)
    for user, rows in zip(all_users, user_rows, strict=True):  # rows: the frames, in order
        if user in states:
            j = first_after(-1, states[user].last_t)
            if j < rows[0]:
                forget(user, j, 0)
        flags = tracked[rows]
        edges = [0, *(np.flatnonzero(flags[1:] != flags[:-1]) + 1).tolist(), len(rows)]
        for r0, r1 in zip(edges[:-1], edges[1:], strict=True):
            if not flags[r0]:  # lost frames: the first one forgets the user
                if user in states:
                    forget(user, int(rows[r0]), 1)
                continue
            following = int(rows[r1]) if r1 < len(rows) else n
            run = rows[r0:r1]
            # lives: split where another user's frame comes lost_timeout after this one's
            gaps = np.flatnonzero(np.diff(t[run]) > cfg.lost_timeout).tolist()
            begin = 0
            for g in [*gaps, len(run) - 1]:
                nxt = int(run[g + 1]) if g + 1 < len(run) else following
                j = first_after(int(run[g]), float(t[run[g]]))
                if j >= nxt and g != len(run) - 1:
                    continue
                life = run[begin:g + 1]
                if user not in states:
                    order[user] = (int(life[0]), 0)
                _run_life(tracker, states, user, life, t, probs, keyed, order[user])
                if j < nxt:
                    forget(user, j, 0)
                begin = g + 1
    keyed.sort(key=lambda item: (item[0], item[1], item[2]))
    tracker._users = dict(sorted(states.items(), key=lambda item: order[item[0]]))
    tracker._expired_at = float("nan")
    return [item[3] for item in keyed]


_FEW_USERS = 16  # up to this many users, each one's frames are found by a comparison


def _rows_by_user(users: np.ndarray) -> tuple[list[int], list[np.ndarray]]:
    """The users in increasing order and each one's frame indices in frame order. A few
    users with small ids (the usual case): a count and one comparison per user, several
    times faster than a stable sort of the whole batch."""
    lo, hi = int(users.min()), int(users.max())
    if hi - lo < 1 << 16:
        present = (np.flatnonzero(np.bincount(users - lo)) + lo).tolist()
        if len(present) <= _FEW_USERS:
            return present, [np.flatnonzero(users == u) for u in present]
    found = np.unique(users)
    sort = np.argsort(users, kind="stable")
    bounds = np.searchsorted(users[sort], found, side="left").tolist() + [len(users)]
    return found.tolist(), [sort[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def _smooth(prev: np.ndarray | None, t: np.ndarray, p: np.ndarray, last_t: float,
            tau: float) -> np.ndarray:
    """Smoothed probabilities of consecutive frames of one user (prev: state before)."""
    m = len(t)
    if prev is None:  # a new state starts at the first frame's probabilities
        prev, p = p[0], p
        dt = np.concatenate(([0.0], np.diff(t)))
    else:
        dt = np.diff(np.concatenate(([last_t], t)))
    if tau == 0:
        out = p.copy()
        if (dt <= 0).any():  # no update at a repeated time: carry the last value
            keep = np.where(dt > 0, np.arange(m), -1)
            keep = np.maximum.accumulate(keep)
            out = np.where((keep >= 0)[:, None], p[np.maximum(keep, 0)], prev[None, :])
        return out
    lq = np.where(dt > 0, -dt / tau, 0.0)
    a = np.where(dt > 0, -np.expm1(lq), 0.0)
    out = np.empty_like(p)
    starts = [0] + (np.flatnonzero(lq < -_MAX_STEP)).tolist() + [m]
    state = np.asarray(prev, dtype=np.float64)
    for s0, s1 in zip(starts[:-1], starts[1:], strict=True):
        if s0 == s1:
            continue
        if lq[s0] < -_MAX_STEP:  # a long pause: this frame alone, then the scan
            state = state + a[s0] * (p[s0] - state)
            out[s0] = state
            s0 += 1
            if s0 == s1:
                continue
        state = _scan(state, lq[s0:s1], a[s0:s1], p[s0:s1], out[s0:s1])
    return out


def _scan(state: np.ndarray, lq: np.ndarray, a: np.ndarray, p: np.ndarray,
          out: np.ndarray) -> np.ndarray:
    """s_i = exp(lq_i) s_{i-1} + a_i p_i for lq_i in [-_MAX_STEP, 0]; writes ``out``,
    returns the last state. In pieces of at most _CHUNK frames (temporaries in cache) whose
    decay stays within exp(-_MAX_DECAY) (no overflow): within a piece the closed form
    s_i = D_i (s_0 + sum_{j <= i} a_j p_j / D_j), D_i = exp(lq_1 + ... + lq_i)."""
    m = len(p)
    fall = -np.cumsum(lq)  # non-decreasing: where each piece must end
    c0 = 0
    while c0 < m:
        base = fall[c0 - 1] if c0 else 0.0
        c1 = int(np.searchsorted(fall, base + _MAX_DECAY, side="right"))
        c1 = max(c0 + 1, min(c1, c0 + _CHUNK, m))
        decay = np.exp(np.cumsum(lq[c0:c1]))
        z = out[c0:c1]  # computed in place
        np.multiply(p[c0:c1], (a[c0:c1] / decay)[:, None], out=z)
        np.cumsum(z, axis=0, out=z)
        z += state
        z *= decay[:, None]
        state = z[-1].copy()
        c0 = c1
    return state


_NEAR = 1e-9  # verdicts this close to a threshold are recomputed with per-frame arithmetic


def _ranked(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per row: the best class, its value and the runner-up's value (ties: equal)."""
    n, k = s.shape
    top = np.argmax(s, axis=1)
    top_p = s[np.arange(n), top]
    if k < 2:
        return top, top_p, np.zeros(n)
    second = np.empty(n)
    rest = np.empty((min(n, _CHUNK), k))  # _CHUNK rows at a time: in cache
    for c0 in range(0, n, _CHUNK):
        c1 = min(n, c0 + _CHUNK)
        r = rest[: c1 - c0]
        np.copyto(r, s[c0:c1])
        r[np.arange(c1 - c0), top[c0:c1]] = -np.inf
        np.max(r, axis=1, out=second[c0:c1])
    return top, top_p, second


def _smooth_exact(prev: np.ndarray | None, t: np.ndarray, p: np.ndarray, last_t: float,
                  tau: float) -> np.ndarray:
    """The smoothing exactly as ``PoseTracker._step`` computes it, frame by frame."""
    out = np.empty_like(p)
    if prev is None:
        state, last, first = np.array(p[0], dtype=np.float64), float(t[0]), 1
        out[0] = state
    else:
        state, last, first = np.array(prev, dtype=np.float64), last_t, 0
    for i in range(first, len(t)):
        dt = float(t[i]) - last
        if dt > 0:
            alpha = 1.0 if tau == 0 else -math.expm1(-dt / tau)
            state += alpha * (p[i] - state)
            last = float(t[i])
        out[i] = state
    return out


def _run_life(tracker: Any, states: dict, user: int, rows: np.ndarray, t_all: np.ndarray,
              probs: np.ndarray | RowTable, keyed: list, key: tuple[int, int]) -> None:
    """Smoothing and hysteresis over one user's consecutive tracked frames (no expiry)."""
    from poseapp.live.tracker import _UserState

    cfg = tracker.settings
    t = t_all[rows]
    state = states.get(user)
    fresh = state is None
    p = probs[rows]
    if state is None:
        s = _smooth(None, t, p, 0.0, cfg.smoothing)
        state = _UserState(smoothed=p[0].copy(), last_t=float(t[0]))
        states[user] = state
    else:
        s = _smooth(state.smoothed, t, p, state.last_t, cfg.smoothing)
    top, top_p, second = _ranked(s)
    # A verdict that could turn on the last bits: confident or not; and, for a frame that
    # may be confident, the lead and the best class (a frame clearly not confident is
    # judged on its confidence alone: its ties, as at the zeros of untaught frames, do not
    # matter).
    maybe_confident = top_p > cfg.min_confidence - _NEAR
    near = ((np.abs(top_p - cfg.min_confidence) < _NEAR)
            | (maybe_confident & ((np.abs(top_p - second - cfg.margin) < _NEAR)
                                  | (top_p - second < _NEAR))))
    if near.any():  # then the per-frame arithmetic
        s = _smooth_exact(state.smoothed if fresh is False else None, t, p,
                          state.last_t, cfg.smoothing)
        top, top_p, second = _ranked(s)
    confident = top_p >= cfg.min_confidence
    lead = (top_p - second) >= cfg.margin
    code = np.where(confident, np.where(lead, top, -1), -2)
    change = np.flatnonzero(code[1:] != code[:-1]) + 1
    starts = [0, *change.tolist()]
    stops = [*starts[1:], len(code)]
    classes = tracker.classes
    times = t.tolist()  # plain floats: the same arithmetic as the per-frame path

    def emit(i: int, label: str) -> None:
        row = s[i]
        keyed.append((int(rows[i]), 1, key, PoseEvent(
            t=times[i], user=user, label=label, confidence=float(top_p[i]),
            probabilities=dict(zip(classes, row.tolist(), strict=True)))))

    def first(r0: int, r1: int, since: float, wait: float) -> int:
        """First frame of the run with ``t - since >= wait`` (times are sorted, so the test
        is monotone; the exact per-frame comparison), r1 if none."""
        return bisect.bisect_left(times, True, r0, r1, key=lambda v: v - since >= wait)

    # the hysteresis once per run of frames with one verdict (plain Python: a few per second)
    for r0, r1, c in zip(starts, stops, code[starts].tolist(), strict=True):
        if c == -2:  # not confident
            state.candidate = -1
            if state.unconfident_since is None:
                state.unconfident_since = times[r0]
            if state.current != UNKNOWN:
                hit = first(r0, r1, state.unconfident_since, cfg.unknown_after)
                if hit < r1:
                    state.current, state.current_index = UNKNOWN, -1
                    emit(hit, UNKNOWN)
            continue
        state.unconfident_since = None
        if c == -1 or c == state.current_index:
            state.candidate = -1
            continue
        if state.candidate != c:
            state.candidate, state.candidate_since = c, times[r0]
        hit = first(r0, r1, state.candidate_since, cfg.dwell)
        if hit < r1:
            state.current, state.current_index = classes[c], c
            state.candidate = -1
            emit(hit, state.current)
    state.smoothed = s[-1].copy()
    state.last_t = max(state.last_t, float(t[-1]))
    if math.isnan(state.last_t):  # pragma: no cover - times are finite
        state.last_t = float(t[-1])
