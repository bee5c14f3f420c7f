"""Chapter 5 of the thesis, reproduced with the simulator, plus the 18 poses and real CAD-60 data.

Protocol (thesis section 5.1): one trainer records the three STAND_TURNED poses, D1 walking
all over the 180 x 240 cm user area, D2 staying at its centre; twelve other people, moving
about the area, make the test set. Models for every feature set on D1 and D2 (the thesis's
M1/M2 = all/orientation on D1, M3/M4 = all/orientation on D2), by poseapp and, when Java and
Debian's weka are there, by Weka's J48 itself on the same ARFF. Then the same for all 18
labels (TURNED_FORWARD and LOOKING_FORWARD are one body pose: they are scored as one), and
sit against stand on the real CAD-60 recordings (train on two standing + two sitting
recordings, test on the other two; every such split).

"Taught on sensor A, tested on sensor B" (``--only sensors``): the 18 labels taught in front
of the simulator's own sensor (1 m high, level, NITE orientations) and tested on the same
twelve people seen by other sensors: 0.5 m lower or higher, tilted 15 degrees down or up,
1 m further back, 0.5 m aside, reporting in another orientation convention or none at all.
Each test stream is taken raw, and after what a source does when it starts (the convention
check converting to NITE's, and levelling by the estimated up direction).

Run: python bench/thesis_experiment.py [--trainers 3] [--no-weka] [--only 3|18|cad60|sensors]
"""

from __future__ import annotations

import argparse
import itertools
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from poseapp.events import ALL_LABELS  # noqa: E402
from poseapp.learning.arff import write_arff  # noqa: E402
from poseapp.learning.features import compute_features, feature_names  # noqa: E402
from poseapp.learning.tree import PoseModel  # noqa: E402
from poseapp.sim.people import random_people
from poseapp.sim.recordings import simulate_batch  # noqa: E402
from poseapp.sim.sensor import Sensor  # noqa: E402

TURNED = ("STAND_TURNED_LEFT", "STAND_TURNED_FORWARD", "STAND_TURNED_RIGHT")
THESIS = {("D1", "all"): 92.6, ("D1", "orientation"): 92.6, ("D2", "all"): 56.3,
          ("D2", "orientation"): 70.0}
WEKA_JAR = Path("/usr/share/java/weka.jar")
CAD60 = Path(__file__).resolve().parents[2] / "shared" / "data" / "cad60-subject1"
CAD60_STAND = {"0512172825": "still", "0512171649": "talking on the phone",
               "0512175502": "writing on whiteboard"}
CAD60_SIT = {"0512174513": "talking on couch", "0512174643": "relaxing on couch",
             "0512170134": "working on computer"}


def merged(labels: np.ndarray) -> np.ndarray:
    """LOOKING_FORWARD scored as TURNED_FORWARD (the same body pose)."""
    return np.array([str(v).replace("LOOKING_FORWARD", "TURNED_FORWARD") for v in labels],
                    dtype=object)


def labelled(batch):
    return batch.select(np.array([v is not None for v in batch.labels]) & batch.tracked)


#: Without orientations these differ from LOOKING_FORWARD only in the head's turn.
HEAD_ONLY = ("STAND_LOOKING_LEFT", "STAND_LOOKING_RIGHT", "SIT_LOOKING_LEFT", "SIT_LOOKING_RIGHT")


def accuracy(model: PoseModel, test, merge: bool = False, visible: bool = False) -> float:
    """Share of frames right; ``visible``: with the poses that differ only in the head's
    turn (LOOKING_LEFT/RIGHT, a forward head) scored as one, as a position-only sensor
    shows them."""
    pred = model.predict(test)
    truth = test.labels
    if merge:
        pred, truth = merged(pred), merged(truth)
    if visible:  # what a position-only sensor shows: the head's turn is not part of it
        pred, truth = head_merged(pred), head_merged(truth)
    return float((pred == truth).mean())


def head_merged(labels: np.ndarray) -> np.ndarray:
    """LOOKING_LEFT/RIGHT scored as TURNED_FORWARD (they differ from it only in the head)."""
    out = merged(labels)
    for name in HEAD_ONLY:
        out[out == name] = name.split("_")[0] + "_TURNED_FORWARD"
    return out


