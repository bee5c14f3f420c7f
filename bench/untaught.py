"""Untaught poses: 9 of the 18 simulator poses taught by one person, all 18 shown by others.

For each 9/9 split (the alternate labels, STAND taught / SIT shown, and random splits with
fixed seeds) and each simulated teacher, trains a model the way ``poseapp train`` does
(``PoseModel().fit``) on the teacher's 9 poses and shows it other people doing all 18.
Reports the fraction of untaught frames rejected ("none of the taught poses", UNKNOWN) and
of the taught frames of other people wrongly rejected, per split and per untaught pose, at
the default threshold and a few others. Targets (issue 11): >= 90 % and <= 2 %.

Frames of a pose that is the same body pose as a taught one (TURNED_FORWARD and
LOOKING_FORWARD of one position) cannot be told from it; they are counted apart ("same
body pose") and not as untaught.

The tolerances were chosen on teachers of seeds 100-104 and people of seed 900; the
defaults here are other seeds.

``--real`` also reports, on real recordings (../shared/data), how many frames a model taught
on CAD-60 subject 1 (sit / stand, as bench/cross_sensor.py teaches it) rejects of its own and
of UTKinect's 10 people, per UTKinect action, and how many of nine UTKinect people's plain
sitting / standing a model taught on the tenth's rejects (a narrow teacher: about 50 frames;
a few minutes: every file is converted with the CLI).

Also: random vocabularies of 2-4 taught poses (where the facing rules differ), and the narrow
real teacher with only the first 5 or 10 frames of each pose (do few frames matter?).

"before" (every figure, in the same run): the rule before for when the torso's facing is
judged (``PosePartsModel.fit(..., facing_alone=True)``: any class facing 15 degrees or more
from the sensor made the vocabulary directional; now a look, a pointing arm, a turn named
LEFT / RIGHT, or two classes of one position facing differently do), and seated thighs not
widened up to a low couch's (``seated_reach=False``).

Run: python bench/untaught.py [--teachers 3] [--seconds 10] [--people 6] [--random-splits 4]
     [--real]
"""

from __future__ import annotations

import argparse
import copy
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from poseapp.events import ALL_LABELS  # noqa: E402
from poseapp.learning.model_selection import SAME_BODY_POSE  # noqa: E402
from poseapp.learning.novelty import PosePartsModel  # noqa: E402
from poseapp.learning.tree import PoseModel  # noqa: E402
from poseapp.sim.people import random_people  # noqa: E402
from poseapp.sim.recordings import simulate_batch  # noqa: E402

THRESHOLDS = (0.0, 0.25, 0.5, 1.0)


#: What subject 1 does in each of bench/cross_sensor.py's STAND + SIT recordings.
CAD60_WHAT = ("STAND still", "STAND on the phone", "STAND at a whiteboard",
              "SIT talking on a couch", "SIT relaxing on a couch", "SIT at a computer")


def labelled(batch):
    return batch.select(batch.tracked & np.array([v is not None for v in batch.labels]))


#: Not a 9/9 split and not pooled: a vocabulary with no direction in it, where the torso's
#: facing is not judged (learning/novelty.py), so the untaught turns it lets through are shown.
FORWARD_ONLY = ("forward poses only (6 taught, not pooled)",
                [lab for lab in ALL_LABELS if lab.endswith("_FORWARD")])


def splits(random_splits: int) -> list[tuple[str, list[str]]]:
    out = [("alternate", list(ALL_LABELS[::2])),
           ("STAND taught, SIT shown", [lab for lab in ALL_LABELS if lab.startswith("STAND")])]
    for seed in range(1, random_splits + 1):
        rng = np.random.default_rng(seed)
        out.append((f"random seed {seed}",
                    sorted(rng.choice(np.array(ALL_LABELS), 9, replace=False).tolist())))
    return out


def before(model: PoseModel, batch, unnamed: bool = False) -> PoseModel:
    """``model`` (trained on ``batch``) with its pose-parts model refitted by the rule
    before (``facing_alone``): the "before" figures; ``unnamed``: by today's rule, but as
    if no label named a side (a vocabulary of the user's own words)."""
    if not isinstance(model.novelty_, PosePartsModel):
        return model
    index = {c: i for i, c in enumerate(model.classes_)}
    y = np.array([index[v] for v in batch.labels])
    old = copy.copy(model)
    old.novelty_ = PosePartsModel.fit(model.features(batch), y, len(index),
                                      model.feature_names, facing_alone=not unnamed,
                                      seated_reach=unnamed)
    return old


