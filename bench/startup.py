"""How fast `poseapp --help` and `poseapp --version` answer (target: under 0.3 s).

    python bench/startup.py [--runs 20]

Runs the installed console script (and `python -m poseapp`) as a user would, in fresh
processes, and prints the median and worst wall time.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import time


def timed(cmd: list[str], runs: int) -> list[float]:
    out = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        out.append(time.perf_counter() - start)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20)
    args = parser.parse_args()
    script = shutil.which("poseapp")
    cases = [("python -m poseapp --help", [sys.executable, "-m", "poseapp", "--help"])]
    if script:
        cases += [
            ("poseapp --help", [script, "--help"]),
            ("poseapp --version", [script, "--version"]),
        ]
    print(f"{'command':28} {'median s':>9} {'max s':>7}")
    for name, cmd in cases:
        times = timed(cmd, args.runs)
        print(f"{name:28} {statistics.median(times):9.3f} {max(times):7.3f}")


if __name__ == "__main__":
    main()
