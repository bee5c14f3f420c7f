"""Helpers and fixtures of the TUI tests (imported by the test modules: a conftest.py here
would shadow tests/conftest.py): the grammar, a small real model, simulated people, a fixed stick figure (snapshots depend on the
TUI only), and pilot helpers."""

from __future__ import annotations

import time

import numpy as np
import pytest

from poseapp.skeleton import JOINT_INDEX


@pytest.fixture(scope="session", name="grammar")
def grammar_fixture():
    from poseapp.speech.grammar import Grammar

    return Grammar.load("es")


@pytest.fixture(scope="session", name="model")
def model_fixture():
    """A small real model trained on simulated frames of one person (three poses)."""
    from poseapp.learning.tree import PoseModel
    from poseapp.sim.people import Person
    from poseapp.sim.recordings import simulate_batch

    labels = ["STAND_TURNED_LEFT", "STAND_TURNED_FORWARD", "SIT_LOOKING_RIGHT"]
    batch = simulate_batch([Person(1.72, seed=1)], labels, seconds_per_pose=4, seed=1)
    return PoseModel(feature_set="body", ccp_alpha=0.0).fit(batch)


def simulator(seed: int = 1, height: float = 1.70):
    from poseapp.sim.people import Person
    from poseapp.sim.simulator import BodySimulator

    return BodySimulator(Person(height, seed=seed), seed=seed)


def stick_figure(t: float, user: int = 1, dx: float = 0.0):
    """A fixed standing figure (no simulator: the snapshot depends on the TUI only)."""
    from poseapp.skeleton import N_JOINTS, Frame

    points = {
        "head": (0.0, 0.55, 2.6), "neck": (0.0, 0.35, 2.6), "torso": (0.0, 0.05, 2.6),
        "left_shoulder": (0.18, 0.33, 2.6), "left_elbow": (0.45, 0.33, 2.6),
        "left_hand": (0.7, 0.33, 2.6), "right_shoulder": (-0.18, 0.33, 2.6),
        "right_elbow": (-0.22, 0.05, 2.6), "right_hand": (-0.24, -0.2, 2.6),
        "left_hip": (0.1, -0.2, 2.6), "left_knee": (0.12, -0.58, 2.6),
        "left_foot": (0.13, -0.96, 2.6), "right_hip": (-0.1, -0.2, 2.6),
        "right_knee": (-0.12, -0.58, 2.6), "right_foot": (-0.13, -0.96, 2.6),
    }
    pos = np.array([points[name] for name in sorted(JOINT_INDEX, key=JOINT_INDEX.get)])
    pos[:, 0] += dx
    orient = np.tile([0.0, 0.0, 0.0, 1.0], (N_JOINTS, 1))
    return Frame(t=t, user=user, pos=pos, orient=orient, conf=np.ones(N_JOINTS))


async def type_phrase(pilot, text: str) -> None:
    """As a person would: Enter opens the phrase box, type, Enter sends and closes it.

    The words are inserted at the cursor in one go (pressing each key is slow in Pilot).
    """
    from poseapp.tui.widgets.phrase_box import PhraseBox

    await pilot.press("enter")
    box = pilot.app.screen.query_one(PhraseBox)
    assert box.has_focus and box.is_open
    box.insert_text_at_cursor(text)
    await pilot.press("enter")
    assert box.value == "" and not box.is_open and not box.has_focus


async def teach_poses(pilot, driver, grammar, labels) -> None:
    """Each of ``labels`` in turn: the simulated body takes the pose, its phrase is typed and
    held 3 s (the teach screen's simulator on ``driver``'s manual clock)."""
    await pilot.pause()
    control = pilot.app.screen.control
    for label in labels:
        control.sim.set_pose(label)
        driver.advance(1.0)
        await type_phrase(pilot, grammar.phrase(label))
        driver.advance(3.0)
        await pilot.pause()


async def wait_for(pilot, condition, timeout: float = 90.0) -> None:
    """Until ``condition()`` holds; ``timeout`` is a hang guard only (a training child fed
    50x a session's frames took over 30 s to reach the screen at load 8-10)."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError("the screen did not get there in time")
        await pilot.pause(0.05)


def log_text(log) -> str:
    """A RichLog's text with its wrapped lines joined again."""
    return " ".join(" ".join(str(line.text) for line in log.lines).split())


def shown(static, width: int = 120) -> str:
    """What a Static shows, as plain text (also for Rich tables)."""
    import io

    from rich.console import Console

    console = Console(width=width, file=io.StringIO(), record=True, color_system=None)
    console.print(static.content)
    return console.export_text()


async def open_view(pilot, screen, tab: str, selector: str) -> str:
    """Show one view of the results screen (``tab``: tree | confusion | features) with the
    arrow keys, as a person would, and return what ``selector`` there shows."""
    from textual.widgets import TabbedContent

    tabs = screen.query_one(TabbedContent)
    for _ in range(len(screen.TABS)):
        if tabs.active == f"tab-{tab}":
            break
        await pilot.press("right")
    await pilot.pause()
    assert tabs.active == f"tab-{tab}"
    return shown(screen.query_one(selector), width=200)