def small_vocabularies(recordings, others, truth, sizes=(2, 3, 4), count=8, seed=11) -> None:
    """Random vocabularies of 2-4 taught poses: where the rules for facing differ (one
    turned class, the other position forward: only the label's side says it is a turn)."""
    rng = np.random.default_rng(seed)
    tally = np.zeros((3, 4))
    differ = 0
    for size in sizes:
        for _ in range(count):
            taught = sorted(rng.choice(np.array(ALL_LABELS), size, replace=False).tolist())
            is_taught = np.isin(truth, taught)
            untaught = ~is_taught & ~np.array([same_as_taught(v, taught) for v in truth])
            for train in recordings[:3]:
                part = train.select(np.isin(train.labels.astype(str), taught))
                model = PoseModel().fit(part)
                x = model.features(others)
                rows = [m.untaught(x) for m in (model, before(model, part),
                                                 before(model, part, unnamed=True))]
                differ += int(any((r != rows[0]).any() for r in rows[1:]))
                for k, r in enumerate(rows):
                    tally[k] += [r[untaught].sum(), untaught.sum(), r[is_taught].sum(),
                                 is_taught.sum()]
    cells = [f"{share(t[:2])} | {share(t[2:])} %" for t in tally]
    print(f"\nsmall vocabularies ({', '.join(map(str, sizes))} poses, {count} random each, "
          f"seed {seed}, {min(3, len(recordings))} teachers): untaught | taught rejected "
          f"{cells[0]}; before {cells[1]}; no label naming a side {cells[2]} "
          f"({differ} models of {len(sizes) * count * min(3, len(recordings))} differ)")


def same_as_taught(label: str, taught: list[str]) -> bool:
    return any(label in pair and (set(pair) - {label}) <= set(taught) for pair in SAME_BODY_POSE)


def share(pair) -> str:
    return f"{100 * pair[0] / pair[1]:.1f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--teachers", type=int, default=3)
    parser.add_argument("--teacher-seed", type=int, default=200)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--people", type=int, default=6)
    parser.add_argument("--people-seed", type=int, default=901)
    parser.add_argument("--random-splits", type=int, default=4)
    parser.add_argument("--real", action="store_true",
                        help="also the CAD-60 -> UTKinect check on real recordings")
    args = parser.parse_args()
    start = time.perf_counter()
    others = labelled(simulate_batch(random_people(args.people, seed=args.people_seed),
                                     ALL_LABELS, 3.0, wander=True, seed=args.people_seed))
    truth = others.labels.astype(str)
    recordings = []
    for i in range(args.teachers):
        seed = args.teacher_seed + i
        recordings.append(labelled(simulate_batch(random_people(1, seed=seed), ALL_LABELS,
                                                  args.seconds, wander=True, seed=seed)))
    print(f"{args.teachers} teachers (seeds {args.teacher_seed}-"
          f"{args.teacher_seed + args.teachers - 1}, {args.seconds:g} s a pose), "
          f"{args.people} other people (seed {args.people_seed}, {len(others)} frames)")
    print("rejected at threshold " + " / ".join(f"{t:g}" for t in THRESHOLDS)
          + " (default first in brackets): untaught frames | taught frames of other people")
    pooled = np.zeros((len(THRESHOLDS), 4))
    pooled_before = np.zeros(4)
    for name, taught in [*splits(args.random_splits), FORWARD_ONLY]:
        is_taught = np.isin(truth, taught)
        same = np.array([same_as_taught(lab, taught) for lab in truth])
        untaught = ~is_taught & ~same
        tally = np.zeros((len(THRESHOLDS), 4))
        per_pose: dict[str, list[int]] = {}
        default = None
        per_teacher = []
        tally_before = np.zeros(4)
        for train in recordings:
            use = np.isin(train.labels.astype(str), taught)
            model = PoseModel().fit(train.select(use))
            x = model.features(others)
            novelty = model.novelty_
            rejected = model.untaught(x)
            old = before(model, train.select(use)).untaught(x)
            tally_before += [old[untaught].sum(), untaught.sum(), old[is_taught].sum(),
                             is_taught.sum()]
            default = getattr(novelty, "threshold", None)
            if isinstance(novelty, PosePartsModel):
                score = novelty.score(x)
                table = [score > t for t in THRESHOLDS]
            else:
                table = [rejected] * len(THRESHOLDS)
            per_teacher.append((100 * rejected[untaught].mean(), 100 * rejected[is_taught].mean()))
            for k, r in enumerate(table):
                tally[k] += [r[untaught].sum(), untaught.sum(), r[is_taught].sum(),
                             is_taught.sum()]
            for label in ALL_LABELS:
                m = truth == label
                cell = per_pose.setdefault(label, [0, 0])
                cell[0] += int(rejected[m].sum())
                cell[1] += int(m.sum())
        if name != FORWARD_ONLY[0]:
            pooled += tally
            pooled_before += tally_before
        cells = " / ".join(f"{100 * a / b:5.1f}" for a, b, _, _ in tally)
        cells_t = " / ".join(f"{100 * c / d:4.1f}" for _, _, c, d in tally)
        print(f"\n{name} (threshold {default:g}): untaught {cells} % | taught {cells_t} %"
              f"  (before: {share(tally_before[:2])} | {share(tally_before[2:])} %)")
        if len(per_teacher) > 1:
            u, t = np.array(per_teacher).T
            print(f"  per teacher: untaught {u.min():.1f}-{u.max():.1f} %, taught "
                  f"{t.min():.1f}-{t.max():.1f} %")
        print("  taught:   " + ", ".join(
            f"{lab} {100 * per_pose[lab][0] / per_pose[lab][1]:.1f}" for lab in taught))
        print("  untaught: " + ", ".join(
            f"{lab} {100 * per_pose[lab][0] / per_pose[lab][1]:.0f}" for lab in ALL_LABELS
            if lab not in taught and not same_as_taught(lab, taught)))
        twins = [lab for lab in ALL_LABELS if lab not in taught and same_as_taught(lab, taught)]
        if twins:
            print("  same body pose as a taught one (not counted): " + ", ".join(
                f"{lab} {100 * per_pose[lab][0] / per_pose[lab][1]:.0f}" for lab in twins))
    cells = " / ".join(f"{100 * a / b:5.1f}" for a, b, _, _ in pooled)
    cells_t = " / ".join(f"{100 * c / d:4.1f}" for _, _, c, d in pooled)
    print(f"\nall splits: untaught {cells} % | taught {cells_t} %  (targets >= 90 % | <= 2 %)"
          f"  (before: {share(pooled_before[:2])} | {share(pooled_before[2:])} %)")
    small_vocabularies(recordings, others, truth)
    if args.real:
        real_data()
    print(f"{time.perf_counter() - start:.0f} s wall")