def weka_accuracy(train, test, feature_set: str, workdir: Path) -> float | None:
    java = shutil.which("java")
    if java is None or not WEKA_JAR.exists():
        return None
    names = feature_names(feature_set)
    classes = sorted(set(train.labels) | set(test.labels))
    paths = []
    for name, batch in (("train", train), ("test", test)):
        path = workdir / f"{name}_{feature_set}.arff"
        write_arff(path, "poses", names, compute_features(feature_set, batch), batch.labels,
                   classes)
        paths.append(str(path))
    out = subprocess.run([java, "-Xmx1g", "-cp", str(WEKA_JAR), "weka.classifiers.trees.J48",
                          "-t", paths[0], "-T", paths[1]], capture_output=True, text=True,
                         timeout=600).stdout
    part = out[out.find("=== Error on test data ==="):]
    m = re.search(r"Correctly Classified Instances\s+\d+\s+([\d.]+)", part)
    return float(m.group(1)) / 100 if m else None


def three_poses(trainers: list, test, use_weka: bool, workdir: Path) -> None:
    print("== The thesis's pilot experiment: 3 STAND_TURNED poses, 1 trainer, 12 test people ==")
    print(f"test set: {len(test)} frames of 12 simulated people moving about the area")
    rows: dict[tuple[str, str], list[float]] = {}
    weka: dict[tuple[str, str], list[float]] = {}
    for k, person in enumerate(trainers):
        for dataset, wander in (("D1", True), ("D2", False)):
            train = labelled(simulate_batch([person], TURNED, 30.0, wander=wander, seed=10 + k))
            for fs in ("all", "orientation", "body"):
                model = PoseModel(feature_set=fs).fit(train)
                rows.setdefault((dataset, fs), []).append(accuracy(model, test))
                if use_weka and fs != "body" and k == 0:
                    acc = weka_accuracy(train, test, fs, workdir)
                    if acc is not None:
                        weka.setdefault((dataset, fs), []).append(acc)
    print(f"{'data':4} {'features':12} {'thesis (J48)':>13} {'Weka J48':>9} "
          f"{'poseapp trainer 1':>18} {'mean of ' + str(len(trainers)):>11} {'min':>7}")
    for (dataset, fs), accs in rows.items():
        thesis = THESIS.get((dataset, fs))
        w = weka.get((dataset, fs))
        print(f"{dataset:4} {fs:12} {(f'{thesis:.1f} %' if thesis else '-'):>13} "
              f"{(f'{100 * w[0]:.1f} %' if w else '-'):>9} {100 * accs[0]:16.1f} % "
              f"{100 * np.mean(accs):9.1f} % {100 * np.min(accs):5.1f} %")
    print()


def eighteen_poses(trainers: list, test) -> None:
    print("== All 18 labels (TURNED_FORWARD and LOOKING_FORWARD scored as one pose) ==")
    print(f"test set: {len(test)} frames of 12 simulated people moving about the area")
    print(f"{'data':4} {'features':12} " + " ".join(f"{'trainer ' + str(i + 1):>10}"
                                                   for i in range(len(trainers)))
          + f" {'mean':>7} {'min':>7}  train s")
    for dataset, wander, sets in (("D1", True, ("body", "all", "orientation")),
                                  ("D2", False, ("body",))):
        for fs in sets:
            accs, seconds = [], []
            for k, person in enumerate(trainers):
                train = labelled(simulate_batch([person], ALL_LABELS, 20.0, wander=wander,
                                                seed=20 + k))
                start = time.perf_counter()
                model = PoseModel(feature_set=fs).fit(train)
                seconds.append(time.perf_counter() - start)
                accs.append(accuracy(model, test, merge=True))
            print(f"{dataset:4} {fs:12} " + " ".join(f"{100 * a:8.1f} %" for a in accs)
                  + f" {100 * np.mean(accs):5.1f} % {100 * np.min(accs):5.1f} %"
                  f"  {np.mean(seconds):6.1f}")
    print()


SENSORS: tuple[tuple[str, Sensor], ...] = (
    ("A: the teaching sensor", Sensor()),
    ("0.5 m lower", Sensor(height=0.5)),
    ("0.5 m higher", Sensor(height=1.5)),
    ("tilted 15 deg down", Sensor(tilt_deg=15.0)),
    ("tilted 15 deg up", Sensor(tilt_deg=-15.0)),
    ("1.5 m high, 15 deg down", Sensor(height=1.5, tilt_deg=15.0)),
    ("0.5 m high, 15 deg up", Sensor(height=0.5, tilt_deg=-15.0)),
    ("1 m further, 0.5 m aside", Sensor(distance=1.0, offset=0.5)),
    ("NITE mirrored", Sensor(convention="nite-mirrored")),
    ("Kinect SDK convention", Sensor(convention="kinect-sdk")),
    ("facing = 180 deg yaw", Sensor(convention="facing-180")),
    ("no orientations", Sensor(orientations=False)),
)


def at_start(batch):
    """What a source does when it starts: the convention check, then levelling."""
    from poseapp.learning.conventions import normalise
    from poseapp.learning.placement import estimate_up, level

    fixed, verdict = normalise(batch)
    up, how = estimate_up(fixed)
    return level(fixed, up), verdict.convention, how


