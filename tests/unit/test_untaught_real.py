"""Untaught poses on real recordings: a narrow teacher (one UTKinect person's sitting and
standing, about 25 frames) and other people's sitting and standing, another day's chair
(excerpts in tests/data/utkinect)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from poseapp.formats.cad60 import read_cad60
from poseapp.formats.utkinect import read_utkinect
from poseapp.learning.novelty import PosePartsModel, _parts
from poseapp.learning.tree import PoseModel
from poseapp.skeleton import FrameBatch

DATA = Path(__file__).resolve().parents[1] / "data" / "utkinect"


def plain(name: str) -> FrameBatch:
    """The first and last 20 % of a sitDown / standUp recording, labelled as
    bench/cross_sensor.py labels them (sitDown: STAND then SIT; standUp the reverse)."""
    batch = read_utkinect(DATA / f"{name}.txt")
    n = len(batch)
    k = max(1, round(0.2 * n))
    labels = np.full(n, None, dtype=object)
    first, last = ("STAND", "SIT") if name.startswith("sitDown") else ("SIT", "STAND")
    labels[:k], labels[-k:] = first, last
    batch.labels = labels
    return batch.select(np.array([v is not None for v in labels]))


def test_a_teacher_seated_turned_to_the_sensor_accepts_people_who_face_it():
    """Person 9 sits turned about 40 degrees from the sensor and stands less turned: the
    facing of one sitting and one standing class is where the chair stood, not a taught
    direction, so people 1 and 2, who face the sensor, are not "none of the taught poses"
    (before: 89-100 % of their frames were)."""
    teacher = FrameBatch.concat([plain("sitDown_s09_e01"), plain("standUp_s09_e01")])
    model = PoseModel().fit(teacher)
    novelty = model.novelty_
    angles, _, _ = _parts(model.features(teacher), novelty.index)
    sat = teacher.labels == "SIT"
    assert np.nanmedian(angles[sat, 0]) < -30.0  # the teacher sits turned
    assert np.isnan(novelty.lo[:, 0]).all()  # facing is not judged
    for name in ("sitDown_s01_e01", "standUp_s02_e01"):
        others = plain(name)
        assert (model.predict(others) == others.labels).all()
        assert not model.untaught(model.features(others)).any(), name


def test_a_teacher_on_a_chair_accepts_sitting_on_a_low_couch():
    """Person 9 sat on a chair, thighs 30-40 degrees below the horizontal; CAD-60 subject 1,
    talking on a couch (another sensor, another room), holds them 5-10 degrees above it. A
    seated thigh's cone reaches up to SEATED_THIGH_TOP_DEG (before: 90 % of those frames
    were "none of the taught poses"), and its lower edge stays, so standing is still far."""
    teacher = FrameBatch.concat([plain("sitDown_s09_e01"), plain("standUp_s09_e01")])
    model = PoseModel().fit(teacher)
    couch = read_cad60(DATA.parent / "cad60" / "0512174513.txt", label="SIT")
    couch = couch.select(couch.tracked)
    assert len(couch) > 100
    assert (model.predict(couch) == "SIT").all()
    assert not model.untaught(model.features(couch)).any()
    sat = model.features(teacher.select(teacher.labels == "SIT"))
    sitting_only = PosePartsModel.fit(sat, np.zeros(len(sat), int), 1, model.feature_names)
    standing = plain("standUp_s02_e01")
    standing = standing.select(standing.labels == "STAND")
    assert sitting_only.untaught(model.features(standing)).all()
