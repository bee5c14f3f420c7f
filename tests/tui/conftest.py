"""Fixtures of the TUI tests: the Spanish grammar and a small real model."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def grammar():
    from poseapp.speech.grammar import Grammar

    return Grammar.load("es")


@pytest.fixture(scope="session")
def model():
    """A small real model trained on simulated frames of one person (three poses)."""
    from poseapp.learning.tree import PoseModel
    from poseapp.sim.simulator import Person, simulate_batch

    labels = ["STAND_TURNED_LEFT", "STAND_TURNED_FORWARD", "SIT_LOOKING_RIGHT"]
    batch = simulate_batch([Person(1.72, seed=1)], labels, seconds_per_pose=4, seed=1)
    return PoseModel(feature_set="body", ccp_alpha=0.0).fit(batch)
