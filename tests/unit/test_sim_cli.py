"""`poseapp simulate`: labeled frame files from the simulator."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import numpy as np
import pytest

from poseapp.cli import main
from poseapp.events import ALL_LABELS
from poseapp.formats.jsonl import read_batch


def test_simulate_writes_a_labeled_frame_file(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "d2.jsonl.gz"
    labels = "STAND_TURNED_LEFT,stand_turned_forward,STAND_TURNED_RIGHT"
    code = main(["simulate", "-o", str(out), "--labels", labels, "--users", "2",
                 "--seconds-per-pose", "1.5", "--stay", "--seed", "4", "--rate", "15"])
    assert code == 0
    summary = capsys.readouterr().out.strip()
    assert summary.startswith("wrote ") and "2 users" in summary and "3 labels" in summary
    assert str(out) in summary and "15 Hz" in summary
    with gzip.open(out, "rt") as stream:
        header = json.loads(stream.readline())
    assert header["format"] == "poseapp-frames" and header["seed"] == 4
    assert len(header["people"]) == 2 and {"height", "pointing_arm"} <= set(header["people"][0])
    batch, skipped = read_batch(out)
    assert skipped == []
    assert f"wrote {len(batch)} frames" in summary
    assert sorted(np.unique(batch.user)) == [1, 2]
    named = {label for label in batch.labels if label is not None}
    assert named == {"STAND_TURNED_LEFT", "STAND_TURNED_FORWARD", "STAND_TURNED_RIGHT"}
    assert None in set(batch.labels)
    np.testing.assert_allclose(np.diff(batch.t[batch.user == 1]), 1 / 15, atol=2e-4)
    # the same seed gives the same file
    again = tmp_path / "again.jsonl.gz"
    main(["simulate", "-o", str(again), "--labels", labels, "--users", "2",
          "--seconds-per-pose", "1.5", "--seed", "4", "--rate", "15"])
    assert gzip.decompress(again.read_bytes()) == gzip.decompress(out.read_bytes())


def test_simulate_all_labels_wandering_with_glitches(tmp_path: Path) -> None:
    out = tmp_path / "d1.jsonl"
    assert main(["simulate", "-o", str(out), "--all-labels", "--wander",
                 "--seconds-per-pose", "0.5", "--glitches", "20", "--seed", "1"]) == 0
    batch, _ = read_batch(out)
    assert {label for label in batch.labels if label is not None} == set(ALL_LABELS)
    assert (~batch.tracked).any()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--labels", "STAND_DANCING_LEFT"], "unknown pose 'STAND_DANCING_LEFT'"),
        (["--users", "0"], "--users must be at least 1"),
        (["--seconds-per-pose", "0"], "--seconds-per-pose must be positive"),
        (["--rate", "0"], "--rate must be between"),
    ],
)
def test_simulate_rejects_bad_arguments(
    tmp_path: Path, capsys: pytest.CaptureFixture, args: list[str], message: str
) -> None:
    out = tmp_path / "x.jsonl"
    assert main(["simulate", "-o", str(out), *args]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_simulate_never_overwrites_without_force(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "keep.jsonl"
    out.write_text("precious\n")
    assert main(["simulate", "-o", str(out), "--seconds-per-pose", "0.2"]) == 2
    assert "exists" in capsys.readouterr().err
    assert out.read_text() == "precious\n"
    assert main(["simulate", "-o", str(out), "--labels", "SIT_TURNED_LEFT",
                 "--seconds-per-pose", "0.2", "--force"]) == 0
    assert read_batch(out)[0].labels[-1] == "SIT_TURNED_LEFT"
    assert main(["simulate", "-o", str(tmp_path / "no" / "dir.jsonl")]) == 2
    assert main(["simulate", "-o", str(tmp_path / "frames.txt")]) == 2
