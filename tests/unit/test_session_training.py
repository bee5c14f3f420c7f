"""The teaching session trains in two steps (the tree at once, then its cross-validation),
on the frames it holds in memory, here or in a child process; `poseapp train SESSION_DIR`
gives the same model, and a dying training child loses nothing."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import numpy as np
import pytest

from poseapp import records
from poseapp.cli import main
from poseapp.events import ALL_LABELS, Utterance
from poseapp.learning.tree import PoseModel
from poseapp.session import store
from poseapp.session.runner import TranscriptFeed, run_teach
from poseapp.session.script import iter_script_frames, load_script
from poseapp.session.teach import TeachSession, TeachSettings
from poseapp.session.training import TrainingError, fit_here, fit_in_child
from poseapp.sim.people import random_people
from poseapp.sim.recordings import simulate_batch
from poseapp.speech.grammar import Grammar

DATA = Path(__file__).resolve().parents[1] / "data"
ES = Grammar.load("es")


def quick() -> tuple[list, list[Utterance]]:
    script = load_script(DATA / "es-quick.script")
    return list(iter_script_frames(script)), script.transcript()


def same_batch(a, b) -> None:
    """Two FrameBatches hold exactly the same frames (values, order, labels)."""
    assert len(a) == len(b)
    for name in ("t", "user", "pos", "orient", "conf"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert list(a.labels) == list(b.labels)


class Recorder:
    def __init__(self) -> None:
        self.records: list[dict] = []

    def __call__(self, record: dict) -> None:
        self.records.append(record)

    def kinds(self) -> list[str]:
        return [r["event"] for r in self.records]


@pytest.fixture(scope="module")
def batch():
    """18 poses held by one simulated person: the cross-validation takes a while."""
    return simulate_batch(random_people(1, seed=11), ALL_LABELS, 6.0, seed=11)


def labelled(b):
    return b.select(b.tracked & np.array([v is not None for v in b.labels]))


def teach(session: TeachSession, b) -> None:
    """Say each pose (or "cambio") as the simulated person takes it, then "para"."""
    previous = None
    for frame in b:
        if frame.label != previous:
            t = frame.t - 0.05
            text = "cambio" if frame.label is None else ES.phrase(frame.label)
            session.on_speech(Utterance(t - 0.01, t, text))
            previous = frame.label
        session.on_frame(frame)
    session.on_speech(Utterance(session.now + 0.1, session.now + 0.5, "para"))


def test_the_tree_comes_first_then_its_cross_validation_and_train_agrees(tmp_path):
    frames, said = quick()
    said.insert(2, Utterance(7.0, 7.6, "borra eso"))  # an UNDO: frames dropped on the way
    out = tmp_path / "s"
    emitted = Recorder()
    session = TeachSession(out, ES, emit=emitted)
    result = run_teach(session, frames, TranscriptFeed(said))
    kinds = emitted.kinds()
    trained = records.Trained.from_json(emitted.records[kinds.index("trained")])
    validated = records.CrossValidated.from_json(emitted.records[kinds.index("cross_validated")])
    assert kinds.index("trained") < kinds.index("cross_validated") == len(kinds) - 1
    assert trained.cv_accuracy is None and validated.cv_accuracy is not None
    assert validated.model == trained.model == str(out / store.MODEL)
    saved = PoseModel.load(out / store.MODEL)
    assert saved.training_summary["cross_validation"] is not None
    assert result.model_path == out / store.MODEL
    # `poseapp train SESSION_DIR` re-reads the folder: the very same tree
    assert main(["train", str(out), "-o", str(tmp_path / "m.json")]) == 0
    retrained = PoseModel.load(tmp_path / "m.json")
    assert retrained.describe() == saved.describe() == session.model.describe()
    assert validated.tree == saved.training_summary["tree"]


def test_the_frames_in_memory_are_the_folder_read_back(tmp_path):
    """UNDO, delete, re-record, resume: what the session trains on equals the re-read."""
    frames, said = quick()
    said.insert(2, Utterance(7.0, 7.6, "borra eso"))
    out = tmp_path / "s"
    session = TeachSession(out, ES)
    for frame in frames[:300]:
        session.on_frame(frame)
    session.delete_pose("STAND_TURNED_FORWARD")
    for frame in frames[300:]:
        session.on_frame(frame)
    session.trainer.close()
    # (the session is still open: compare before training)
    same_batch(session.trainer.labelled_batch(), store.load_session(out)[0])
    session.abandon()

    resumed = TeachSession(out, ES, resume=True)
    offset = resumed.offset
    for frame in frames[:200]:
        resumed.on_frame(type(frame)(frame.t, frame.user, frame.pos, frame.orient, frame.conf))
    resumed.on_speech(Utterance(0.3 + offset, 0.9 + offset, "de pie girado al frente"))
    for frame in frames[200:400]:
        resumed.on_frame(frame)
    resumed.rerecord("SIT_POINTING_RIGHT")
    resumed.trainer.close()
    same_batch(resumed.trainer.labelled_batch(), store.load_session(out)[0])
    resumed.abandon()


def test_validate_later_saves_the_tree_then_the_cross_validated_model(tmp_path):
    frames, said = quick()
    out = tmp_path / "s"
    emitted = Recorder()
    session = TeachSession(out, ES, emit=emitted, validate_later=True)
    run_teach(session, frames, TranscriptFeed(said))
    assert session.validation_pending and "cross_validated" not in emitted.kinds()
    first = PoseModel.load(out / store.MODEL)  # the one tree, already on disk
    assert first.training_summary["cross_validation"] is None
    again = PoseModel(ccp_alpha=0.0).fit(store.load_session(out)[0])
    assert first.describe(heading=False) == again.describe(heading=False)
    session.complete_training()
    assert not session.validation_pending and emitted.kinds()[-1] == "cross_validated"
    assert PoseModel.load(out / store.MODEL).training_summary["cross_validation"] is not None
    assert store.read_events(out / store.EVENTS).of(records.CrossValidated)


def test_a_child_process_fits_the_same_two_models(batch):
    here = [m.to_payload() for m in fit_here(labelled(batch), "body", "es")]
    child = [m.to_payload() for m in fit_in_child(labelled(batch), "body", "es")]
    assert len(here) == len(child) == 2
    for a, b in zip(here, child, strict=True):
        for key in ("training",):
            a[key].pop("date"), b[key].pop("date")
        assert a == b
    assert here[0]["training"]["cross_validation"] is None
    assert here[1]["training"]["cross_validation"]["accuracy"] > 0.5


def test_an_error_in_the_child_is_one_line(batch):
    one_label = batch.select(batch.labels == "SIT_TURNED_LEFT")
    with pytest.raises(TrainingError, match="only one label") as info:
        list(fit_in_child(one_label, "body", "es"))
    assert "\n" not in str(info.value)


def killed_after(n: int):
    """A fit that runs in a child process killed (SIGKILL) after its ``n``-th model."""

    def fit(batch, feature_set, language):
        stages = fit_in_child(batch, feature_set, language)
        if n == 0:
            os.kill(stages.process.pid, signal.SIGKILL)
        for got, model in enumerate(stages, 1):
            yield model
            if got == n:
                os.kill(stages.process.pid, signal.SIGKILL)

    return fit


def test_a_killed_training_child_before_the_tree_keeps_the_session(tmp_path):
    frames, said = quick()
    out = tmp_path / "s"
    session = TeachSession(out, ES, fit=killed_after(0))
    result = run_teach(session, frames, TranscriptFeed(said))
    assert result.model_path is None and not (out / store.MODEL).exists()
    warnings = [w.message for w in store.read_events(out / store.EVENTS).of(records.Warning)]
    assert any("no model was trained" in w and f"poseapp train {out}" in w for w in warnings)
    assert main(["train", str(out), "-o", str(tmp_path / "m.json")]) == 0


def test_a_killed_training_child_during_cross_validation_keeps_the_tree(tmp_path, batch):
    out = tmp_path / "s"
    emitted = Recorder()
    session = TeachSession(out, ES, TeachSettings(settle=0.0), emit=emitted,
                           fit=killed_after(1))
    teach(session, batch)  # 18 poses: the child is still cross-validating when killed
    assert session.finished and len(session.result().counts) == 18
    assert "trained" in emitted.kinds() and "cross_validated" not in emitted.kinds()
    assert PoseModel.load(out / store.MODEL).training_summary["cross_validation"] is None
    warnings = [r["message"] for r in emitted.records if r["event"] == "warning"]
    assert any("cross-validation did not finish" in w for w in warnings)
    assert session.closed
