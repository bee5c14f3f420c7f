"""Live-path latency and batch classification throughput, on one core.

Per-frame latency of ``PoseTracker.update`` (features + tree + smoothing + events) on a
simulated 30 frames/s stream with 1 and 6 users, as p50 / p99 / max; and the throughput of
classifying a recorded file in one batch (``PoseModel.predict_proba`` on the frames read
from a .jsonl.gz recording) and of ``PoseTracker.update_batch`` over it.

    python bench/live_latency.py [--model MODEL.json] [--seconds 60] [--frames 200000]

Targets (DESIGN.md): p99 under 1 ms per frame; at least 200,000 frames/s in batch;
update_batch's tracking (smoothing + events, given probabilities) >= 1,000,000 frames/s.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

P99_TARGET_MS = 1.0
BATCH_TARGET = 200_000
TRACK_TARGET = 1_000_000  # update_batch from probabilities (issue 14)


def pin_one_core() -> str:
    try:
        core = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {core})
        return f"pinned to core {core}"
    except (AttributeError, OSError):
        return "not pinned (no sched_setaffinity)"


def train_model(seed: int = 0):
    from poseapp.events import ALL_LABELS
    from poseapp.learning.tree import PoseModel
    from poseapp.sim.simulator import simulate_batch

    batch = simulate_batch(4, ALL_LABELS, seconds_per_pose=4.0, seed=seed)
    return PoseModel("body").fit(batch)


def simulated_stream(n_users: int, seconds: float, seed: int):
    """Frames of ``n_users`` people side by side for about ``seconds``, in time order."""
    from poseapp.events import ALL_LABELS
    from poseapp.sim.simulator import simulate_batch

    per_pose = max(1.0, seconds / len(ALL_LABELS) - 1.0)
    batch = simulate_batch(n_users, ALL_LABELS, seconds_per_pose=per_pose, seed=seed,
                           together=True, shuffle=True, glitch_rate=2.0)
    return batch


def latency(model, batch) -> dict[str, float]:
    """Wall-clock and CPU (this thread) time per update(): on a shared machine the wall p99
    includes preemption by other processes, the CPU p99 is the work itself."""
    from poseapp.live.tracker import PoseTracker

    frames = list(batch)
    tracker = PoseTracker(model)
    for f in frames[:60]:  # warm-up
        tracker.update(f)
    tracker = PoseTracker(model)
    wall = np.empty(len(frames))
    cpu = np.empty(len(frames))
    wall_clock, cpu_clock = time.perf_counter_ns, time.thread_time_ns
    events = 0
    for i, frame in enumerate(frames):
        w0, c0 = wall_clock(), cpu_clock()
        events += len(tracker.update(frame))
        cpu[i] = cpu_clock() - c0
        wall[i] = wall_clock() - w0
    wall, cpu = wall / 1e6, cpu / 1e6
    return {"frames": len(frames), "p50": float(np.percentile(wall, 50)),
            "p99": float(np.percentile(wall, 99)), "max": float(wall.max()),
            "cpu_p50": float(np.percentile(cpu, 50)), "cpu_p99": float(np.percentile(cpu, 99)),
            "events": events}


def recorded_file(n_frames: int, seed: int, directory: Path) -> Path:
    """A .jsonl.gz recording of 6 simulated people (several sessions back to back)."""
    from poseapp.formats.jsonl import FrameWriter
    from poseapp.sim.simulator import simulate_batches

    path = directory / "recording.jsonl.gz"
    written, t0, session = 0, 0.0, 0
    with FrameWriter(path) as writer:
        while written < n_frames:
            for batch in simulate_batches(6, seconds_per_pose=5.0, seed=seed + session,
                                          together=True, shuffle=True, wander=True, t0=t0):
                batch = batch.select(slice(0, n_frames - written))
                writer.write_batch(batch)
                written += len(batch)
                t0 = float(batch.t[-1]) + 1.0 if len(batch) else t0
                if written >= n_frames:
                    break
            session += 1
    return path


def best_of(fn, repeats: int = 3) -> tuple[float, float]:
    """Best (wall, CPU) seconds of ``repeats`` calls: CPU (this thread) is the work itself,
    wall also counts the other processes of a shared machine."""
    wall, cpu = float("inf"), float("inf")
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.thread_time()
        fn()
        cpu = min(cpu, time.thread_time() - c0)
        wall = min(wall, time.perf_counter() - w0)
    return wall, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, help="model file (default: train one on simulated people)")
    parser.add_argument("--seconds", type=float, default=60.0, help="stream length per case")
    parser.add_argument("--frames", type=int, default=200_000, help="frames in the recording")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()

    pinned = pin_one_core()
    from poseapp.formats.jsonl import read_batch
    from poseapp.learning.tree import PoseModel
    from poseapp.live.tracker import PoseTracker

    start = time.perf_counter()
    model = PoseModel.load(args.model) if args.model else train_model(args.seed)
    model_note = (f"{args.model}" if args.model else
                  f"trained on 4 simulated people in {time.perf_counter() - start:.1f} s")
    tree = model.training_summary.get("tree", {})
    print(f"model: feature set {model.feature_set!r}, {len(model.classes_)} classes, "
          f"{tree.get('nodes', '?')} nodes, depth {tree.get('depth', '?')} ({model_note}); "
          f"{pinned}")
    print()
    print("per-frame live path: PoseTracker.update (features + tree + smoothing), 30 frames/s")
    print(f"{'users':>5} {'frames':>7} {'p50 ms':>8} {'p99 ms':>8} {'max ms':>8} "
          f"{'cpu p50':>8} {'cpu p99':>8} {'events':>7}  target (p99)")
    for n_users in (1, 6):
        stream = simulated_stream(n_users, args.seconds, args.seed + n_users)
        r = latency(model, stream)
        wall_ok = "ok" if r["p99"] < P99_TARGET_MS else "MISSED"
        cpu_ok = "ok" if r["cpu_p99"] < P99_TARGET_MS else "MISSED"
        print(f"{n_users:>5} {r['frames']:>7} {r['p50']:>8.3f} {r['p99']:>8.3f} {r['max']:>8.3f} "
              f"{r['cpu_p50']:>8.3f} {r['cpu_p99']:>8.3f} {r['events']:>7}  "
              f"< {P99_TARGET_MS} ms: wall {wall_ok}, cpu {cpu_ok}")
    print(f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores: wall-clock p99 "
          "includes preemption by other processes)")
    print()

    with tempfile.TemporaryDirectory(prefix="poseapp-bench-") as tmp:
        path = recorded_file(args.frames, args.seed, Path(tmp))
        size = path.stat().st_size
        start = time.perf_counter()
        batch, skipped = read_batch(path)
        read_s = time.perf_counter() - start
    n = len(batch)
    from poseapp.learning.features import compute_features

    x = compute_features(model.feature_set, batch)
    probs = np.zeros((n, len(model.classes_)))
    probs[batch.tracked] = model.predict_proba(batch.select(batch.tracked))
    # side by side, interleaved so that each sees the same load: (name, fn, repeats)
    cases = [
        ("features", lambda: compute_features(model.feature_set, batch), 3),
        ("tree", lambda: model.tree_.predict_proba(x), 3),
        ("predict", lambda: model.predict_proba(batch), 3),
        ("update_batch", lambda: PoseTracker(model).update_batch(batch), 3),
        ("tracking", lambda: PoseTracker(model).update_batch(batch, probs), 5),
        ("loop", lambda: PoseTracker(model)._update_loop(batch.t, batch.user, batch.tracked,
                                                         probs), 1),
    ]
    took = {name: best_of(fn, repeats) for name, fn, repeats in cases}
    events = len(PoseTracker(model).update_batch(batch, probs))
    print(f"batch classification of a recording: {n} frames, 6 users ({size / 1e6:.1f} MB "
          f".jsonl.gz), {events} events")
    print(f"{'step':<50} {'wall s':>7} {'cpu s':>7} {'frames/s cpu':>13}  target")

    def line(label: str, name: str, target: int = 0, note: str = "") -> None:
        wall, cpu = took[name]
        verdict = f">= {target:,}: {'ok' if n / cpu >= target else 'MISSED'}" if target else ""
        print(f"{label:<50} {wall:>7.3f} {cpu:>7.3f} {n / cpu:>13,.0f}  {verdict}{note}")

    print(f"{'read_batch (jsonl.gz parse)':<50} {read_s:>7.3f} {'':>7} {'':>13}")
    line("  features (compute_features)", "features")
    line("  tree (TreeArrays.predict_proba)", "tree")
    line("PoseModel.predict_proba (features + tree)", "predict", BATCH_TARGET)
    line("PoseTracker.update_batch (+ smoothing, events)", "update_batch")
    line("  of which tracking (given probabilities)", "tracking", TRACK_TARGET)
    ratio = took["loop"][1] / took["tracking"][1]
    line("  the same, per-frame loop (the reference)", "loop",
         note=f"(x{ratio:.1f} the vectorised CPU time)")
    print(f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
