"""Untaught poses: is a frame far from everything that was taught?

A decision tree always answers with one of its classes, even for a pose it never saw. The
novelty model says when a frame is "none of the taught poses" (UNKNOWN).

:class:`PosePartsModel` (models of the ``body`` feature set, since poseapp 0.2, model file
novelty ``kind: "pose-parts"``) compares what a pose is made of, in degrees:

- ``torso_yaw``: where the torso faces (turned poses);
- ``head_yaw``: where the head looks against the torso (looking poses; from orientations,
  so not compared on a position-only stream; read from ``head_turn``, which saturates at
  ``HEAD_TURN_FULL_DEG``: a look beyond it reads as that);
- ``arm_yaw`` and ``arm_elevation`` of the raised arm, when it is raised (its elevation at
  least ``ARM_RAISED_DEG``; pointing poses), and whether it is raised at all;
- the direction of each thigh (sitting or standing).

Per taught class it keeps the teacher's own range of each part (5th to 95th percentile)
and widens it by what separates people taking the same pose (measured on simulated
people, BENCHMARKS.md): a turn, a look or a pointing direction is an *amount* that people
take to between half and twice the teacher's (``AMOUNT_RATIO``; the pose's main movement,
its largest yaw when that is at least ``MOVEMENT_DEG``, up to three times:
``MOVEMENT_OUTWARD_RATIO``). Away from neutral a range reaches that ratio times the
teacher's amount or ``MIN_TOLERANCE_DEG`` from neutral, whichever is further (not the
teacher's end plus a margin: a teacher whose forward leans 14 degrees aside does not make
a 38-degree turn forward); towards neutral an end within ``MIN_TOLERANCE_DEG`` of it widens
by that much. A pointing arm's
elevation varies by ``ELEVATION_TOLERANCE_DEG``; a thigh by ``THIGH_TOLERANCE_DEG``, and a
seated thigh's range also reaches up to ``SEATED_THIGH_TOP_DEG`` above the horizontal (people
sit on seats of every height; one teacher shows one: taught on a UTKinect person's chair,
CAD-60's subject on a low couch was 90 % rejected, 0 % now), its edge towards standing kept. Other
features (the resting arm, the elbows, the lean, the shins) are personal and not compared.
Where the torso faces is compared only when some taught pose is a direction: a class whose
median look or pointing yaw (both against the torso) is ``MOVEMENT_DEG`` or more, a class
turned that much whose label names a side (``STAND_TURNED_LEFT``, ``TURN_RIGHT``), or two
classes of one position (their thighs alike) whose median facings differ by that much.
Facing is measured against the sensor's line of sight, so for a vocabulary of sitting and
standing it says where the robot stands, not what the pose is (people sit on chairs set at
any angle to it); and one class's facing alone is not a turn: a teacher who sat turned 40
degrees to the sensor and stood facing it made every pose "directional" before, and other
people, facing the sensor otherwise, were rejected (one UTKinect person's sitting and
standing taught: 16.6 % of the nine others' rejected before, 3.4 % now; BENCHMARKS.md).
While the arm is raised the head is not compared either: people follow a pointing arm with
their head by very different amounts (20-90 % of the way in the simulator).

The arm is raised at ``ARM_RAISED_DEG`` or above, resting below ``ARM_RESTING_DEG``, and in
between its state is not compared (real people rest a hand on a knee or hold it a little
out there). A class holds the arm raised, resting, or both (each in at least
``ARM_MODE_SHARE`` of its frames: a label taught in several recordings, as CAD-60's standing
on the phone, at a whiteboard and still); a frame whose arm state the class never holds is
far from it, and a class that holds both does not judge the arm at all (its direction and
height are free there). Likewise a yaw range the teacher took from one side across neutral
and more than ``MIRROR_BEYOND_DEG`` to the other is not what the class is made of: it is
mirrored (people turn either way alike). These two rules are what a teacher's own frames
cannot tell for other people (one teacher, one sensor): without them a model taught on
CAD-60 subject 1 rejected 9-11 % of other people's plain sitting and standing seen by
another sensor (UTKinect); with them 0 % (BENCHMARKS.md).

A frame's score against a class is its largest excess beyond that widened range, as a
fraction of the widening (0 inside it; a raised arm where the class has none, or the other
way round, scores ``FAR``); its score is the smallest over the taught classes (the nearest
one, not only the one the tree chose). Frames scoring above ``threshold`` are untaught.

:class:`ClassSpreadModel` is the earlier model (per-class median and spread of every
feature, max-z against the class the tree chose, threshold from the training frames' own
scores): model files without ``kind`` still load with it, and models of the ``all`` and
``orientation`` feature sets (which have no body parts to compare) use it. It rejects
almost nothing (1.1 % of untaught frames, BENCHMARKS.md).

Both are plain arrays, stored as JSON in the model file.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from poseapp.learning.features import HEAD_TURN_FULL_DEG

#: Kinds of novelty model a model file may hold (``novelty.kind``; none: the class-spread one).
KINDS = ("class-spread", "pose-parts")

#: ClassSpreadModel: the threshold is this multiple of the training frames' 99.5th percentile.
THRESHOLD_FACTOR = 2.0
_QUANTILE = 99.5

# --- PosePartsModel's tolerances (degrees). Chosen on simulated teachers and people
# (bench/untaught.py, seeds apart from the ones reported); BENCHMARKS.md has the sweep.
#: A raised arm: elevation of the whole arm (shoulder to hand) at least this ...
ARM_RAISED_DEG = -30.0
#: ... a resting arm: below this; in between the arm's state is not compared (real people
#: rest a hand on the knee or hold the arms a little out at -45 to -30 degrees; the
#: simulator's resting arms stay below -40 and its pointing arms above -25). Model files
#: made before the band hold one gate, -40, for both.
ARM_RESTING_DEG = -40.0
#: People take a turn, a look or a pointing direction to between 1/ratio and ratio times
#: the teacher's amount.
AMOUNT_RATIO = 2.0
#: The movement that makes a pose (the class's largest yaw: a turn, a look, a pointing arm)
#: may go this many times the teacher's amount further: a teacher who turns 20 degrees and a
#: person who turns 57 take the same pose (the demo's teacher).
MOVEMENT_OUTWARD_RATIO = 3.0
#: Away from neutral a range reaches at least this far from neutral; towards neutral an end
#: within this of neutral widens by this much.
MIN_TOLERANCE_DEG = 22.0
#: A class's median yaw beyond this from neutral is a movement (a turn, a look, pointing
#: aside; the demo's weak teacher turns 16-23 degrees); within it the class is a forward
#: pose, with nothing to widen by ``MOVEMENT_OUTWARD_RATIO``: people's forward wobbles within
#: about 10 degrees.
MOVEMENT_DEG = 15.0
#: A pointing arm's elevation: this much either side of the teacher's range.
ELEVATION_TOLERANCE_DEG = 40.0
#: A thigh's direction: this many degrees beyond the teacher's own largest deviation.
THIGH_TOLERANCE_DEG = 25.0
#: A thigh whose direction is this far above the horizontal (or more) is seated (standing
#: thighs hang at -90 to -70, seated ones at -45 to +20).
SEATED_THIGH_DEG = -60.0
#: People sit on seats of every height: thighs from sloping down off a high chair (about -45
#: degrees) to knees above the hips on a low couch (about +20). One teacher shows one seat,
#: so a seated thigh's allowed cone reaches up to this elevation (``_seated_reach``).
SEATED_THIGH_TOP_DEG = 20.0
#: Frames scoring above this (a fraction of the widening) are untaught.
PARTS_THRESHOLD = 0.25
#: A class holds the arm raised (or resting) when at least this share of its frames do: a
#: class may have both (CAD-60's "standing" recordings: on the phone, at a whiteboard, still),
#: and then its arm is free: its direction and height are not compared either.
ARM_MODE_SHARE = 0.1
#: A yaw range the teacher took across neutral and more than this far to one side is not
#: what the class is made of (a person standing turned either way, at a whiteboard): it is
#: widened to the same amount on the other side, since people turn either way alike.
MIRROR_BEYOND_DEG = 30.0
#: The score of a raised arm against a class without one (and the other way round).
FAR = 5.0
_PERCENTILE = 5.0

#: The body features the parts are read from.
PART_FEATURES = ("torso_yaw", "head_turn", "raised_arm_yaw_rel_torso",
                 "raised_arm_elevation",
                 *(f"{side}_thigh_dir_{axis}" for side in ("left", "right")
                   for axis in ("right", "up", "forward")))
#: head_turn is sin(90 * yaw / HEAD_TURN_FULL_DEG) degrees: asin of it, times this, is the yaw.
_HEAD_DEG_PER_DEG = HEAD_TURN_FULL_DEG / 90.0
#: The angle parts, in the order of the interval arrays.
ANGLE_PARTS = ("torso_yaw", "head_yaw", "arm_yaw", "arm_elevation")
#: ``untaught`` takes a frame scoring this much below the threshold against its predicted
#: class alone as taught without scoring it against the others (scores from a matrix
#: product of another shape may differ in the last bits: of an angle near 0, 1e-6 degrees).
_SURE_MARGIN = 1e-4
#: ``PosePartsModel._boxes``: a thigh's cosine bound is raised by this (float32 dot
#: products of unit-size vectors are within 1e-6 of float64 ones), and a thigh vector whose
#: size is outside this range is not judged there (float32 squares could under/overflow).
_THIGH_COS_SLACK = 1e-5
_NORM_RANGE = (1e-15, 1e15)
#: Rows checked at once by ``PosePartsModel._inside_predicted`` (its temporaries stay cached).
_BOX_ROWS = 8192


@contextmanager
def _quiet_nan_statistics() -> Iterator[None]:
    """All-missing feature columns are expected (position-only sources): no warnings."""
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


def has_parts(names: Sequence[str]) -> bool:
    """Whether a feature table with these columns holds the body parts (``body`` set)."""
    return all(name in names for name in PART_FEATURES)


def fit_novelty(x: np.ndarray, y: np.ndarray, k: int, predicted: np.ndarray,
                names: Sequence[str], labels: Sequence[str] | None = None
                ) -> PosePartsModel | ClassSpreadModel:
    """The novelty model for a training table: pose parts when the features have them
    (``labels``: the classes' labels, which may name a direction: ``PosePartsModel.fit``)."""
    if has_parts(names):
        return PosePartsModel.fit(x, y, k, names, labels=labels)
    return ClassSpreadModel.fit(x, y, k, predicted)


def novelty_from_json(data: Any, k: int, names: Sequence[str]
                      ) -> PosePartsModel | ClassSpreadModel:
    """Rebuild a stored novelty model; ValueError saying what is wrong."""
    if not isinstance(data, dict):
        raise ValueError("the novelty model is not an object")
    kind = data.get("kind", "class-spread")
    if kind == "class-spread":
        return ClassSpreadModel.from_json(data, k, len(names))
    if kind == "pose-parts":
        if not has_parts(names):
            raise ValueError("the novelty model compares body parts, but the model's features "
                             "have none")
        return PosePartsModel.from_json(data, k, names)
    raise ValueError(f"unknown novelty model kind {kind!r} (made by a newer poseapp?): "
                     f"expected one of {', '.join(KINDS)}")


# --------------------------------------------------------------------------- pose parts
def _arm_state(elevation: float, raised_deg: float, resting_deg: float) -> float:
    """1.0 raised, 0.0 resting, NaN unknown (no arm, or between the two gates)."""
    if elevation >= raised_deg:
        return 1.0
    if elevation < resting_deg:
        return 0.0
    return math.nan


def _parts(x: np.ndarray, index: Sequence[int], raised_deg: float = ARM_RAISED_DEG,
           resting_deg: float = ARM_RESTING_DEG
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(angles (n, 4) degrees, arm raised (n,) float: 1, 0 or NaN, thighs (n, 2, 3))."""
    x = np.asarray(x, dtype=np.float64)
    cols = x[:, list(index)]
    with np.errstate(invalid="ignore"):
        head = np.degrees(np.arcsin(np.clip(cols[:, 1], -1.0, 1.0))) * _HEAD_DEG_PER_DEG
        elevation = cols[:, 3]
        raised = np.where(elevation >= raised_deg, 1.0,
                          np.where(elevation < resting_deg, 0.0, np.nan))
        arm_yaw = np.where(raised == 1.0, cols[:, 2], np.nan)
        arm_el = np.where(raised == 1.0, elevation, np.nan)
        head = np.where(elevation >= resting_deg, np.nan, head)  # it follows a raised arm
    angles = np.stack((cols[:, 0], head, arm_yaw, arm_el), axis=1)
    thighs = cols[:, 4:10].reshape(-1, 2, 3)
    return angles, raised, thighs


def _unit(v: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _main_part(angles: np.ndarray, raised_share: float) -> int:
    """The yaw part (0 torso, 1 head, 2 arm) a class moves most (the movement that makes the
    pose: a turn, a look, a pointing arm), or -1 when it has none (every median within
    MOVEMENT_DEG of neutral: a forward pose)."""
    with _quiet_nan_statistics():
        middle = np.abs(np.nanmedian(angles[:, :3], axis=0))
    if not raised_share >= ARM_MODE_SHARE:
        middle[2] = np.nan
    if not 1.0 - raised_share >= ARM_MODE_SHARE:
        middle[1] = np.nan
    middle = np.nan_to_num(middle, nan=-1.0)
    best = int(np.argmax(middle))
    return best if middle[best] >= MOVEMENT_DEG else -1


def names_a_side(label: str) -> bool:
    """Whether a label names a side: one of its words (split at ``_``) is LEFT or RIGHT."""
    return bool({"LEFT", "RIGHT"} & set(str(label).upper().split("_")))


def _seated_reach(ref: np.ndarray, allow: float) -> tuple[np.ndarray, float]:
    """A seated thigh's cone (unit ``ref`` in the body frame, ``allow`` degrees) widened up
    to ``SEATED_THIGH_TOP_DEG`` of elevation: the reference tilts up by half the shortfall
    and the allowance grows by as much, so the cone's lowest edge (towards standing) stays
    where the teacher's was. A thigh below ``SEATED_THIGH_DEG`` (standing) is unchanged."""
    elevation = math.degrees(math.asin(max(-1.0, min(1.0, float(ref[1])))))
    level = math.hypot(float(ref[0]), float(ref[2]))
    short = SEATED_THIGH_TOP_DEG - (elevation + allow)
    if elevation < SEATED_THIGH_DEG or short <= 0.0 or not level > 1e-9:
        return ref, allow
    up = math.radians(elevation + 0.5 * short)
    out = np.array([ref[0] / level * math.cos(up), math.sin(up), ref[2] / level * math.cos(up)])
    return out, allow + 0.5 * short


def _directional(moves: Sequence[int], lo: np.ndarray, facing: np.ndarray,
                 thigh: np.ndarray, thigh_allow: np.ndarray, named: Sequence[bool]) -> bool:
    """Whether some taught pose is a direction, so that where the torso faces is judged: a
    class whose main movement (``moves``, from ``_main_part``) is a look or a pointing arm
    that the class judges (``lo`` of that part known: both are against the torso, not the
    sensor), or a turn whose label names a side (``named``), or two classes of one
    position (each thigh within both classes' allowance of the other's: see
    ``_same_position``) whose median facings differ by ``MOVEMENT_DEG`` or more. A class's
    facing alone is not a direction: it is measured against the sensor's line of sight,
    and a teacher who sits turned 40 degrees to it and stands facing it (where the chair
    is) has taught sitting and standing, not a turn."""
    for c, main in enumerate(moves):
        if main in (1, 2) and not np.isnan(lo[c, main]):
            return True
        if main == 0 and named[c]:
            return True
    for c in range(len(moves)):
        for d in range(c + 1, len(moves)):
            if (abs(facing[c] - facing[d]) >= MOVEMENT_DEG
                    and _same_position(thigh[[c, d]], thigh_allow[[c, d]])):
                return True
    return False


def _same_position(thigh: np.ndarray, allow: np.ndarray) -> bool:
    """Whether two classes' thighs (``thigh`` (2, 2, 3) unit directions, NaN: unknown;
    ``allow`` (2, 2) degrees) hold one position: each thigh seen in both is within the
    smaller allowance of the other's direction (the thigh part accepts either class's thigh
    in both). A thigh not seen in one of them does not tell them apart."""
    for side in range(2):
        a, b = thigh[0, side], thigh[1, side]
        if np.isnan(a).any() or np.isnan(b).any():
            continue
        angle = math.degrees(math.acos(max(-1.0, min(1.0, float(a @ b)))))
        if angle > min(allow[0, side], allow[1, side]):
            return False
    return True


def _amount_interval(lo: float, hi: float, outward_ratio: float | None = None
                     ) -> tuple[float, float, float, float]:
    """Widen the teacher's range [lo, hi] of a signed amount (degrees from neutral). Away
    from neutral, an end goes to ``ratio`` times the teacher's amount (``outward_ratio``, if
    given) or to MIN_TOLERANCE_DEG from neutral, whichever is further. Towards neutral, an end more
    than MIN_TOLERANCE_DEG from it goes to 1/ratio of the amount; a nearer one widens by
    MIN_TOLERANCE_DEG."""
    out = AMOUNT_RATIO if outward_ratio is None else outward_ratio

    def widen(b: float, outward: bool) -> float:
        if outward:
            return max(MIN_TOLERANCE_DEG - abs(b), (out - 1.0) * abs(b))
        if abs(b) > MIN_TOLERANCE_DEG:
            return (1.0 - 1.0 / AMOUNT_RATIO) * abs(b)
        return MIN_TOLERANCE_DEG

    return lo, hi, widen(lo, lo < 0), widen(hi, hi > 0)


@dataclass
class PosePartsModel:
    """Per taught class, the widened range of each body part (see the module docstring)."""

    index: np.ndarray  # (10,) columns of PART_FEATURES in the feature table
    lo: np.ndarray  # (k, 4) the teacher's range of each angle part (NaN: not compared)
    hi: np.ndarray  # (k, 4)
    tol_lo: np.ndarray  # (k, 4) widening below lo, > 0
    tol_hi: np.ndarray  # (k, 4) widening above hi, > 0
    raised: np.ndarray  # (k,) share of the class's frames with the arm raised (NaN: unknown)
    thigh: np.ndarray  # (k, 2, 3) unit direction of each thigh (NaN: unknown)
    thigh_allow: np.ndarray  # (k, 2) degrees: the teacher's largest deviation + tolerance
    threshold: float = PARTS_THRESHOLD
    arm_raised_deg: float = ARM_RAISED_DEG
    arm_resting_deg: float = ARM_RESTING_DEG
    _cache: list[tuple] | None = field(default=None, init=False, repr=False, compare=False)

    kind = "pose-parts"

    @classmethod
    def fit(cls, x: np.ndarray, y: np.ndarray, k: int, names: Sequence[str],
            facing_alone: bool = False, labels: Sequence[str] | None = None,
            seated_reach: bool = True) -> PosePartsModel:
        """From training features ``x`` (columns ``names``) and class indices ``y``;
        ``labels`` (one per class, optional): a class whose label names a side (a word
        ``LEFT`` or ``RIGHT``: ``STAND_TURNED_LEFT``) and that faces ``MOVEMENT_DEG`` or more
        from the sensor was taught as a turn (``_directional``).
        ``facing_alone``: the rule before ``_directional`` (any class facing ``MOVEMENT_DEG``
        or more from the sensor is a direction), and ``seated_reach=False``: seated thighs
        not widened up to ``SEATED_THIGH_TOP_DEG`` (``_seated_reach``), both kept for
        bench/untaught.py's "before"."""
        index = np.array([list(names).index(n) for n in PART_FEATURES])
        angles, raised, thighs = _parts(x, index)
        y = np.asarray(y)
        lo = np.full((k, 4), np.nan)
        hi = np.full((k, 4), np.nan)
        tol_lo = np.full((k, 4), MIN_TOLERANCE_DEG)
        tol_hi = np.full((k, 4), MIN_TOLERANCE_DEG)
        up = np.full(k, np.nan)
        thigh = np.full((k, 2, 3), np.nan)
        thigh_allow = np.full((k, 2), 180.0)
        facing = np.full(k, np.nan)  # each class's median torso yaw
        moves = [-1] * k  # each class's main part (-1: none)
        for c in range(k):
            rows = y == c
            if not rows.any():
                continue
            with _quiet_nan_statistics():
                up[c] = np.nanmean(raised[rows])
                q = np.nanpercentile(angles[rows], [_PERCENTILE, 100 - _PERCENTILE], axis=0)
            main = _main_part(angles[rows], up[c])
            moves[c] = main
            with _quiet_nan_statistics():
                facing[c] = np.nanmedian(angles[rows, 0])
            arm_free = min(up[c], 1.0 - up[c]) >= ARM_MODE_SHARE
            for part in range(4):
                a, b = q[0, part], q[1, part]
                if np.isnan(a) or np.isnan(b):
                    continue
                if part >= 2 and (arm_free or not up[c] >= ARM_MODE_SHARE):
                    continue  # a free arm; or a few stray frames up do not make a pointing pose
                if part < 3 and a <= 0.0 <= b and max(-a, b) > MIRROR_BEYOND_DEG:
                    a, b = -max(-a, b), max(-a, b)  # either side alike
                if part == 1 and not 1.0 - up[c] >= ARM_MODE_SHARE:
                    continue  # (the head of frames with the arms down)
                if part == 3:
                    lo[c, part], hi[c, part] = a, b
                    tol_lo[c, part] = tol_hi[c, part] = ELEVATION_TOLERANCE_DEG
                else:
                    lo[c, part], hi[c, part], tol_lo[c, part], tol_hi[c, part] = \
                        _amount_interval(a, b, MOVEMENT_OUTWARD_RATIO if part == main else None)
            for side in range(2):
                v = thighs[rows, side]
                with _quiet_nan_statistics():
                    ref = _unit(np.nanmedian(v, axis=0))
                if np.isnan(ref).any():
                    continue
                dev = _angle(v, ref)
                dev = dev[np.isfinite(dev)]
                allow = float(np.percentile(dev, 100 - _PERCENTILE)) + THIGH_TOLERANCE_DEG
                if seated_reach:
                    ref, allow = _seated_reach(ref, allow)
                thigh[c, side], thigh_allow[c, side] = ref, allow
        named = [names_a_side(v) for v in labels] if labels is not None else [False] * k
        directional = any(m >= 0 for m in moves) if facing_alone else \
            _directional(moves, lo, facing, thigh, thigh_allow, named)
        if not directional:
            lo[:, 0] = hi[:, 0] = np.nan  # no taught pose is a direction: facing is placement
        return cls(index, lo, hi, tol_lo, tol_hi, up, thigh, thigh_allow)

    def class_scores(self, x: np.ndarray) -> np.ndarray:
        """(n, k): each frame's excess beyond each class's widened ranges (<= 0 inside)."""
        angles, raised, thighs = _parts(x, self.index, self.arm_raised_deg,
                                        self.arm_resting_deg)
        with np.errstate(invalid="ignore"):
            below = (self.lo[None] - angles[:, None]) / self.tol_lo[None]
            above = (angles[:, None] - self.hi[None]) / self.tol_hi[None]
            e = np.fmax(below, above) - 1.0  # beyond the widening; NaN: not compared
            score = np.nanmax(np.where(np.isnan(e), -np.inf, e), axis=2)
            share = self.raised[None]
            mismatch = ((raised[:, None] == 1.0) & (share < ARM_MODE_SHARE)) \
                | ((raised[:, None] == 0.0) & (1.0 - share < ARM_MODE_SHARE))
            score = np.where(mismatch, np.maximum(score, FAR), score)
            for side in range(2):
                dev = _angle_many(thighs[:, side], self.thigh[:, side])  # (n, k)
                t = (dev - self.thigh_allow[None, :, side]) / THIGH_TOLERANCE_DEG
                score = np.fmax(score, np.where(np.isnan(t), -np.inf, t))
        return score

    def score(self, x: np.ndarray, predicted: np.ndarray | None = None) -> np.ndarray:
        """Each frame's score against the nearest taught class (``predicted`` is unused:
        the nearest class, not only the tree's, decides)."""
        s = self.class_scores(x)
        if s.shape[1] == 0:
            return np.zeros(len(s))
        return np.maximum(s.min(axis=1), 0.0)

    def untaught(self, x: np.ndarray, predicted: np.ndarray | None = None) -> np.ndarray:
        """``score(x) > threshold``. With ``predicted`` (the tree's classes) each frame is
        first checked against its predicted class alone, like ``untaught_one``: a frame
        clearly inside it is taught; the others are checked against every class, and only
        those clearly inside none are scored (the batch path's cost; the same answers, as
        the nearest class decides either way). The checks (``_boxes``) compare the feature
        values themselves with bounds made from the classes' ranges, in float32, without
        computing an angle."""
        if predicted is None or len(self.lo) < 2 or not self.threshold >= 0.0:
            return self.score(x) > self.threshold  # (a negative threshold: every frame)
        x = np.asarray(x)
        n = len(x)
        predicted = np.asarray(predicted, dtype=np.intp).reshape(-1)
        if predicted.shape != (n,):
            raise ValueError(f"{len(predicted)} predicted classes for {n} frames")
        box = self._boxes()
        rest = np.flatnonzero(~self._inside_predicted(x, predicted, box))
        out = np.zeros(n, dtype=bool)
        if len(rest):
            rest = rest[~self._inside_any(x[rest], box)]
        if len(rest):
            out[rest] = self.score(x[rest]) > self.threshold
        return out

    def _boxes(self) -> dict[str, Any]:
        """Per class, bounds on the part feature values as the feature table holds them
        (``head_turn`` not turned into degrees, thighs not made unit) within which a frame
        scores at most ``threshold - _SURE_MARGIN`` against the class. A value is outside
        when below ``lo`` or above ``hi`` (NaN: not compared); the bounds are float32 that
        decide for a float32 value exactly as the float64 bounds would. A thigh ``v`` is
        inside when ``v . ref >= cos |v|``, ``cos`` the cosine of the allowed angle raised by
        ``_THIGH_COS_SLACK`` (float32 dot products of these vectors are within 1e-6)."""
        s = self.threshold - _SURE_MARGIN  # the score at the bounds
        with np.errstate(invalid="ignore"):
            lo = self.lo - (1.0 + s) * self.tol_lo  # (k, 4) degrees; NaN: not compared
            hi = self.hi + (1.0 + s) * self.tol_hi
            # the head's yaw is asin(head_turn) in degrees times _HEAD_DEG_PER_DEG: bounds
            # beyond +-90 asin-degrees hold every value (or none)
            a, b = lo[:, 1] / _HEAD_DEG_PER_DEG, hi[:, 1] / _HEAD_DEG_PER_DEG
            lo[:, 1] = np.where(a <= -90.0, -np.inf,
                                np.where(a > 90.0, 2.0, np.sin(np.radians(a))))
            hi[:, 1] = np.where(b >= 90.0, np.inf,
                                np.where(b < -90.0, -2.0, np.sin(np.radians(b))))
            allowed = self.thigh_allow + THIGH_TOLERANCE_DEG * s  # (k, 2) degrees
            known = ~np.isnan(self.thigh).any(axis=2)  # (k, 2)
            cos = np.where(allowed >= 180.0, -np.inf,
                           np.where(allowed < 0.0, np.inf,
                                    np.cos(np.radians(allowed)) + _THIGH_COS_SLACK))
            cos = np.where(known, cos, -np.inf)  # no reference: not compared
            ref = np.where(known[:, :, None], self.thigh, 0.0)
            no_raised = self.raised < ARM_MODE_SHARE  # (NaN: neither)
            no_resting = 1.0 - self.raised < ARM_MODE_SHARE
        return {"lo": _ceil32(lo.T), "hi": _floor32(hi.T),  # (4, k) each
                "ref": ref.transpose(1, 2, 0).astype(np.float32),  # (2, 3, k)
                "cos": _ceil32(cos.T),  # (2, k)
                "no_raised": no_raised, "no_resting": no_resting,
                "raised": _ceil32(np.array(self.arm_raised_deg)),
                "resting": _ceil32(np.array(self.arm_resting_deg))}

    def _inside_predicted(self, x: np.ndarray, predicted: np.ndarray,
                          box: dict[str, Any]) -> np.ndarray:
        """Which frames are surely taught: inside the ``_boxes`` of their predicted class, so
        that their score against it is at most the threshold (frames whose predicted class
        is not a class, or whose values are not float32 numbers, are not sure). In blocks of
        rows, so that a block's part columns stay in cache."""
        k = len(self.lo)
        index = self.index.tolist()
        sure = np.zeros(len(x), dtype=bool)
        for start in range(0, len(x), _BOX_ROWS):
            block = slice(start, start + _BOX_ROWS)
            xb, p = _as_float32(x[block]), predicted[block]
            if xb is None:
                continue  # (values that are not float32 ones: scored)
            valid = (p >= 0) & (p < k)
            if not valid.all():  # (not a class: not sure)
                rows = np.flatnonzero(valid)
                sure[start + rows] = self._inside_predicted(xb[rows], p[rows], box)
                continue
            cols = [xb[:, i] for i in index]
            np.logical_not(_outside(box, cols, lambda a, p=p: a.take(p, axis=-1)),
                           out=sure[block])
        return sure

    def _inside_any(self, x: np.ndarray, box: dict[str, Any]) -> np.ndarray:
        """Which frames are surely taught: inside the ``_boxes`` of some class."""
        inside = np.zeros(len(x), dtype=bool)
        rows = max(1, _BOX_ROWS // max(1, len(self.lo)))
        for start in range(0, len(x), rows):
            xb = _as_float32(x[start : start + rows])
            if xb is None:
                continue
            cols = [xb[:, i, None] for i in self.index.tolist()]
            inside[start : start + rows] = ~_outside(box, cols, lambda a: a).all(axis=1)
        return inside

    def untaught_one(self, x: Sequence[float], first: int = 0) -> bool:
        """``untaught`` of one feature row in plain Python (the live path: numpy's per-call
        cost dominates for one row). Class ``first`` (the tree's answer) is tried first and
        the search stops at the first class the frame fits, so a taught frame costs a few
        microseconds."""
        rows = self._rows()
        values = [float(x[i]) for i in self.index.tolist()]
        yaw, head_sin, arm_yaw, elevation = values[:4]
        if head_sin == head_sin:
            head_sin = math.degrees(math.asin(min(1.0, max(-1.0, head_sin)))) * _HEAD_DEG_PER_DEG
        raised = _arm_state(elevation, self.arm_raised_deg, self.arm_resting_deg)
        if elevation >= self.arm_resting_deg:
            head_sin = math.nan  # the head follows a raised arm by a personal amount
        if raised != 1.0:
            arm_yaw = elevation = math.nan
        angles = (yaw, head_sin, arm_yaw, elevation)
        thighs = (_unit3(values[4:7]), _unit3(values[7:10]))
        order = [first, *(c for c in range(len(rows)) if c != first)] \
            if 0 <= first < len(rows) else range(len(rows))
        for c in order:
            if self._score_one(rows[c], angles, raised, thighs) <= self.threshold:
                return False
        return bool(rows)

    def _score_one(self, row: tuple, angles: tuple, raised: float, thighs: tuple) -> float:
        lo, hi, tol_lo, tol_hi, up, refs, allow = row
        score = -math.inf
        for v, a, b, ta, tb in zip(angles, lo, hi, tol_lo, tol_hi, strict=True):
            if v == v and a == a:
                score = max(score, (a - v) / ta - 1.0, (v - b) / tb - 1.0)
        if (raised == 1.0 and up < ARM_MODE_SHARE) or (
                raised == 0.0 and 1.0 - up < ARM_MODE_SHARE):
            score = max(score, FAR)
        for t, ref, limit in zip(thighs, refs, allow, strict=True):
            if t is not None and ref[0] == ref[0]:
                dot = min(1.0, max(-1.0, t[0] * ref[0] + t[1] * ref[1] + t[2] * ref[2]))
                score = max(score, (math.degrees(math.acos(dot)) - limit) / THIGH_TOLERANCE_DEG)
        return max(score, 0.0)

    def _rows(self) -> list[tuple]:
        if self._cache is None:
            self._cache = [
                (tuple(self.lo[c].tolist()), tuple(self.hi[c].tolist()),
                 tuple(self.tol_lo[c].tolist()), tuple(self.tol_hi[c].tolist()),
                 float(self.raised[c]), tuple(tuple(r) for r in self.thigh[c].tolist()),
                 tuple(self.thigh_allow[c].tolist()))
                for c in range(len(self.lo))]
        return self._cache

    def to_json(self) -> dict[str, Any]:
        def clean(a: np.ndarray) -> list:
            return np.where(np.isnan(a), None, a).tolist()

        return {"kind": self.kind, "version": 1, "features": list(PART_FEATURES),
                "arm_raised_deg": self.arm_raised_deg, "arm_resting_deg": self.arm_resting_deg,
                "thigh_tolerance_deg": THIGH_TOLERANCE_DEG,
                "lo": clean(self.lo), "hi": clean(self.hi),
                "tol_lo": self.tol_lo.tolist(), "tol_hi": self.tol_hi.tolist(),
                "raised": clean(self.raised), "thigh": clean(self.thigh),
                "thigh_allow": self.thigh_allow.tolist(), "threshold": float(self.threshold)}

    @classmethod
    def from_json(cls, data: dict[str, Any], k: int, names: Sequence[str]) -> PosePartsModel:
        if data.get("version") != 1:
            raise ValueError(f"pose-parts novelty model version {data.get('version')!r} is not "
                             "supported (made by a newer poseapp?)")
        if data.get("features") != list(PART_FEATURES):
            raise ValueError("the novelty model reads other body features than this poseapp's")
        raised_deg = data.get("arm_raised_deg")
        resting_deg = data.get("arm_resting_deg", raised_deg)  # one gate before the band
        if (not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                    and math.isfinite(v) and -90.0 <= v <= 90.0
                    for v in (raised_deg, resting_deg))
                or resting_deg > raised_deg
                or data.get("thigh_tolerance_deg") != THIGH_TOLERANCE_DEG):
            raise ValueError("the novelty model was made with other part settings: retrain")

        def arr(key: str, shape: tuple[int, ...], nan_ok: bool) -> np.ndarray:
            raw = data.get(key)
            try:
                a = np.array(raw, dtype=np.float64) if raw is not None else None
            except (TypeError, ValueError, OverflowError):
                a = None
            if a is None or a.shape != shape:
                raise ValueError(f"the novelty model's {key!r} is not an array of shape {shape}")
            bad = np.isinf(a) if nan_ok else ~np.isfinite(a)
            if bad.any():
                raise ValueError(f"the novelty model's {key!r} holds a non-finite number")
            return a

        lo, hi = arr("lo", (k, 4), True), arr("hi", (k, 4), True)
        tol_lo, tol_hi = arr("tol_lo", (k, 4), False), arr("tol_hi", (k, 4), False)
        raised, thigh = arr("raised", (k,), True), arr("thigh", (k, 2, 3), True)
        thigh_allow = arr("thigh_allow", (k, 2), False)
        try:
            threshold = float(data.get("threshold"))
        except (TypeError, ValueError, OverflowError):
            raise ValueError("the novelty model's threshold is not a number") from None
        if ((tol_lo <= 0).any() or (tol_hi <= 0).any() or not np.isfinite(threshold)
                or threshold < 0 or (thigh_allow < 0).any()
                or ((raised < 0) | (raised > 1)).any()):
            raise ValueError("the novelty model's numbers are out of range (tolerances must be "
                             "positive)")
        index = np.array([list(names).index(n) for n in PART_FEATURES])
        return cls(index, lo, hi, tol_lo, tol_hi, raised, thigh, thigh_allow, threshold,
                   float(raised_deg), float(resting_deg))


def _outside(box: dict[str, Any], cols: list[np.ndarray], get: Any) -> np.ndarray:
    """Whether frames are outside classes' ``_boxes``: ``cols`` the 10 part columns (float32),
    ``get`` gives a per-class array (k,) (or (..., k)) for these frames: each frame's class
    (``take``), or every class (columns (m, 1) broadcast against (k,))."""
    lo, hi, ref, cos = box["lo"], box["hi"], box["ref"], box["cos"]
    yaw, head, arm_yaw, elevation = cols[:4]
    with np.errstate(invalid="ignore", over="ignore"):
        fail = (yaw < get(lo[0])) | (yaw > get(hi[0]))
        head = np.clip(head, -1.0, 1.0)
        head_out = (head < get(lo[1])) | (head > get(hi[1]))
        fail |= head_out & ~(elevation >= box["resting"])  # the head: arm not raised
        arm_out = (arm_yaw < get(lo[2])) | (arm_yaw > get(hi[2])) \
            | (elevation < get(lo[3])) | (elevation > get(hi[3])) | get(box["no_raised"])
        fail |= arm_out & (elevation >= box["raised"])  # the arm raised
        fail |= (elevation < box["resting"]) & get(box["no_resting"])
        for side in range(2):
            v0, v1, v2 = cols[4 + 3 * side : 7 + 3 * side]
            r = ref[side]
            dot = v0 * get(r[0]) + v1 * get(r[1]) + v2 * get(r[2])
            norm = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
            fail |= dot < get(cos[side]) * norm
            fail |= (norm < _NORM_RANGE[0]) | (norm > _NORM_RANGE[1])
    return fail


def _as_float32(x: np.ndarray) -> np.ndarray | None:
    """``x`` as float32 if its values are float32 ones (NaN included), else None."""
    if x.dtype == np.float32:
        return x
    with np.errstate(over="ignore", invalid="ignore"):
        x32 = x.astype(np.float32)
        return x32 if np.array_equal(x32.astype(x.dtype), x, equal_nan=True) else None


def _ceil32(a: np.ndarray) -> np.ndarray:
    """The smallest float32 at or above each value: for a float32 ``v``, ``v < ceil32(b)``
    exactly when ``v < b``, and ``v >= ceil32(b)`` when ``v >= b`` (NaN stays NaN)."""
    a = np.asarray(a, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        out = a.astype(np.float32)
        low = out.astype(np.float64) < a
    return np.where(low, np.nextafter(out, np.float32(np.inf)), out)


def _floor32(a: np.ndarray) -> np.ndarray:
    """The largest float32 at or below each value (``v > floor32(b)`` exactly when
    ``v > b``, for a float32 ``v``)."""
    return -_ceil32(-np.asarray(a, dtype=np.float64))


def _unit3(v: Sequence[float]) -> tuple[float, float, float] | None:
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if not n > 0.0:  # NaN or zero: not compared
        return None
    return v[0] / n, v[1] / n, v[2] / n


def _angle(v: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Degrees between the rows of ``v`` (n, 3) and ``ref`` (3,)."""
    with np.errstate(invalid="ignore"):
        return np.degrees(np.arccos(np.clip(_unit(v) @ ref, -1.0, 1.0)))


def _angle_many(v: np.ndarray, refs: np.ndarray) -> np.ndarray:
    """Degrees between the rows of ``v`` (n, 3) and each of ``refs`` (k, 3): (n, k)."""
    with np.errstate(invalid="ignore"):
        return np.degrees(np.arccos(np.clip(_unit(v) @ refs.T, -1.0, 1.0)))


# --------------------------------------------------------------------------- class spread
_SCORE_ROWS = 8192  # rows scored at once by ClassSpreadModel.score


@dataclass
class ClassSpreadModel:
    """Per-class robust centre (median) and spread (IQR / 1.349, at least a tenth of the
    feature's overall spread) of every feature; a frame's score is its largest distance
    from the centre of the class the tree gives it, in those spreads, over the features it
    has; above ``threshold`` (THRESHOLD_FACTOR x the training frames' 99.5th percentile
    score) it is untaught. The model of poseapp files before pose parts."""

    center: np.ndarray  # (k, d)
    scale: np.ndarray  # (k, d), > 0
    threshold: float

    kind = "class-spread"

    @classmethod
    def fit(cls, x: np.ndarray, y: np.ndarray, k: int, predicted: np.ndarray,
            factor: float = THRESHOLD_FACTOR) -> ClassSpreadModel:
        """From training features ``x``, class indices ``y`` and the tree's own answers."""
        x = np.asarray(x, dtype=np.float64)
        d = x.shape[1]
        with _quiet_nan_statistics():
            spread = np.nanstd if np.isnan(x).any() else np.std  # the same numbers, no copy
            overall = np.nan_to_num(spread(x, axis=0), nan=1.0)
        floor = np.maximum(0.1 * overall, 1e-6)
        center = np.zeros((k, d))
        scale = np.tile(floor, (k, 1))
        for c in range(k):
            rows = x[y == c]
            if len(rows) == 0:
                continue
            with _quiet_nan_statistics():
                # the same numbers; nanpercentile goes column by column in Python (0.4 s on
                # 100k frames x 120 features), percentile at once when nothing is missing
                quantiles = np.nanpercentile if np.isnan(rows).any() else np.percentile
                q1, med, q3 = quantiles(rows, [25, 50, 75], axis=0)
            center[c] = np.nan_to_num(med)
            scale[c] = np.maximum(np.nan_to_num((q3 - q1) / 1.349), floor)
        model = cls(center, scale, 1.0)
        own = model.score(x, predicted)
        own = own[np.isfinite(own)]
        base = float(np.percentile(own, _QUANTILE)) if len(own) else 1.0
        model.threshold = max(base, 1.0) * factor
        return model

    def score(self, x: np.ndarray, predicted: np.ndarray) -> np.ndarray:
        """Largest distance (in class spreads) of each row from its predicted class."""
        x = np.asarray(x)
        if not x.shape[1]:
            return np.zeros(len(x))
        out = np.empty(len(x))
        for start in range(0, len(x), _SCORE_ROWS):  # in blocks: the temporaries stay cached
            part = slice(start, start + _SCORE_ROWS)
            z = np.abs(x[part].astype(np.float64) - self.center[predicted[part]])
            z /= self.scale[predicted[part]]
            out[part] = np.where(np.isnan(z), 0.0, z).max(axis=1)
        return out

    def untaught(self, x: np.ndarray, predicted: np.ndarray) -> np.ndarray:
        return self.score(x, predicted) > self.threshold

    def to_json(self) -> dict[str, Any]:
        return {"kind": self.kind, "center": self.center.tolist(), "scale": self.scale.tolist(),
                "threshold": float(self.threshold)}

    @classmethod
    def from_json(cls, data: Any, k: int, d: int) -> ClassSpreadModel:
        """Validate and rebuild; ValueError saying what is wrong."""
        if not isinstance(data, dict):
            raise ValueError("the novelty model is not an object")
        try:
            center = np.array(data.get("center"), dtype=np.float64)
            scale = np.array(data.get("scale"), dtype=np.float64)
            threshold = float(data.get("threshold"))
        except (TypeError, ValueError, OverflowError):
            raise ValueError("the novelty model holds a value of the wrong type") from None
        if center.shape != (k, d) or scale.shape != (k, d):
            raise ValueError(f"the novelty model's arrays are not ({k}, {d})")
        if (not np.isfinite(center).all() or not np.isfinite(scale).all() or (scale <= 0).any()
                or not np.isfinite(threshold) or threshold <= 0):
            raise ValueError("the novelty model's numbers must be finite (spreads positive)")
        return cls(center, scale, threshold)


#: The name earlier poseapp code imported.
NoveltyModel = ClassSpreadModel