def real_data() -> None:
    """Rejected frames of real people's taught poses: a CAD-60 subject 1 model on its own
    frames and UTKinect's (plain sitting / standing apart, then by action); and models
    taught on one UTKinect person's plain sitting / standing, on the nine others."""
    import tempfile

    from cross_sensor import SHARED, SIT, STAND, poseapp, read_utkinect

    from poseapp.formats.jsonl import read_batch

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        cad = work / "cad60.jsonl.gz"
        inputs = [str(SHARED / "cad60-subject1" / f"{r}.txt") for r in STAND + SIT]
        labels = [x for r in STAND + SIT for x in ("--label", "STAND" if r in STAND else "SIT")]
        poseapp("convert", "cad60", *inputs, *labels, "-o", str(cad))
        poseapp("train", str(cad), "-o", str(work / "model.json"))
        model = PoseModel.load(work / "model.json")
        own = labelled(read_batch(cad)[0])
        cad_recordings = {}
        for r, what in zip(STAND + SIT, CAD60_WHAT, strict=True):
            one_file = work / f"{r}.jsonl"
            poseapp("convert", "cad60", str(SHARED / "cad60-subject1" / f"{r}.txt"),
                    "--label", "STAND" if r in STAND else "SIT", "-o", str(one_file))
            cad_recordings[what] = labelled(read_batch(one_file)[0])
        files = sorted((SHARED / "utkinect").glob("*.txt"))
        test, names, person = read_utkinect(files, work, 0.2)
    plain = np.isin(names, ("sitDown", "standUp"))
    x = model.features(test)
    rejected = model.untaught(x)
    old_model = before(model, own)
    old = old_model.untaught(x)
    print(f"\nreal: taught on CAD-60 subject 1 (SIT / STAND): its own frames rejected "
          f"{100 * model.untaught(model.features(own)).mean():.1f} % (before "
          f"{100 * old_model.untaught(model.features(own)).mean():.1f} %); UTKinect "
          f"({len(test)} labelled frames of 10 people) {100 * rejected.mean():.1f} % (before "
          f"{100 * old.mean():.1f} %), tree accuracy "
          f"{100 * (model.predict(test) == test.labels).mean():.1f} %")
    for label in ("SIT", "STAND"):
        m = plain & (test.labels == label)
        print(f"  plain {label:5} (ends of sitDown / standUp) {int(m.sum()):5} frames  "
              f"rejected {100 * rejected[m].mean():5.1f} % (before {100 * old[m].mean():5.1f} %)")
    for action in np.unique(names):
        m = names == action
        print(f"  {action:10} {int(m.sum()):5} frames  rejected "
              f"{100 * rejected[m].mean():5.1f} % (before {100 * old[m].mean():5.1f} %)")
    print("taught on one UTKinect person's plain sitting / standing (about 50 frames), shown "
          "the nine others' plain sitting / standing:")
    shares, shares_before = [], []
    causes = np.zeros(3, dtype=int)
    for p in np.unique(person):
        teach = test.select(plain & (person == p))
        one = PoseModel().fit(teach)
        rest = test.select(plain & (person != p))
        xr = one.features(rest)
        r = one.untaught(xr)
        shares.append(100 * r.mean())
        shares_before.append(100 * before(one, teach).untaught(xr).mean())
        causes += why(one, xr[r])
        print(f"  person {p:2}: rejected {shares[-1]:5.1f} % (before {shares_before[-1]:5.1f} %), "
              f"tree right {100 * (one.predict(rest) == rest.labels).mean():5.1f} %")
    print(f"  mean {np.mean(shares):.1f} %, {np.min(shares):.1f}-{np.max(shares):.1f} % "
          f"(before {np.mean(shares_before):.1f} %, {np.min(shares_before):.1f}-"
          f"{np.max(shares_before):.1f} %)")
    print(f"  rejected now, why (the nearest class's failing part): arm raised where the class's "
          f"never is {causes[0]}, the thighs or another part {causes[1]}, facing {causes[2]}")
    print("the same ten models shown CAD-60 subject 1 (another sensor and room), by recording "
          "(mean over the ten teachers):")
    for rec, frames in cad_recordings.items():
        now, old_rule = [], []
        for p in np.unique(person):
            teach = test.select(plain & (person == p))
            one = PoseModel().fit(teach)
            xc = one.features(frames)
            now.append(100 * one.untaught(xc).mean())
            old_rule.append(100 * before(one, teach).untaught(xc).mean())
        print(f"  {rec:30} {len(frames):5} frames  rejected {np.mean(now):5.1f} % "
              f"(before {np.mean(old_rule):5.1f} %)")
    for first in (5, 10):
        few = []
        for p in np.unique(person):
            rows = np.flatnonzero(plain & (person == p))
            keep = np.concatenate([rows[test.labels[rows] == v][:first] for v in ("SIT", "STAND")])
            one = PoseModel().fit(test.select(np.isin(np.arange(len(test)), keep)))
            rest = test.select(plain & (person != p))
            few.append(100 * one.untaught(one.features(rest)).mean())
        print(f"  taught on the first {first} frames of each pose only: mean {np.mean(few):.1f} %, "
              f"{np.min(few):.1f}-{np.max(few):.1f} %")


