"""UTKinect-Action3D import: real Kinect SDK v1 files (excerpts in tests/data/utkinect)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from poseapp.formats.utkinect import JOINT_MAP, read_utkinect
from poseapp.learning.features import compute_features, feature_names
from poseapp.skeleton import JOINT_INDEX as J
from poseapp.skeleton import N_JOINTS

DATA = Path(__file__).resolve().parents[1] / "data" / "utkinect"
SIT_DOWN = DATA / "sitDown_s01_e01.txt"


def test_reads_positions_only_frames():
    batch = read_utkinect(SIT_DOWN, label="X")
    assert len(batch) == 40 and batch.pos.shape == (40, N_JOINTS, 3)
    assert not batch.has_orient.any() and (batch.conf == 1).all()
    assert set(batch.labels) == {"X"}
    np.testing.assert_allclose(np.diff(batch.t), 1 / 30)
    assert len(JOINT_MAP) == N_JOINTS - 1  # the torso is made from two SDK joints
    raw = np.loadtxt(SIT_DOWN).reshape(-1, 20, 3)
    np.testing.assert_allclose(batch.pos[:, J["head"]], raw[:, 3] * [-1, 1, 1])
    np.testing.assert_allclose(batch.pos[:, J["torso"]], 0.5 * (raw[:, 2] + raw[:, 0]) * [-1, 1, 1])
    np.testing.assert_allclose(batch.pos[:, J["left_foot"]], raw[:, 14] * [-1, 1, 1])  # ankle


def test_sides_and_axes_follow_from_the_data():
    """Seated at the end of sitDown, the knees point at the sensor (the person faces it), and
    in poseapp's frame a person facing the sensor has their own left at the larger x."""
    batch = read_utkinect(SIT_DOWN)
    end = batch.pos[-8:]
    assert (end[:, [J["left_knee"], J["right_knee"]], 2].mean(1)
            < end[:, [J["left_hip"], J["right_hip"]], 2].mean(1) - 0.1).all()
    assert (batch.pos[:, J["left_shoulder"], 0] > batch.pos[:, J["right_shoulder"], 0]).all()
    assert (batch.pos[:, J["head"], 1] > batch.pos[:, J["torso"], 1]).all()
    x = compute_features("body", batch)
    yaw = x[:, feature_names("body").index("torso_yaw")]
    assert np.abs(np.median(yaw)) < 30  # facing the sensor, not away from it
    raw = read_utkinect(SIT_DOWN, sides="raw")
    assert (raw.pos[:, J["left_shoulder"], 0] < raw.pos[:, J["right_shoulder"], 0]).all()
    swap = read_utkinect(SIT_DOWN, sides="swap")
    np.testing.assert_allclose(swap.pos[:, J["left_shoulder"]], raw.pos[:, J["right_shoulder"]])


def test_seated_thighs_read_seated():
    x = compute_features("body", read_utkinect(SIT_DOWN))
    horizontal = x[:, feature_names("body").index("thigh_horizontal")]
    assert np.median(horizontal[:8]) < 0.35 and np.median(horizontal[-8:]) > 0.7


def test_malformed_lines_are_skipped_with_reasons(tmp_path):
    lines = SIT_DOWN.read_text().splitlines()
    bad = tmp_path / "bad.txt"
    bad.write_text("\n".join(lines[:20] + ["1.0 oops 2.0"] + lines[20:45]) + "\n")
    skipped: list[tuple[int, str]] = []
    batch = read_utkinect(bad, skipped=skipped)
    assert len(batch) == 2
    assert skipped[0] == (21, "has a non-numeric value")
    assert "incomplete" in skipped[1][1]
    with pytest.raises(ValueError, match="sides"):
        read_utkinect(SIT_DOWN, sides="upside-down")  # type: ignore[arg-type]


def test_cli_convert_utkinect_writes_a_position_only_file(tmp_path, capsys):
    from poseapp.cli import main
    from poseapp.formats.jsonl import FrameReader, read_batch, sensor_of

    out = tmp_path / "utk.jsonl.gz"
    wave = DATA / "waveHands_s03_e01.txt"
    assert main(["convert", "utkinect", str(SIT_DOWN), str(wave), "--label", "SIT",
                 "--label", "STAND", "-o", str(out)]) == 0
    assert "wrote 50 frames from 2 files" in capsys.readouterr().out
    batch, skipped = read_batch(out)
    assert skipped == [] and len(batch) == 50 and not batch.has_orient.any()
    assert list(batch.labels[:40]) == ["SIT"] * 40 and set(batch.labels[40:]) == {"STAND"}
    assert sensor_of(FrameReader(out).header)["gives_orientations"] is False
    assert main(["frames", "info", str(out)]) == 0
    assert "positions only" in capsys.readouterr().out
    assert main(["convert", "utkinect", str(SIT_DOWN), "-o", str(out)]) == 2  # exists
    assert "--force" in capsys.readouterr().err
