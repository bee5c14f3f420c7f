"""describe()'s heading says what the tree is: the quick first tree is unpruned and not yet
cross-validated; the final tree says whether it was pruned; too little data says so."""

from __future__ import annotations

import numpy as np
import pytest

from poseapp.events import ALL_LABELS
from poseapp.learning.tree import PoseModel
from poseapp.learning.tree.export import export_text, tree_heading
from poseapp.sim.people import random_people
from poseapp.sim.recordings import simulate_batch

HEAD = "poseapp decision tree (C4.5-like, "


@pytest.fixture(scope="module")
def batch():
    return simulate_batch(random_people(3, seed=6), ALL_LABELS[:6], 2.0, seed=6)


def heading(model: PoseModel) -> str:
    lines = model.describe().splitlines()
    assert lines[1] == "-" * len(lines[0])  # the rule under it as long as the heading
    return lines[0]


def test_the_quick_tree_is_headed_unpruned_and_not_cross_validated(batch):
    quick = PoseModel(cross_validate=False).fit(batch)
    assert heading(quick) == HEAD + "unpruned first tree, not cross-validated yet)"
    assert "pruned)" not in quick.describe()


def test_the_final_tree_says_whether_it_was_pruned(batch):
    final = PoseModel().fit(batch)
    assert final.training_summary["ccp_alpha"] > 0  # (this data: cross-validation prunes)
    assert heading(final) == HEAD + "pruned, cross-validated)"
    unpruned = PoseModel(ccp_alpha=0.0).fit(batch)
    assert heading(unpruned) == HEAD + "unpruned, cross-validated)"
    # the same tree as the quick one, only the heading differs
    quick = PoseModel(cross_validate=False).fit(batch)
    assert unpruned.describe(heading=False) == quick.describe(heading=False)
    assert unpruned.describe() != quick.describe()


def test_too_little_data_to_cross_validate_says_so(batch):
    one_group = PoseModel().fit(batch, groups=np.zeros(len(batch), dtype=int))
    assert one_group.training_summary["cross_validation"] is None
    assert heading(one_group) == HEAD + "unpruned, too little data to cross-validate)"


def test_the_heading_survives_the_model_file(batch, tmp_path):
    quick = PoseModel(cross_validate=False).fit(batch)
    quick.save(tmp_path / "m.json")
    assert PoseModel.load(tmp_path / "m.json").describe() == quick.describe()


def test_a_tree_without_a_summary_claims_nothing(batch):
    model = PoseModel(cross_validate=False).fit(batch)
    text = export_text(model.tree_, model.feature_names, list(model.classes_))
    assert text.splitlines()[0] == tree_heading({}) == "poseapp decision tree (C4.5-like)"
    assert text.split("\n\n", 1)[1] == model.describe(heading=False)