def why(model: PoseModel, x: np.ndarray) -> np.ndarray:
    """For rejected frames ``x``: how many fail their nearest class by the raised arm, by
    a thigh, by the torso's facing (the arm first: it scores FAR)."""
    from poseapp.learning.novelty import ARM_MODE_SHARE, _parts

    nov = model.novelty_
    out = np.zeros(3, dtype=int)
    if not isinstance(nov, PosePartsModel) or not len(x):
        return out
    nearest = nov.class_scores(x).argmin(axis=1)
    angles, raised, _ = _parts(x, nov.index, nov.arm_raised_deg, nov.arm_resting_deg)
    share = nov.raised[nearest]
    arm = ((raised == 1.0) & (share < ARM_MODE_SHARE)) \
        | ((raised == 0.0) & (1.0 - share < ARM_MODE_SHARE))
    reach = 1.0 + nov.threshold
    with np.errstate(invalid="ignore"):
        facing = (angles[:, 0] < nov.lo[nearest, 0] - reach * nov.tol_lo[nearest, 0]) \
            | (angles[:, 0] > nov.hi[nearest, 0] + reach * nov.tol_hi[nearest, 0])
    out[0] = int(arm.sum())
    out[2] = int((facing & ~arm).sum())
    out[1] = len(x) - out[0] - out[2]
    return out


if __name__ == "__main__":
    main()
