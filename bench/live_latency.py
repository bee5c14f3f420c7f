"""Live-path latency and batch classification throughput, on one core.

Per-frame latency of ``PoseTracker.update`` (features + tree + smoothing + events) on a
simulated 30 frames/s stream with 1 and 6 users, as p50 / p99 / max; and the throughput of
classifying a recorded file in one batch: the whole ``PoseTracker.update_batch`` call
(features + tree + untaught rejection + smoothing and events) over the frames read from a
.jsonl.gz recording, and each step, side by side with the way it was computed before issue
14's rewrite (bench/reference_features.py: the previous feature code; every frame scored
against every class) and by the previous round (batch2: bench/reference_novelty.py, the
untaught check by class_scores, a row-major feature table), with a check that all give the
same values and events.

    python bench/live_latency.py [--model MODEL.json] [--seconds 60] [--frames 200000]
                                 [--batch-only]

Targets (DESIGN.md, issue 14): p99 under 1 ms per frame; the whole update_batch call
>= 1,000,000 frames/s (CPU, one core).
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
    from poseapp.sim.recordings import simulate_batch

    batch = simulate_batch(4, ALL_LABELS, seconds_per_pose=4.0, seed=seed)
    return PoseModel("body").fit(batch)


def simulated_stream(n_users: int, seconds: float, seed: int):
    """Frames of ``n_users`` people side by side for about ``seconds``, in time order."""
    from poseapp.events import ALL_LABELS
    from poseapp.sim.recordings import simulate_batch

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
    from poseapp.sim.recordings import simulate_batches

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
    parser.add_argument("--batch-only", action="store_true",
                        help="skip the per-frame latency part")
    args = parser.parse_args()

    pinned = pin_one_core()
    from poseapp.formats.jsonl import read_batch
    from poseapp.learning.tree import PoseModel

    start = time.perf_counter()
    model = PoseModel.load(args.model) if args.model else train_model(args.seed)
    model_note = (f"{args.model}" if args.model else
                  f"trained on 4 simulated people in {time.perf_counter() - start:.1f} s")
    tree = model.training_summary.get("tree", {})
    print(f"model: feature set {model.feature_set!r}, {len(model.classes_)} classes, "
          f"{tree.get('nodes', '?')} nodes, depth {tree.get('depth', '?')} ({model_note}); "
          f"{pinned}")
    print()
    if not args.batch_only:
        per_frame_section(model, args)

    with tempfile.TemporaryDirectory(prefix="poseapp-bench-") as tmp:
        path = recorded_file(args.frames, args.seed, Path(tmp))
        size = path.stat().st_size
        start = time.perf_counter()
        batch, skipped = read_batch(path)
        read_s = time.perf_counter() - start
    batch_section(model, batch, size, read_s)


def per_frame_section(model, args) -> None:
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


def previous_probs(model, batch) -> np.ndarray:
    """The live probabilities the way update_batch got them before issue 14's rewrite: the
    whole feature matrix by the previous code (bench/reference_features.py), the tree, and
    every frame scored against every taught class for untaught rejection."""
    from reference_features import body_features

    x = body_features(batch)
    proba = model.tree_.predict_proba(x)
    if model.novelty_ is not None:
        proba[model.novelty_.score(x) > model.novelty_.threshold] = 0.0
    return proba


def batch2_call(model, batch) -> list:
    """The whole update_batch call as the previous round (batch2) made it: the used columns
    row-major, the tree, the untaught check by ``class_scores`` per predicted class
    (bench/reference_novelty.py), the tracking from the tree's node table on (m, k) rows
    (bench/reference_tracking.py)."""
    import reference_novelty
    from reference_tracking import RowTable, track_batch

    from poseapp.learning.features import compute_features
    from poseapp.live.tracker import PoseTracker

    tree = model.tree_
    x = compute_features(model.feature_set, batch, model.used_columns(novelty=True))
    nodes = tree.apply(x)
    table = np.vstack((tree.proba, np.zeros((1, tree.proba.shape[1]))))
    predicted = np.argmax(tree.proba, axis=1)[nodes]
    nodes[reference_novelty.untaught(model.novelty_, x, predicted)] = len(tree.proba)
    return track_batch(PoseTracker(model), np.asarray(batch.t, dtype=np.float64),
                       np.asarray(batch.user), np.asarray(batch.tracked, dtype=bool),
                       RowTable(table, nodes))


def batch2_tracking(model, batch, probs: np.ndarray) -> list:
    """``update_batch(batch, probs)`` with the previous round's tracking."""
    from reference_tracking import track_batch

    from poseapp.live.tracker import PoseTracker

    return track_batch(PoseTracker(model), np.asarray(batch.t, dtype=np.float64),
                       np.asarray(batch.user), np.asarray(batch.tracked, dtype=bool),
                       np.asarray(probs, dtype=np.float64))


