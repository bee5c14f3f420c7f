"""poseapp against Weka's J48 on the same ARFF files, and how poseapp scales.

1. Simulated recordings (poseapp.sim, 18 poses, people walking about the area): a training
   set of N frames from some people and a test set from other people, exported once as ARFF
   with the thesis's 120 attributes (``poseapp dataset export``). Weka:
   ``java -cp weka.jar weka.classifiers.trees.J48 -t train.arff -T test.arff``. poseapp:
   ``poseapp train train.arff --features F [--split j48] -o m.json`` then ``poseapp evaluate
   --model m.json test.arff``. Whole-process wall and CPU time (JVM / Python start, reading the
   ARFF, training, testing) and test accuracy, at N = 10,000 and 100,000.
2. poseapp's training time (in process, features given) for N up to 1,000,000 frames.
3. Classification speed: batch frames/s (features + tree) and the per-frame path.

Run: python bench/vs_weka.py [--sizes 10000 100000] [--max-scale 1000000]
     python bench/vs_weka.py --sizes 100000 --seeds 300 301 302 303 304 --max-scale 0 --skip-speed
(``--seeds``: the training people's seeds; the test people's are each + 100. The CPU ratios
are taken within one seed's run: J48 and the poseapp processes one after the other.)
"""

from __future__ import annotations

import argparse
import os
import re
import resource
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
from poseapp.skeleton import FrameBatch  # noqa: E402

WEKA_JAR = Path("/usr/share/java/weka.jar")


def recording(n_frames: int, people_seed: int, n_people: int) -> FrameBatch:
    """About n_frames labelled, tracked frames of n_people simulated people."""
    per_pose = max(2.0, n_frames / (30.0 * 18 * n_people) * 1.02)
    batch = simulate_batch(random_people(n_people, seed=people_seed), ALL_LABELS, per_pose,
                           wander=True, seed=people_seed)
    batch = batch.select(np.array([v is not None for v in batch.labels]) & batch.tracked)
    return batch.select(slice(0, n_frames))


def tiled(batch: FrameBatch, n: int, rng: np.random.Generator) -> FrameBatch:
    """n frames: copies of ``batch`` with 1 cm of extra jitter (for the scaling curve)."""
    reps = int(np.ceil(n / len(batch)))
    big = FrameBatch.concat([batch] * reps).select(slice(0, n))
    big.pos = big.pos + rng.normal(0, 0.01, big.pos.shape)
    return big


