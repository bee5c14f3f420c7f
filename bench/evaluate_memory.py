"""Peak memory of `poseapp evaluate` on a big frame file: read whole (the old way, still used
for ARFF/CSV datasets and session folders) against streamed in chunks, side by side in one run.

    python bench/evaluate_memory.py --frames big.jsonl.gz --model m.json
    python bench/evaluate_memory.py --seconds-per-pose 45   # simulates ~305k frames first

Each way runs in its own child process and reports its peak RSS (``ru_maxrss``) and time;
the two reports are compared figure by figure (they must be equal, floats included).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = r"""
import json, resource, sys, time
from poseapp.cli._common import load_model
from poseapp.cli.evaluate import _evaluate_loaded, evaluate_stream
way, model_path, paths = sys.argv[1], sys.argv[2], sys.argv[3:]
model = load_model(model_path)
counts = model.training_summary.get("frames_per_label") or {}
train = [counts.get(c, 0) for c in model.classes_] if counts else None
start = time.perf_counter()
if way == "whole":
    report, novelty = _evaluate_loaded(model, paths, train)
else:
    report, novelty = evaluate_stream(model, paths, train)
seconds = time.perf_counter() - start
print(json.dumps({"peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "seconds": seconds, "frames": report.total + sum(report.left_out.values()),
                  "report": {**report.to_dict(), **novelty}}))
"""


def _poseapp(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "poseapp", *args], check=True,
                   stdout=subprocess.DEVNULL)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", help="frame file to evaluate (default: simulate one)")
    ap.add_argument("--model", help="model file (default: train one on a small simulation)")
    ap.add_argument("--seconds-per-pose", type=float, default=45.0,
                    help="for the simulated file: 12 users x 18 poses (default 45: ~305k frames)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        frames = args.frames
        if frames is None:
            frames = str(work / "big.jsonl.gz")
            _poseapp("simulate", "-o", frames, "--all-labels", "--users", "12", "--wander",
                     "--seconds-per-pose", str(args.seconds_per_pose), "--seed", "3")
        model = args.model
        if model is None:
            model = str(work / "m.json")
            _poseapp("simulate", "-o", str(work / "train.jsonl.gz"), "--all-labels",
                     "--users", "3", "--seconds-per-pose", "4", "--seed", "1")
            _poseapp("train", str(work / "train.jsonl.gz"), "-o", model)
        results = {}
        for way in ("whole", "stream"):
            out = subprocess.run([sys.executable, "-c", CHILD, way, model, frames],
                                 check=True, capture_output=True, text=True).stdout
            results[way] = json.loads(out)
            r = results[way]
            print(f"{way:>6}: {r['frames']:>9,} frames  peak {r['peak_mb']:8.1f} MB  "
                  f"{r['seconds']:6.1f} s")
        same = results["whole"]["report"] == results["stream"]["report"]
        print(f"reports identical: {same}; peak ratio whole/stream "
              f"{results['whole']['peak_mb'] / results['stream']['peak_mb']:.1f}x")
        return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
