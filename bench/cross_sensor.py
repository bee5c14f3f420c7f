"""Real cross-sensor check: taught on CAD-60 subject 1, tested on UTKinect (issue 11).

Teaching, as a user would: ``poseapp convert cad60`` of subject 1's three standing and three
seated recordings with ``--label``, then ``poseapp train`` (default features). Testing:
every UTKinect recording (10 other people, another room, another sensor: the Kinect SDK v1,
positions only) through ``poseapp convert utkinect``; labelled frames are the first and last
20 % of sitDown (STAND, then SIT) and standUp (SIT, then STAND), and every frame of the
other eight actions (performed standing: STAND). The middle of sitDown / standUp (sitting
down, getting up) is not scored. The dataset has no time stamps (frames were dropped), so
"the first and last seconds" become fractions of the frames.

Also reported: the thesis's feature sets, and the same teaching with the positions only;
and for each, the frames its novelty model calls "none of the taught poses" (rejected; on
by default in ``poseapp recognize``): of all labelled frames, and of the plain sitting and
standing frames (the ends of sitDown / standUp) apart, since the other actions (waving,
clapping, carrying, picking up) are arguably poses the teacher never showed. The tree's
accuracy does not count rejections.

Run: python bench/cross_sensor.py [--cad60 DIR] [--utkinect DIR] [--ends 0.2]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from poseapp.formats.jsonl import read_batch  # noqa: E402
from poseapp.learning.tree import PoseModel  # noqa: E402
from poseapp.skeleton import FrameBatch  # noqa: E402

SHARED = ROOT.parent / "shared" / "data"
STAND = ("0512172825", "0512171649", "0512175502")  # still, phone, whiteboard
SIT = ("0512174513", "0512174643", "0512170134")  # couch talking, couch relaxing, computer


def poseapp(*args: str) -> str:
    run = subprocess.run([sys.executable, "-m", "poseapp", *args], capture_output=True,
                         text=True, check=False)
    if run.returncode != 0:
        raise SystemExit(f"poseapp {' '.join(args)} failed: {run.stderr.strip()}")
    return run.stdout


def utkinect_labels(name: str, n: int, ends: float) -> np.ndarray:
    labels = np.full(n, None, dtype=object)
    k = max(1, int(round(ends * n)))
    if name.startswith("sitDown"):
        labels[:k], labels[-k:] = "STAND", "SIT"
    elif name.startswith("standUp"):
        labels[:k], labels[-k:] = "SIT", "STAND"
    else:
        labels[:] = "STAND"
    return labels


def read_utkinect(files: list[Path], work: Path, ends: float
                  ) -> tuple[FrameBatch, np.ndarray, np.ndarray]:
    """The labelled frames of UTKinect recordings (converted with the CLI into ``work``),
    each frame's action and person (from the file name: ``<action>_sNN_eNN``)."""
    parts, actions, persons = [], [], []
    for path in files:
        out = work / f"{path.stem}.jsonl"
        poseapp("convert", "utkinect", str(path), "-o", str(out))
        batch, _ = read_batch(out)
        batch.labels = utkinect_labels(path.stem, len(batch), ends)
        batch = batch.select(np.array([v is not None for v in batch.labels]))
        parts.append(batch)
        actions += [path.stem.split("_")[0]] * len(batch)
        persons += [int(path.stem.split("_")[1][1:])] * len(batch)
    return FrameBatch.concat(parts), np.array(actions), np.array(persons)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cad60", type=Path, default=SHARED / "cad60-subject1")
    parser.add_argument("--utkinect", type=Path, default=SHARED / "utkinect")
    parser.add_argument("--ends", type=float, default=0.2,
                        help="fraction of sitDown/standUp frames scored at each end")
    args = parser.parse_args()
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        cad = work / "cad60.jsonl.gz"
        inputs = [str(args.cad60 / f"{r}.txt") for r in STAND + SIT]
        labels = [x for r in STAND + SIT for x in ("--label", "STAND" if r in STAND else "SIT")]
        poseapp("convert", "cad60", *inputs, *labels, "-o", str(cad))
        model_path = work / "model.json"
        poseapp("train", str(cad), "-o", str(model_path))
        model = PoseModel.load(model_path)
        print("taught on CAD-60 subject 1 (poseapp convert cad60 --label, poseapp train):")
        print("  " + "\n  ".join(model.describe().splitlines()[3:-4]))

        files = sorted(args.utkinect.glob("*.txt"))
        test, actions, _ = read_utkinect(files, work, args.ends)
        train, _ = read_batch(cad)
    plain = np.isin(actions, ("sitDown", "standUp"))

    def report(name: str, m: PoseModel) -> None:
        pred = m.predict(test)
        acc = float((pred == test.labels).mean())
        per = {c: float((pred[test.labels == c] == c).mean()) for c in ("SIT", "STAND")}
        missed = {c: int((pred[test.labels == c] != c).sum()) for c in ("SIT", "STAND")}
        print(f"{name:34} {100 * acc:6.1f} %   SIT {100 * per['SIT']:5.1f} % "
              f"({missed['SIT']} missed)   STAND {100 * per['STAND']:5.1f} % "
              f"({missed['STAND']} missed)")
        rejected = m.untaught(m.features(test))
        own = m.untaught(m.features(taught))
        sit, stand = plain & (test.labels == "SIT"), plain & (test.labels == "STAND")
        print(f"{'':34} rejected as untaught: {100 * rejected.mean():5.1f} % of all, plain "
              f"sitting {100 * rejected[sit].mean():.1f} % / standing "
              f"{100 * rejected[stand].mean():.1f} %; the teacher's own "
              f"{100 * own.mean():.1f} %")

    n_sit, n_stand = int((test.labels == "SIT").sum()), int((test.labels == "STAND").sum())
    taught = train.select(train.tracked & np.array([v is not None for v in train.labels]))
    print(f"\ntested on UTKinect: {len(files)} recordings of 10 people, {len(test)} labelled "
          f"frames ({n_sit} SIT, {n_stand} STAND)")
    print(f"  of them plain sitting / standing (the ends of sitDown / standUp): "
          f"{int((plain & (test.labels == 'SIT')).sum())} / "
          f"{int((plain & (test.labels == 'STAND')).sum())}")
    report("body (default, the CLI's model)", model)
    bare = train.select(slice(None))
    bare.orient = np.full_like(bare.orient, np.nan)
    report("body, taught without orientations", PoseModel("body").fit(bare))
    for fs in ("all", "orientation"):
        report(f"{fs} (thesis)", PoseModel(fs).fit(train))
    print(f"\ntotal {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