def batch_section(model, batch, size: int, read_s: float) -> None:
    """The whole update_batch call and its steps, now, the previous round's way and the way
    before issue 14, interleaved."""
    import reference_novelty
    from reference_features import body_features

    from poseapp.learning.features import compute_features
    from poseapp.live.tracker import PoseTracker, TrackerSettings

    n = len(batch)
    assert batch.tracked.all(), "the recording's frames are all tracked"
    x = compute_features(model.feature_set, batch)
    used = model.used_columns(novelty=True)
    # the values and decisions are the same as the previous code's, bit for bit
    same = np.array_equal(body_features(batch), x, equal_nan=True)
    probs = model.predict_proba_live(batch)
    same_probs = np.array_equal(previous_probs(model, batch), probs)
    plain = TrackerSettings(reject_untaught=False)
    novelty = model.novelty_
    predicted = np.argmax(model.tree_.predict_proba(x), axis=1)
    x_f = compute_features(model.feature_set, batch, used, order="F")  # the call's table
    same_untaught = (np.array_equal(novelty.untaught(x_f, predicted),
                                    novelty.score(x) > novelty.threshold)
                     and np.array_equal(reference_novelty.untaught(novelty, x, predicted),
                                        novelty.score(x) > novelty.threshold))
    # side by side, interleaved so that each sees the same load: (name, fn, repeats)
    cases = [
        ("features_prev", lambda: body_features(batch), 3),
        ("features", lambda: compute_features(model.feature_set, batch), 3),
        ("features_used", lambda: compute_features(model.feature_set, batch, used), 3),
        ("features_used_f", lambda: compute_features(model.feature_set, batch, used,
                                                     order="F"), 3),
        ("tree", lambda: model.tree_.predict_proba(x), 3),
        ("novelty_prev", lambda: novelty.score(x) > novelty.threshold, 3),
        ("novelty_batch2", lambda: reference_novelty.untaught(novelty, x, predicted), 3),
        ("novelty", lambda: novelty.untaught(x_f, predicted), 5),
        ("whole_prev", lambda: PoseTracker(model).update_batch(batch,
                                                               previous_probs(model, batch)), 3),
        ("whole_batch2", lambda: batch2_call(model, batch), 5),
        ("whole", lambda: PoseTracker(model).update_batch(batch), 5),
        ("whole_plain", lambda: PoseTracker(model, plain).update_batch(batch), 5),
        ("tracking", lambda: PoseTracker(model).update_batch(batch, probs), 5),
        ("tracking_batch2", lambda: batch2_tracking(model, batch, probs), 5),
        ("loop", lambda: PoseTracker(model)._update_loop(batch.t, batch.user, batch.tracked,
                                                         probs), 1),
    ]
    took = {name: best_of(fn, repeats) for name, fn, repeats in cases}
    events = PoseTracker(model).update_batch(batch)
    same_events = (events == PoseTracker(model).update_batch(batch, previous_probs(model, batch))
                   and events == batch2_call(model, batch)
                   and events == batch2_tracking(model, batch, probs))
    rejected = int((~probs.any(axis=1)).sum())
    print(f"batch classification of a recording: {n} frames, 6 users ({size / 1e6:.1f} MB "
          f".jsonl.gz), {len(events)} events, {rejected} frames untaught; the tree reads "
          f"{len(used)} of {x.shape[1]} features with the novelty model")
    print(f"{'step':<70} {'wall s':>7} {'cpu s':>7} {'frames/s cpu':>13}  target")

    def line(label: str, name: str, target: int = 0, note: str = "") -> None:
        wall, cpu = took[name]
        verdict = f">= {target:,}: {'ok' if n / cpu >= target else 'MISSED'}" if target else ""
        print(f"{label:<70} {wall:>7.3f} {cpu:>7.3f} {n / cpu:>13,.0f}  {verdict}{note}")

    def ratio(b_over: str, b: str, *more: str) -> str:
        """How many times less CPU ``b`` takes than ``b_over`` (and each of ``more``)."""
        if not more:
            return f"  (x{took[b_over][1] / took[b][1]:.1f} faster)"
        times = ", ".join(f"x{took[other][1] / took[b][1]:.2f} vs {other}"
                          for other in (b_over, *more))
        return f"  ({times})"

    print(f"{'read_batch (jsonl.gz parse)':<70} {read_s:>7.3f} {'':>7} {'':>13}")
    line("PoseTracker.update_batch, whole call, previous approach", "whole_prev")
    line("PoseTracker.update_batch, whole call, previous round (batch2)", "whole_batch2",
         TRACK_TARGET)
    line("PoseTracker.update_batch, whole call, now", "whole", TRACK_TARGET,
         ratio("whole_prev", "whole", "whole_batch2"))
    line("  the same without untaught rejection", "whole_plain", TRACK_TARGET)
    line("  features, previous code (whole matrix)", "features_prev")
    line("  features, now, whole matrix", "features", note=ratio("features_prev", "features"))
    line(f"  features, now, the {len(used)} columns read, row-major", "features_used",
         note=ratio("features_prev", "features_used"))
    line(f"  features, now, the {len(used)} columns read, column-major (the call's)",
         "features_used_f", note=ratio("features_prev", "features_used_f"))
    line("  tree (TreeArrays.predict_proba)", "tree")
    line("  untaught, previous (every frame against every class)", "novelty_prev")
    line("  untaught, batch2 (class_scores against the predicted class first)",
         "novelty_batch2", note=ratio("novelty_prev", "novelty_batch2"))
    line("  untaught, now (float32 bounds of the predicted class first)", "novelty",
         note=ratio("novelty_prev", "novelty", "novelty_batch2"))
    line("  tracking (given probabilities)", "tracking", TRACK_TARGET,
         ratio("tracking_batch2", "tracking"))
    line("  tracking, batch2 ((m, k) rows)", "tracking_batch2")
    line("  tracking, the per-frame loop (the reference)", "loop",
         note=f"  (x{took['loop'][1] / took['tracking'][1]:.1f} the vectorised CPU time)")
    print(f"same features as the previous code bit for bit: {same}; same probabilities: "
          f"{same_probs}; same untaught frames (now, batch2, every class): {same_untaught}; "
          f"same events (now, batch2, batch2's tracking, previous): {same_events}")
    print(f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
