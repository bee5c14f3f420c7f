"""CSV export: Weka-style columns, lossless round trips with JSON Lines and gzip."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from poseapp.formats.csv import column_names, read_csv, write_csv
from poseapp.formats.jsonl import (
    CONF_DECIMALS,
    POS_DECIMALS,
    QUAT_DECIMALS,
    T_DECIMALS,
    FrameFileError,
    FrameReader,
    read_batch,
    write_frames,
)
from poseapp.skeleton import JOINTS, N_JOINTS, FrameBatch


def make_batch(n: int, seed: int = 0, users: int = 1) -> FrameBatch:
    """Random valid frames: increasing time per user, unit quaternions, some labels."""
    rng = np.random.default_rng(seed)
    quats = rng.normal(size=(n, N_JOINTS, 4))
    quats /= np.linalg.norm(quats, axis=2, keepdims=True)
    labels = np.empty(n, dtype=object)
    labels[:] = [None if i % 7 == 0 else "STAND_TURNED_LEFT" for i in range(n)]
    return FrameBatch(
        t=np.arange(n) / 30.0 + 0.0123456,
        user=(np.arange(n) % users + 1).astype(np.int64),
        pos=rng.normal(scale=1.5, size=(n, N_JOINTS, 3)),
        orient=quats,
        conf=rng.uniform(size=(n, N_JOINTS)),
        labels=labels,
    )


def assert_close_to_rounding(read: FrameBatch, written: FrameBatch) -> None:
    """Equal within the writers' rounding (half a unit of the last kept decimal)."""
    assert len(read) == len(written)
    for name, decimals in (("t", T_DECIMALS), ("pos", POS_DECIMALS), ("orient", QUAT_DECIMALS),
                           ("conf", CONF_DECIMALS)):
        tol = 0.5 * 10.0 ** -decimals + 1e-12
        np.testing.assert_allclose(getattr(read, name), getattr(written, name), rtol=0, atol=tol)
    np.testing.assert_array_equal(read.user, written.user)
    assert list(read.labels) == list(written.labels)


def test_column_names_are_weka_style() -> None:
    names = column_names()
    assert len(names) == 2 + N_JOINTS * 8 + 1 == 123
    assert names[:4] == ["t", "user", "head_pos_x", "head_pos_y"]
    assert names[-1] == "label"
    for name in ("right_knee_pos_x", "torso_orient_w", "head_conf", "left_foot_orient_x"):
        assert name in names
    # Per joint, in JOINTS order: pos x y z, orient x y z w, conf.
    j = JOINTS.index("torso")
    assert names[2 + 8 * j: 2 + 8 * (j + 1)] == [
        "torso_pos_x", "torso_pos_y", "torso_pos_z", "torso_orient_x", "torso_orient_y",
        "torso_orient_z", "torso_orient_w", "torso_conf",
    ]
    assert len(set(names)) == len(names)


@pytest.mark.parametrize("suffix", [".csv", ".csv.gz"])
def test_csv_round_trip_is_exact_at_written_precision(tmp_path: Path, suffix: str) -> None:
    batch = make_batch(250, users=3)
    batch.labels[5] = "ODD_LABEL_2"
    jsonl = tmp_path / "f.jsonl.gz"
    write_frames(jsonl, batch)
    from_jsonl, _ = read_batch(jsonl)
    path = tmp_path / f"f{suffix}"
    assert write_csv(path, from_jsonl) == 250
    from_csv = read_csv(path)
    assert_close_to_rounding(from_csv, batch)
    for name in ("t", "user", "pos", "orient", "conf"):
        np.testing.assert_array_equal(getattr(from_csv, name), getattr(from_jsonl, name))
    assert list(from_csv.labels) == list(from_jsonl.labels)
    # JSONL -> CSV -> JSONL gives the original file byte for byte.
    back = tmp_path / "back.jsonl.gz"
    write_frames(back, from_csv)
    assert back.read_bytes() == jsonl.read_bytes()


def test_csv_cells_match_the_frame(tmp_path: Path) -> None:
    batch = make_batch(3)
    path = tmp_path / "f.csv"
    write_csv(path, batch)
    with open(path, newline="") as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == 3
    knee = JOINTS.index("right_knee")
    assert float(rows[1]["right_knee_pos_x"]) == round(batch.pos[1, knee, 0], 4)
    assert float(rows[1]["torso_orient_w"]) == round(batch.orient[1, 2, 3], 5)
    assert float(rows[2]["head_conf"]) == round(batch.conf[2, 0], 3)
    assert rows[0]["label"] == "" and rows[1]["label"] == "STAND_TURNED_LEFT"
    assert rows[0]["user"] == "1"


def test_write_csv_streams_batches(tmp_path: Path) -> None:
    jsonl = tmp_path / "f.jsonl"
    write_frames(jsonl, make_batch(700))
    path = tmp_path / "f.csv"
    assert write_csv(path, FrameReader(jsonl, chunk_lines=100).batches()) == 700
    assert len(read_csv(path)) == 700


def write_text(path: Path, rows: list[list[str]]) -> None:
    with open(path, "w", newline="") as stream:
        csv.writer(stream).writerows(rows)


