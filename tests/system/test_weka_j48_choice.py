"""Against the real reference: ``--split j48`` chooses the splits Weka 3.6's J48 chooses."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import require, require_program

from poseapp.learning.arff import write_arff
from poseapp.learning.tree.builder import J48_CHOICE, grow_tree

WEKA_JAR = Path("/usr/share/java/weka.jar")
_TEST = re.compile(r"^[|\s]*(f\d) <= (-?[\d.]+)")


@pytest.mark.parametrize("seed", range(3))
def test_the_first_splits_are_weka_j48s(tmp_path, seed):
    java = require_program("java")
    require(WEKA_JAR.exists(), f"{WEKA_JAR} missing (Debian package weka)")
    rng = np.random.default_rng(seed)
    k, n = 4, 300 + 100 * seed
    y = rng.integers(0, k, n)
    x = rng.normal(size=(n, 6)) + np.outer(y, [0.0, 0.4, 1.0, 0.2, 0.0, 0.5])
    # f4 sets class 0 apart (an unbalanced split, the best gain ratio); f0 halves the classes
    # with a few mistakes (a balanced split, the best plain gain)
    x[:, 4] = (y == 0) * 3.0 + rng.normal(scale=0.3, size=n)
    x[:, 0] = (y >= 2) * 3.0 + rng.normal(scale=0.3, size=n) + 3.0 * (rng.random(n) < 0.04)
    x = x.astype(np.float32)
    names = [f"f{i}" for i in range(6)]
    write_arff(tmp_path / "d.arff", "d", names, x, np.array([f"C{v}" for v in y], dtype=object),
               [f"C{i}" for i in range(k)])
    done = subprocess.run([java, "-Xmx512m", "-cp", str(WEKA_JAR), "weka.classifiers.trees.J48",
                           "-U", "-no-cv", "-t", str(tmp_path / "d.arff")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    weka = [m.groups() for m in map(_TEST.match, done.stdout.splitlines()) if m]
    tree, _ = grow_tree(x, y, k, None, J48_CHOICE)
    # Weka prints the root, then its left child (depth first): nodes 0 and 1 here
    for node, (feature, value) in zip((0, int(tree.children_left[0])), weka[:2], strict=True):
        assert names[tree.feature[node]] == feature
        # J48 moves its threshold down to the training value just below the midpoint
        column = np.sort(x[:, tree.feature[node]].astype(np.float64))
        below = column[column <= tree.threshold[node]].max()
        assert float(value) == pytest.approx(below, abs=1e-6)
    plain, _ = grow_tree(x, y, k, None, 0.0)
    assert plain.feature[0] != tree.feature[0]  # the plain best gain would split elsewhere
