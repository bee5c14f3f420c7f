"""The thesis's pilot experiment (chapter 5) on simulated people.

One trainer records STAND_TURNED_{LEFT,FORWARD,RIGHT}, either staying at the centre of the
user area (D2) or moving around it (D1); a decision tree (entropy, min_samples_leaf=2, like
J48) is trained on raw features and tested on 12 other people who wander. Repeated for several
trainers (and 3 tree seeds each, since sklearn breaks ties between equally good splits at
random). Thesis: D1 92.6 % (M1 = M2), D2 56.3 % (all, M3) / 70.0 % (orientation, M4).

Run: python bench/sim_thesis_protocol.py [--trainers N] [--seconds S]
"""

from __future__ import annotations

import argparse

import numpy as np
from sklearn.tree import DecisionTreeClassifier

from poseapp.sim.people import random_people
from poseapp.sim.recordings import simulate_batch
from poseapp.skeleton import FrameBatch

LABELS = ["STAND_TURNED_LEFT", "STAND_TURNED_FORWARD", "STAND_TURNED_RIGHT"]


def raw_features(batch: FrameBatch, kind: str) -> np.ndarray:
    n = len(batch)
    parts = {
        "all": [batch.pos, batch.orient, batch.conf[:, :, None]],
        "orientation": [batch.orient, batch.conf[:, :, None]],
        "position": [batch.pos],
    }[kind]
    return np.concatenate(parts, axis=2).reshape(n, -1)


def usable(batch: FrameBatch) -> FrameBatch:
    return batch.select(np.array([label is not None for label in batch.labels]) & batch.tracked)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--trainers", type=int, default=8)
    parser.add_argument("--seconds", type=float, default=20.0, help="seconds per pose")
    args = parser.parse_args()
    kinds = ["position", "all", "orientation"]
    try:
        from poseapp.learning.features import compute_features

        kinds.append("body")
    except ImportError:
        compute_features = None
    testers = random_people(12, seed=1000)
    test = usable(simulate_batch(testers, LABELS, args.seconds, wander=True, seed=2000, shuffle=True))
    truth = test.labels.astype(str)
    cache = {}

    def features(batch: FrameBatch, kind: str, key: str) -> np.ndarray:
        if (key, kind) not in cache:
            cache[(key, kind)] = (compute_features(kind, batch) if kind == "body"
                                  else raw_features(batch, kind))
        return cache[(key, kind)]

    results: dict[tuple[str, str], list[float]] = {}
    for trainer_seed in range(args.trainers):
        trainer = random_people(1, seed=trainer_seed)
        for dataset, wander in (("D2 stay", False), ("D1 wander", True)):
            train = usable(simulate_batch(trainer, LABELS, args.seconds, wander, seed=trainer_seed + 50))
            key = f"{trainer_seed}{dataset}"
            for kind in kinds:
                accs = []
                for tree_seed in range(3):
                    tree = DecisionTreeClassifier(criterion="entropy", min_samples_leaf=2,
                                                  random_state=tree_seed)
                    tree.fit(features(train, kind, key), train.labels.astype(str))
                    accs.append(float((tree.predict(features(test, kind, "test")) == truth).mean()))
                results.setdefault((dataset, kind), []).append(float(np.mean(accs)))
    print(f"test: 12 wandering people, {len(test)} frames; {args.trainers} trainers x 3 tree seeds")
    print(f"{'train set':10s} {'features':12s} {'mean':>6s} {'min':>6s} {'max':>6s}  per trainer")
    for (dataset, kind), accs in results.items():
        print(f"{dataset:10s} {kind:12s} {np.mean(accs):6.1%} {np.min(accs):6.1%} {np.max(accs):6.1%}  "
              + " ".join(f"{a:.2f}" for a in accs))


if __name__ == "__main__":
    main()
