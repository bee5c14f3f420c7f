"""`poseapp frames info|export-csv` and `poseapp convert cad60` on real files on disk."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import CAD60_DIR

from poseapp.cli import main
from poseapp.formats.csv import read_csv
from poseapp.formats.jsonl import FrameReader, header_dict, read_batch, write_frames
from poseapp.skeleton import JOINT_INDEX, N_JOINTS, FrameBatch

CAD60_DIR = CAD60_DIR


def labelled_batch(n: int, users: int = 1) -> FrameBatch:
    rng = np.random.default_rng(4)
    quats = rng.normal(size=(n, N_JOINTS, 4))
    quats /= np.linalg.norm(quats, axis=2, keepdims=True)
    conf = np.ones((n, N_JOINTS))
    conf[::10, JOINT_INDEX["torso"]] = 0.0  # every 10th frame: tracking lost
    labels = np.empty(n, dtype=object)
    labels[:] = ["SIT_TURNED_LEFT" if i < n // 2 else ("STAND_POINTING_RIGHT" if i % 3 else None)
                 for i in range(n)]
    return FrameBatch(
        t=np.repeat(np.arange((n + users - 1) // users), users)[:n] / 30.0,
        user=(np.arange(n) % users + 1).astype(np.int64),
        pos=rng.normal(size=(n, N_JOINTS, 3)),
        orient=quats,
        conf=conf,
        labels=labels,
    )


def cad60_line(frame_number: int, x_shift_mm: float = 0.0) -> str:
    values: list[float] = [frame_number]
    for k in range(11):
        values += [1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 100.0 * k + x_shift_mm, 500.0 - 50 * k, 2500.0, 1]
    for k in range(11, 15):
        values += [100.0 * k + x_shift_mm, -500.0, 2500.0, 1]
    return ",".join(str(v) for v in values) + ","


@pytest.fixture
def frame_file(tmp_path: Path) -> Path:
    path = tmp_path / "session.jsonl.gz"
    write_frames(path, labelled_batch(90, users=2))
    return path


def test_info_text_and_json(frame_file: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["frames", "info", str(frame_file)]) == 0
    out = capsys.readouterr().out
    assert "frames:    90 (tracked 81, lost 9)" in out
    assert "users:     2" in out
    assert "rate:      30.00 frames/s" in out
    assert "SIT_TURNED_LEFT" in out and "skipped:   0 lines" in out
    assert main(["frames", "info", str(frame_file), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["frames"] == 90
    assert summary["users"]["1"]["frames"] == 45 and summary["users"]["2"]["frames"] == 45
    assert summary["duration"] == pytest.approx(44 / 30, abs=1e-4)
    assert summary["rate"] == pytest.approx(30.0, rel=1e-3)
    assert summary["labels"] == {"SIT_TURNED_LEFT": 45, "STAND_POINTING_RIGHT": 30}
    assert summary["unlabelled"] == 15
    assert summary["skipped"] == 0


def test_info_lists_skipped_lines(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    good = tmp_path / "good.jsonl"
    write_frames(good, labelled_batch(8))
    lines = good.read_text().splitlines()
    lines.insert(3, "not json")  # becomes line 4
    lines.insert(6, "[]")  # line 7
    lines += ["{}", "{}", "{}", "{}"]  # lines 12-15
    path = tmp_path / "bad.jsonl"
    path.write_text("\n".join(lines) + "\n")
    assert main(["frames", "info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "frames:    8" in out
    assert "skipped:   6 lines" in out
    assert "line 4: invalid JSON" in out and "line 7: not a JSON object" in out
    assert "... and 1 more" in out
    assert main(["frames", "info", str(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert [line for line, _ in summary["skipped_lines"]] == [4, 7, 12, 13, 14, 15]


def test_info_refuses_a_bad_file_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.jsonl"
    path.write_text(json.dumps({**header_dict(), "version": 7}) + "\n")
    assert main(["frames", "info", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("poseapp: ") and "version 7 is newer" in err
    assert len(err.strip().splitlines()) == 1
    assert main(["frames", "info", str(tmp_path / "nothing.jsonl")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_export_csv_round_trips(frame_file: Path, tmp_path: Path,
                                capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "session.csv"
    assert main(["frames", "export-csv", str(frame_file), "-o", str(out)]) == 0
    assert "wrote 90 frames" in capsys.readouterr().out
    original, _ = read_batch(frame_file)
    exported = read_csv(out)
    for name in ("t", "user", "pos", "orient", "conf"):
        np.testing.assert_array_equal(getattr(exported, name), getattr(original, name))
    assert list(exported.labels) == list(original.labels)
    # Refuses to overwrite without --force, and leaves the file alone.
    before = out.read_bytes()
    assert main(["frames", "export-csv", str(frame_file), "-o", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert out.read_bytes() == before
    assert main(["frames", "export-csv", str(frame_file), "-o", str(out), "--force"]) == 0
    # frames info reads the CSV too.
    capsys.readouterr()
    assert main(["frames", "info", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["frames"] == 90


def test_convert_cad60_joins_inputs_with_labels(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    first, second = tmp_path / "a.txt", tmp_path / "b.txt"
    first.write_text("\n".join(cad60_line(k) for k in range(1, 31)) + "\n")
    second.write_text("\n".join([cad60_line(1, 50.0), "garbage", cad60_line(2, 50.0)]) + "\n")
    out = tmp_path / "cad.jsonl.gz"
    code = main(["convert", "cad60", str(first), str(second), "-o", str(out),
                 "--label", "STAND_LOOKING_FORWARD", "--label", "SIT_LOOKING_FORWARD", "--gap", "2"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "wrote 32 frames from 2 files" in printed and "1 lines skipped" in printed
    assert "line 2: has 1 values" in printed
    reader = FrameReader(out)
    assert reader.header["source"].startswith("CAD-60") and reader.header["sides"] == "mirror-x"
    batch = FrameBatch.from_frames(reader)
    assert reader.skipped == []
    assert len(batch) == 32
    # Second input starts one frame period plus the gap after the first one's last frame.
    np.testing.assert_allclose(batch.t[29], 29 / 30, atol=1e-4)
    np.testing.assert_allclose(batch.t[30], 29 / 30 + 1 / 30 + 2.0, atol=1e-4)
    assert list(batch.labels[:30]) == ["STAND_LOOKING_FORWARD"] * 30
    assert list(batch.labels[30:]) == ["SIT_LOOKING_FORWARD"] * 2
    # Millimetres -> metres, x negated (default --sides mirror-x), CAD-60 joint order.
    assert batch.pos[0, JOINT_INDEX["torso"]] == pytest.approx([-0.2, 0.4, 2.5])
    assert batch.pos[30, JOINT_INDEX["torso"]] == pytest.approx([-0.25, 0.4, 2.5])


def test_convert_cad60_user_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    source = tmp_path / "a.txt"
    source.write_text(cad60_line(1) + "\n")
    out = tmp_path / "o.jsonl"
    cases = [
        (["--label", "A", "--label", "B", "--label", "C"], "3 --label values for 2 inputs"),
        (["-o", str(tmp_path / "o.csv")], "must end in .jsonl or .jsonl.gz"),
        (["--rate", "0"], "--rate must be positive"),
    ]
    for extra, message in cases:
        args = ["convert", "cad60", str(source), str(source), "-o", str(out), *extra]
        assert main(args) == 2
        assert message in capsys.readouterr().err
    assert main(["convert", "cad60", str(tmp_path / "none.txt"), "-o", str(out)]) == 2
    assert "no such input file" in capsys.readouterr().err
    assert not out.exists()
    assert not list(tmp_path.glob("*.part*"))


def test_convert_real_cad60_via_the_installed_command(cad60_dir, tmp_path: Path) -> None:
    out = tmp_path / "still.jsonl"
    result = subprocess.run(
        [sys.executable, "-m", "poseapp", "convert", "cad60", str(CAD60_DIR / "0512172825.txt"),
         "-o", str(out), "--label", "STAND_LOOKING_FORWARD"],
        capture_output=True, text=True, timeout=120,
    )
    assert result.returncode == 0, result.stderr
    info = subprocess.run(
        [sys.executable, "-m", "poseapp", "frames", "info", str(out), "--json"],
        capture_output=True, text=True, timeout=120,
    )
    assert info.returncode == 0, info.stderr
    summary = json.loads(info.stdout)
    assert summary["frames"] == 300 and summary["skipped"] == 0  # the excerpt's 300 lines
    assert summary["labels"] == {"STAND_LOOKING_FORWARD": 300}
    assert summary["rate"] == pytest.approx(30.0, rel=1e-3)
    assert summary["duration"] == pytest.approx(299 / 30, abs=1e-3)