def sensors(trainers: list, seconds: float = 5.0) -> None:
    print("== Taught on sensor A, tested on sensor B: 18 labels (FORWARDs scored as one) ==")
    models = []
    for k, person in enumerate(trainers):
        train = labelled(simulate_batch([person], ALL_LABELS, 20.0, wander=True, seed=20 + k))
        bare = train.select(slice(None))
        bare.orient = np.full_like(bare.orient, np.nan)
        models.append((PoseModel().fit(train), PoseModel().fit(bare)))
    print(f"{len(trainers)} trainers; test: 12 simulated people, {seconds:.0f} s a pose, "
          "moving about")
    print(f"{'test sensor':28} {'raw':>7} {'at start':>9} {'min':>7}  {'taught w/o orient':>17}"
          "  check")
    rows = []
    for name, sensor in SENSORS:
        test = labelled(simulate_batch(12, ALL_LABELS, seconds, wander=True, seed=200,
                                       sensor=sensor))
        fixed, convention, how = at_start(test)
        raw = [accuracy(m, test, merge=True) for m, _ in models]
        start = [accuracy(m, fixed, merge=True) for m, _ in models]
        bare = [accuracy(b, fixed, merge=True) for _, b in models]
        print(f"{name:28} {100 * np.mean(raw):5.1f} % {100 * np.mean(start):7.1f} % "
              f"{100 * np.min(start):5.1f} %  {100 * np.mean(bare):15.1f} %  "
              f"{convention or '-'}, up from {how}")
        if not sensor.orientations:
            rows.append((name, [accuracy(m, fixed, merge=True, visible=True) for m, _ in models],
                         [accuracy(b, fixed, merge=True, visible=True) for _, b in models]))
    for name, taught, bare in rows:
        print(f"{name}, the 12 poses a position-only sensor shows (LOOKING_LEFT/RIGHT/FORWARD "
              "and TURNED_FORWARD of a position scored as one): "
              f"taught with orientations {100 * np.mean(taught):.1f} % (worst "
              f"{100 * np.min(taught):.1f} %), without {100 * np.mean(bare):.1f} % (worst "
              f"{100 * np.min(bare):.1f} %)")
    print()


def cad60() -> None:
    print("== Real Kinect data (CAD-60 subject 1): SIT against STAND ==")
    if not CAD60.is_dir():
        print(f"{CAD60} is missing: skipped\n")
        return
    from poseapp.formats.cad60 import read_cad60

    data = {}
    for rec, _ in itertools.chain(CAD60_STAND.items(), CAD60_SIT.items()):
        label = "STAND" if rec in CAD60_STAND else "SIT"
        data[rec] = labelled(read_cad60(CAD60 / f"{rec}.txt", label=label))
    print("recordings: " + ", ".join(f"{v} ({'STAND' if k in CAD60_STAND else 'SIT'}, "
                                     f"{len(data[k])} frames)"
                                     for k, v in {**CAD60_STAND, **CAD60_SIT}.items()))
    print("train on two standing + two sitting recordings, test on the other two (9 splits)")
    from poseapp.skeleton import FrameBatch

    print(f"{'features':12} {'mean':>7} {'min':>7} {'max':>7}")
    for fs in ("body", "all", "orientation"):
        accs = []
        for stand, sit in itertools.product(CAD60_STAND, CAD60_SIT):
            test = FrameBatch.concat([data[stand], data[sit]])
            train = FrameBatch.concat([data[r] for r in data if r not in (stand, sit)])
            model = PoseModel(feature_set=fs).fit(train)
            accs.append(accuracy(model, test))
        print(f"{fs:12} {100 * np.mean(accs):5.1f} % {100 * np.min(accs):5.1f} % "
              f"{100 * np.max(accs):5.1f} %")
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trainers", type=int, default=3, help="how many trainers to try")
    parser.add_argument("--no-weka", action="store_true", help="do not run Weka's J48")
    parser.add_argument("--only", choices=("3", "18", "cad60", "sensors"),
                        help="run one part only")
    args = parser.parse_args()
    trainers = random_people(args.trainers, seed=100)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        if args.only in (None, "3"):
            test = labelled(simulate_batch(12, TURNED, 5.0, wander=True, seed=200))
            three_poses(trainers, test, not args.no_weka, Path(tmp))
        if args.only in (None, "18"):
            test = labelled(simulate_batch(12, ALL_LABELS, 5.0, wander=True, seed=200))
            eighteen_poses(trainers, test)
        if args.only in (None, "cad60"):
            cad60()
        if args.only in (None, "sensors"):
            sensors(trainers)
    print(f"total {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