def valid_row(t: float = 0.0) -> list[str]:
    return [str(t), "1", *(["0.5"] * (N_JOINTS * 8)), "SIT_LOOKING_LEFT"]


def test_bad_csv_files_are_refused_with_the_line(tmp_path: Path) -> None:
    path = tmp_path / "bad.csv"
    write_text(path, [["t", "user", "x"], valid_row()])
    with pytest.raises(FrameFileError, match="line 1 is not a poseapp frame CSV header"):
        read_csv(path)
    write_text(path, [column_names(), valid_row(), valid_row(1.0)[:-3]])
    with pytest.raises(FrameFileError, match="line 3 has 120 columns, expected 123"):
        read_csv(path)
    bad = valid_row(2.0)
    bad[7] = "abc"
    write_text(path, [column_names(), valid_row(), valid_row(1.0), bad])
    with pytest.raises(FrameFileError, match="line 4 has a non-numeric value"):
        read_csv(path)
    bad = valid_row(2.0)
    bad[1] = "1.5"
    write_text(path, [column_names(), bad])
    with pytest.raises(FrameFileError, match="line 2: 'user' is not a non-negative integer"):
        read_csv(path)
    bad = valid_row(2.0)
    bad[3] = "nan"
    write_text(path, [column_names(), valid_row(), bad])
    with pytest.raises(FrameFileError, match="line 3: 'pos' has NaN"):
        read_csv(path)
    with pytest.raises(FrameFileError, match="cannot read"):
        read_csv(tmp_path / "missing.csv")


@pytest.mark.parametrize(
    ("column", "value", "reason"),
    [
        ("head_conf", "5", "'conf' has values outside"),
        ("torso_conf", "-3", "'conf' has values outside"),
        ("user", "1e30", "'user' is not a non-negative integer"),
        ("t", "1e300", "'t' is beyond"),
        ("head_pos_x", "1e308", "'pos' has a coordinate beyond"),
        ("label", "=HYPERLINK(\"http://x\")", "outside A-Z"),
        ("label", "A\x1b[2JB", "outside A-Z"),
    ],
)
def test_invalid_values_refuse_the_file(tmp_path: Path, column: str, value: str, reason: str):
    bad = valid_row(1.0)
    bad[column_names().index(column)] = value
    path = tmp_path / "bad.csv"
    write_text(path, [column_names(), valid_row(), bad])
    with pytest.raises(FrameFileError, match="line 3: .*" + re.escape(reason)):
        read_csv(path)


def test_zero_quaternions_backwards_time_and_huge_fields_refuse_the_file(tmp_path: Path):
    path = tmp_path / "bad.csv"
    names = column_names()
    zero = valid_row(1.0)
    for axis in "xyzw":
        zero[names.index(f"neck_orient_{axis}")] = "0"
    write_text(path, [names, valid_row(), zero])
    with pytest.raises(FrameFileError, match="line 3: 'orient' of neck is a quaternion of zero"):
        read_csv(path)
    write_text(path, [names, valid_row(2.0), valid_row(1.0)])
    with pytest.raises(FrameFileError, match="line 3: time goes backwards for user 1"):
        read_csv(path)
    huge = valid_row(1.0)
    huge[-1] = "A" * 200_000
    write_text(path, [names, valid_row(), huge])
    with pytest.raises(FrameFileError, match="line 3 is longer than"):
        read_csv(path)
    quoted = valid_row(1.0)
    quoted[-1] = '"' + "A" * 140_000  # an unterminated quote: one field over csv's limit
    path.write_text(",".join(names) + "\r\n" + ",".join(quoted) + "\r\n" + "B\r\n" * 5000)
    with pytest.raises(FrameFileError, match="line"):
        read_csv(path)


def test_formula_labels_are_quoted_and_read_back(tmp_path: Path) -> None:
    from poseapp.text import csv_cell, csv_uncell

    for text in ("=1+1", "+A", "-A", "@A", "'A", "A", "\tA"):
        assert csv_uncell(csv_cell(text)) == text
        assert not csv_cell(text).startswith(("=", "+", "-", "@", "\t"))
    batch = make_batch(2)
    batch.labels[:] = ["STAND", None]
    path = tmp_path / "f.csv"
    write_csv(path, batch)
    batch.labels[0] = "=HYPERLINK(1)"
    with pytest.raises(ValueError, match="outside A-Z"):
        write_csv(path, batch)


def test_header_only_csv_is_an_empty_batch(tmp_path: Path) -> None:
    path = tmp_path / "empty.csv"
    assert write_csv(path, FrameBatch.empty()) == 0
    assert len(read_csv(path)) == 0


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    n=st.integers(1, 6),
    seed=st.integers(0, 10_000),
    labels=st.lists(st.one_of(st.none(), st.from_regex(r"[A-Z0-9_]{1,10}", fullmatch=True)),
                    min_size=6, max_size=6),
)
def test_csv_round_trip_property(tmp_path: Path, n: int, seed: int, labels: list) -> None:
    batch = make_batch(n, seed=seed)
    batch.labels[:] = labels[:n]
    path = tmp_path / "p.csv"
    write_csv(path, batch)
    read = read_csv(path)
    assert_close_to_rounding(read, batch)
    again = tmp_path / "q.csv"
    write_csv(again, read)
    assert again.read_bytes() == path.read_bytes()