def run(cmd: list[str]) -> tuple[float, str, float]:
    """(wall seconds, stdout, CPU seconds: user + system of the process and its threads)"""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    took = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd[:4])}... failed: {done.stderr[-500:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return took, done.stdout, cpu


def compare(sizes: list[int], workdir: Path, seeds: list[int] | None = None) -> None:
    java = shutil.which("java")
    have_weka = java is not None and WEKA_JAR.exists()
    print("== Same ARFF (120 attributes, 18 poses), whole process: Weka J48 vs poseapp ==")
    print(f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; CPU = user + "
          "system of the whole process, what the load does not inflate)")
    print(f"{'train frames':>12} {'test':>6} {'tool':<28} {'wall s':>7} {'cpu s':>7} "
          f"{'accuracy':>9}")
    names = feature_names("all")
    accuracy: dict[str, list[float]] = {}
    for n, seed in [(n, seed) for n in sizes for seed in (seeds or [300])]:
        if seeds and len(seeds) > 1:
            print(f"-- training people seed {seed}, test people seed {seed + 100} "
                  f"(load average {os.getloadavg()[0]:.1f})")
        train = recording(n, people_seed=seed, n_people=4)
        test = recording(min(n, 20000), people_seed=seed + 100, n_people=6)
        paths = {}
        for name, batch in (("train", train), ("test", test)):
            path = workdir / f"{name}_{n}_{seed}.arff"
            write_arff(path, "poses", names, compute_features("all", batch), batch.labels,
                       sorted(ALL_LABELS))
            paths[name] = str(path)
        if have_weka:
            took, out, weka_cpu = run([java, "-Xmx4g", "-cp", str(WEKA_JAR),
                                       "weka.classifiers.trees.J48", "-t", paths["train"],
                                       "-T", paths["test"]])
            part = out[out.find("=== Error on test data ==="):]
            m = re.search(r"Correctly Classified Instances\s+\d+\s+([\d.]+)", part)
            acc = f"{float(m.group(1)):.1f} %" if m else "?"
            if m:
                accuracy.setdefault(f"{n} Weka J48", []).append(float(m.group(1)))
            print(f"{len(train):12d} {len(test):6d} {'Weka J48 (train+test)':<28} {took:7.1f} "
                  f"{weka_cpu:7.1f} {acc:>9}", flush=True)
        else:
            print(f"{len(train):12d} {len(test):6d} {'Weka J48':<28} {'(no java/weka)':>17}")
        for fs, split in (("all", "auto"), ("all", "j48"), ("body", "auto")):
            model = workdir / f"m_{n}_{seed}_{fs}_{split}.json"
            t_train, _, c_train = run([sys.executable, "-m", "poseapp", "train",
                                       paths["train"], "--features", fs, "--split", split,
                                       "-o", str(model)])
            t_eval, out, c_eval = run([sys.executable, "-m", "poseapp", "evaluate", "--model",
                                       str(model), paths["test"]])
            m = re.search(r"Correctly Classified Instances\s+\d+\s+([\d.]+)", out)
            acc = f"{float(m.group(1)):.1f} %" if m else "?"
            tool = f"poseapp {fs}{' --split j48' if split == 'j48' else ''}"
            if m:
                accuracy.setdefault(f"{n} {tool}", []).append(float(m.group(1)))
            cpu = c_train + c_eval
            ratio = (f"; {weka_cpu / cpu:.1f}x less CPU than J48 (train alone "
                     f"{weka_cpu / c_train:.1f}x)") if have_weka else ""
            print(f"{len(train):12d} {len(test):6d} {tool + ' (+ evaluate)':<28} "
                  f"{t_train + t_eval:7.1f} {cpu:7.1f} {acc:>9}   (train {t_train:.1f} s wall, "
                  f"{c_train:.1f} s cpu{ratio})", flush=True)
    print("accuracy counts TURNED_FORWARD and LOOKING_FORWARD apart here (same body pose), so "
          "about 1/18 of the frames are a coin toss for every tool")
    if seeds and len(seeds) > 1:
        print("test accuracy over the seeds (mean, lowest, highest):")
        for tool, values in accuracy.items():
            print(f"  {tool:<34} {np.mean(values):5.1f} % {min(values):5.1f} % "
                  f"{max(values):5.1f} %")
    print()


def scaling(max_n: int) -> None:
    print("== poseapp training time against size (in process, features computed first) ==")
    print(f"{'frames':>9} {'features s':>10} {'fit all s':>9} {'fit body s':>10} "
          f"{'leaves(body)':>12}")
    rng = np.random.default_rng(0)
    base = recording(100000, people_seed=300, n_people=8)
    for n in [s for s in (10000, 30000, 100000, 300000, 1000000) if s <= max_n]:
        batch = tiled(base, n, rng) if n > len(base) else base.select(slice(0, n))
        start = time.perf_counter()
        x_body = compute_features("body", batch)
        t_feat = time.perf_counter() - start
        times = {}
        leaves = 0
        for fs in ("all", "body"):
            x = compute_features(fs, batch) if fs == "all" else x_body
            start = time.perf_counter()
            model = PoseModel().fit_features(x, batch.labels, fs)
            times[fs] = time.perf_counter() - start
            leaves = model.tree_.n_leaves
            del x
        print(f"{n:9d} {t_feat:10.2f} {times['all']:9.1f} {times['body']:10.1f} {leaves:12d}",
              flush=True)


def classification_speed() -> None:
    print()
    print("== Classification speed (one core) ==")
    train = recording(20000, people_seed=300, n_people=4)
    test = recording(100000, people_seed=500, n_people=8)
    for fs in ("body", "all"):
        model = PoseModel(feature_set=fs).fit(train)
        start = time.perf_counter()
        model.predict_proba(test)
        batch_rate = len(test) / (time.perf_counter() - start)
        frames = [test.frame(i) for i in range(3000)]
        times = []
        for f in frames:
            t0 = time.perf_counter()
            model.predict_proba_frame(f)
            times.append(time.perf_counter() - t0)
        times = np.array(times) * 1e6
        print(f"{fs:5} batch {batch_rate:12,.0f} frames/s (features + tree); per frame "
              f"median {np.median(times):6.1f} us, p99 {np.percentile(times, 99):6.1f} us "
              f"(tree: {model.tree_.n_leaves} leaves)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10000, 100000])
    parser.add_argument("--max-scale", type=int, default=1000000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[300],
                        help="training people's seeds (test people: each + 100)")
    parser.add_argument("--skip-compare", action="store_true")
    parser.add_argument("--skip-speed", action="store_true",
                        help="skip the classification speed part")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if not args.skip_compare:
            compare(args.sizes, Path(tmp), args.seeds)
    scaling(args.max_scale)
    if not args.skip_speed:
        classification_speed()


if __name__ == "__main__":
    main()
