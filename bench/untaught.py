"""Untaught poses: 9 of the 18 simulator poses taught by one person, all 18 shown by others.

Reports the fraction of untaught frames that recognition rejects ("none of the taught
poses", UNKNOWN) and the fraction of taught frames of other people it wrongly rejects, for
the default threshold and a few others. Targets (issue 11): >= 90 % and <= 2 %.

Run: python bench/untaught.py [--trainers 3] [--seconds 10]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from poseapp.events import ALL_LABELS  # noqa: E402
from poseapp.learning.novelty import THRESHOLD_FACTOR  # noqa: E402
from poseapp.learning.tree import PoseModel  # noqa: E402
from poseapp.sim.simulator import random_people, simulate_batch  # noqa: E402


def labelled(batch):
    return batch.select(batch.tracked & np.array([v is not None for v in batch.labels]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trainers", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()
    taught = list(ALL_LABELS[::2])
    print(f"taught: {', '.join(taught)}")
    factors = sorted({THRESHOLD_FACTOR, 1.0, 1.5, 3.0, 4.0})
    print(f"{'trainer':>7} " + " ".join(f"{'x' + str(f):>17}" for f in factors)
          + "   (untaught rejected / taught rejected)")
    totals = {f: [0, 0, 0, 0] for f in factors}
    others = labelled(simulate_batch(random_people(6, seed=900), ALL_LABELS, 3.0, wander=True,
                                     seed=900))
    for trainer in range(args.trainers):
        person = random_people(1, seed=100 + trainer)
        train = labelled(simulate_batch(person, taught, args.seconds, wander=True,
                                        seed=100 + trainer))
        model = PoseModel().fit(train)
        x = model.features(others)
        is_taught = np.isin(others.labels.astype(str), taught)
        predicted = np.argmax(model.predict_proba_features(x), axis=1)
        score = model.novelty_.score(x, predicted)
        base = model.novelty_.threshold / THRESHOLD_FACTOR
        cells = []
        for f in factors:
            rejected = score > base * f
            u, t = rejected[~is_taught], rejected[is_taught]
            totals[f][0] += int(u.sum())
            totals[f][1] += len(u)
            totals[f][2] += int(t.sum())
            totals[f][3] += len(t)
            cells.append(f"{100 * u.mean():6.1f} % / {100 * t.mean():4.1f} %")
        print(f"{trainer + 1:>7} " + " ".join(f"{c:>17}" for c in cells))
    cells = [f"{100 * a / b:6.1f} % / {100 * c / d:4.1f} %" for a, b, c, d in totals.values()]
    print(f"{'all':>7} " + " ".join(f"{c:>17}" for c in cells))
    print(f"default factor: x{THRESHOLD_FACTOR}; test: {len(others)} frames of 6 other people")


if __name__ == "__main__":
    main()
