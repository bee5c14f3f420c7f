"""CAD-60 importer: files in the CAD-60 text format written here, plus the real recordings."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import CAD60_DIR
from scipy.spatial.transform import Rotation

from poseapp.formats.cad60 import (
    CAD60_JOINTS,
    matrices_to_quaternions,
    read_activity_labels,
    read_cad60,
)
from poseapp.skeleton import JOINT_INDEX, N_JOINTS

S = np.diag([-1.0, 1.0, 1.0])
C = np.cos(np.pi / 4)


def rot(axis: str, degrees: float) -> np.ndarray:
    return Rotation.from_euler(axis, degrees, degrees=True).as_matrix()


def cad60_line(
    frame_number: int,
    matrices: list[np.ndarray] | None = None,
    positions_mm: np.ndarray | None = None,
    orient_conf: list[float] | None = None,
    pos_conf: list[float] | None = None,
) -> str:
    """One line in the CAD-60 format: 171 comma-separated values and a trailing comma."""
    matrices = matrices or [np.eye(3)] * 11
    if positions_mm is None:
        positions_mm = np.array([[100.0 * (k + 1), 10.0 * k, 2000.0 + k] for k in range(15)])
    orient_conf = orient_conf or [1.0] * 11
    pos_conf = pos_conf or [1.0] * 15
    values: list[float] = [frame_number]
    for k in range(11):
        values += list(matrices[k].ravel()) + [orient_conf[k]]
        values += list(positions_mm[k]) + [pos_conf[k]]
    for k in range(11, 15):
        values += list(positions_mm[k]) + [pos_conf[k]]
    assert len(values) == 171
    return ",".join(f"{v:.10f}" if isinstance(v, float) else str(v) for v in values) + ","


def test_joint_order_maps_to_poseapp(tmp_path: Path) -> None:
    path = tmp_path / "one.txt"
    path.write_text(cad60_line(1) + "\n")
    batch = read_cad60(path, sides="raw")
    assert len(batch) == 1
    for k, name in enumerate(CAD60_JOINTS):
        j = JOINT_INDEX[name]
        np.testing.assert_allclose(batch.pos[0, j], [0.1 * (k + 1), 0.01 * k, 2.0 + k / 1000])
    assert CAD60_JOINTS[5] == "right_shoulder" and CAD60_JOINTS[11] == "left_hand"


def test_known_matrices_give_known_quaternions(tmp_path: Path) -> None:
    noisy = rot("x", 30) + np.array([[0.01, -0.004, 0.0], [0.003, 0.0, 0.008], [0.0, 0.006, -0.01]])
    matrices = [np.eye(3), rot("z", 90), rot("y", -90), rot("x", 180), noisy, np.zeros((3, 3)),
                S, *[np.eye(3)] * 4]
    path = tmp_path / "rot.txt"
    path.write_text(cad60_line(1, matrices=matrices) + "\n")
    batch = read_cad60(path, sides="raw")
    q = {name: batch.orient[0, JOINT_INDEX[name]] for name in CAD60_JOINTS}
    np.testing.assert_allclose(q["head"], [0, 0, 0, 1], atol=1e-9)
    np.testing.assert_allclose(q["neck"], [0, 0, C, C], atol=1e-9)  # 90 deg about z
    np.testing.assert_allclose(q["torso"], [0, -C, 0, C], atol=1e-9)  # -90 deg about y
    np.testing.assert_allclose(np.abs(q["left_shoulder"]), [1, 0, 0, 0], atol=1e-9)  # 180 about x
    # A noisy, not orthonormal matrix gives (close to) the rotation it approximates.
    np.testing.assert_allclose(q["left_elbow"], [np.sin(np.pi / 12), 0, 0, np.cos(np.pi / 12)],
                               atol=0.01)
    assert np.linalg.norm(q["left_elbow"]) == pytest.approx(1.0)
    # Not a rotation (zero; a reflection): identity, and the orientation counts as unsure.
    np.testing.assert_allclose(q["right_shoulder"], [0, 0, 0, 1])
    np.testing.assert_allclose(q["right_elbow"], [0, 0, 0, 1])
    assert batch.conf[0, JOINT_INDEX["right_shoulder"]] == 0.5
    assert batch.conf[0, JOINT_INDEX["neck"]] == 1.0
    # Hands and feet carry no orientation.
    for name in ("left_hand", "right_hand", "left_foot", "right_foot"):
        np.testing.assert_allclose(q[name], [0, 0, 0, 1])
    assert (batch.orient[0, :, 3] >= 0).all()


def test_matrices_to_quaternions_matches_scipy_on_random_rotations() -> None:
    rotations = Rotation.random(200, random_state=3)
    quats, valid = matrices_to_quaternions(rotations.as_matrix())
    assert valid.all()
    np.testing.assert_allclose(Rotation.from_quat(quats).as_matrix(), rotations.as_matrix(),
                               atol=1e-12)


def test_mirror_x_negates_x_and_reflects_rotations(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    matrices = list(Rotation.random(11, random_state=2).as_matrix())
    positions = rng.uniform(-1500, 1500, size=(15, 3))
    path = tmp_path / "m.txt"
    path.write_text(cad60_line(1, matrices=matrices, positions_mm=positions) + "\n")
    raw = read_cad60(path, sides="raw")
    mirrored = read_cad60(path)  # the default
    np.testing.assert_allclose(mirrored.pos[..., 0], -raw.pos[..., 0])
    np.testing.assert_allclose(mirrored.pos[..., 1:], raw.pos[..., 1:])
    for k in range(11):
        j = JOINT_INDEX[CAD60_JOINTS[k]]
        expected = S @ matrices[k] @ S  # the same rotation seen in the mirrored frame
        got = Rotation.from_quat(mirrored.orient[0, j]).as_matrix()
        np.testing.assert_allclose(got, expected, atol=1e-9)
    np.testing.assert_array_equal(mirrored.conf, raw.conf)


def test_swap_exchanges_left_and_right(tmp_path: Path) -> None:
    path = tmp_path / "s.txt"
    path.write_text(cad60_line(1) + "\n")
    raw = read_cad60(path, sides="raw")
    swapped = read_cad60(path, sides="swap")
    for left, right in (("left_shoulder", "right_shoulder"), ("left_foot", "right_foot")):
        np.testing.assert_array_equal(swapped.pos[0, JOINT_INDEX[left]], raw.pos[0, JOINT_INDEX[right]])
        np.testing.assert_array_equal(swapped.pos[0, JOINT_INDEX[right]], raw.pos[0, JOINT_INDEX[left]])
    np.testing.assert_array_equal(swapped.pos[0, JOINT_INDEX["torso"]], raw.pos[0, JOINT_INDEX["torso"]])
    with pytest.raises(ValueError, match="sides"):
        read_cad60(path, sides="flip")  # type: ignore[arg-type]


def test_confidence_combines_position_and_orientation(tmp_path: Path) -> None:
    orient_conf = [1, 0, 1, 0, 1, 1, 1, 1, 1, 1, 1]
    pos_conf = [1, 1, 0, 0, 1, 1, 1, 1, 1, 1, 1, 0, 1, 0, 1]
    path = tmp_path / "c.txt"
    path.write_text(cad60_line(1, orient_conf=[float(c) for c in orient_conf],
                               pos_conf=[float(c) for c in pos_conf]) + "\n")
    batch = read_cad60(path)
    conf = {name: batch.conf[0, JOINT_INDEX[name]] for name in CAD60_JOINTS}
    assert conf["head"] == 1.0  # both sure
    assert conf["neck"] == 0.5  # sure position, unsure orientation
    assert conf["torso"] == 0.0  # position unknown: tracking lost
    assert conf["left_shoulder"] == 0.0
    assert conf["left_hand"] == 0.0 and conf["right_hand"] == 1.0  # hands: position conf
    assert not batch.tracked[0]


def test_time_label_and_user(tmp_path: Path) -> None:
    path = tmp_path / "t.txt"
    path.write_text("\n".join(cad60_line(k) for k in (1, 2, 3, 5)) + "\n")
    batch = read_cad60(path, label="SIT_TURNED_LEFT", t0=10.0)
    np.testing.assert_allclose(batch.t, [10.0, 10 + 1 / 30, 10 + 2 / 30, 10 + 4 / 30])
    assert list(batch.labels) == ["SIT_TURNED_LEFT"] * 4
    assert (batch.user == 1).all()
    assert read_cad60(path, rate=10.0).t[-1] == pytest.approx(0.4)
    assert read_cad60(path).labels[0] is None
    with pytest.raises(ValueError, match="rate"):
        read_cad60(path, rate=0)


def test_garbled_lines_are_skipped_and_counted(tmp_path: Path) -> None:
    good = cad60_line(1)
    fields = good.split(",")
    nan_line = ",".join(["4", "nan", *fields[2:]])
    lines = [
        good,  # 1
        "",  # 2: empty
        "END",  # 3: not a frame
        cad60_line(2)[:-200],  # 4: cut short
        ",".join(["3", "abc", *fields[2:]]),  # 5: non-numeric
        nan_line,  # 6: NaN
        cad60_line(2),  # 7: good
        cad60_line(2),  # 8: repeated frame number
        cad60_line(1),  # 9: frame number goes back
        ",".join(["2.5", *fields[1:]]),  # 10: not an integer frame number
        cad60_line(9),  # 11: good
    ]
    path = tmp_path / "g.txt"
    path.write_text("\n".join(lines) + "\n")
    skipped: list[tuple[int, str]] = []
    batch = read_cad60(path, skipped=skipped)
    assert len(batch) == 3
    np.testing.assert_allclose(batch.t, [0.0, 1 / 30, 8 / 30])
    assert [line for line, _ in skipped] == [2, 3, 4, 5, 6, 8, 9, 10]
    reasons = dict(skipped)
    assert reasons[2] == "empty line"
    assert "expected 171" in reasons[3] and "expected 171" in reasons[4]
    assert "non-numeric" in reasons[5]
    assert "NaN" in reasons[6]
    assert "does not increase" in reasons[8] and "does not increase" in reasons[9]
    assert "not an integer" in reasons[10]


def test_empty_file_gives_empty_batch(tmp_path: Path) -> None:
    path = tmp_path / "empty.txt"
    path.write_text("")
    assert len(read_cad60(path)) == 0
    with pytest.raises(FileNotFoundError):
        read_cad60(tmp_path / "missing.txt")


def test_real_recordings_stand_above_sit_and_sides_are_the_persons(cad60_dir: Path) -> None:
    activities = read_activity_labels(CAD60_DIR / "activityLabel.txt")
    assert activities["0512172825"] == "still"
    assert activities["0512174513"] == "talking on couch"
    still = read_cad60(CAD60_DIR / "0512172825.txt")
    couch = read_cad60(CAD60_DIR / "0512174513.txt")
    lines = (CAD60_DIR / "0512172825.txt").read_text().strip().splitlines()
    assert len(still) == len(lines)
    assert still.tracked.all()
    np.testing.assert_allclose(np.diff(still.t), 1 / 30)
    head = JOINT_INDEX["head"]
    standing, sitting = np.median(still.pos[:, head, 1]), np.median(couch.pos[:, head, 1])
    assert standing - sitting > 0.3, (standing, sitting)
    # Seated facing the sensor: knees nearer to it (smaller z) than the hips.
    knees = couch.pos[:, [JOINT_INDEX["left_knee"], JOINT_INDEX["right_knee"]], 2].mean(axis=1)
    hips = couch.pos[:, [JOINT_INDEX["left_hip"], JOINT_INDEX["right_hip"]], 2].mean(axis=1)
    assert np.median(hips - knees) > 0.2
    # Facing the sensor, the person's left is at larger x in poseapp's frame.
    for batch in (still, couch):
        width = batch.pos[:, JOINT_INDEX["left_shoulder"], 0] - batch.pos[:, JOINT_INDEX["right_shoulder"], 0]
        assert np.median(width) > 0.2
    norms = np.linalg.norm(still.orient, axis=2)
    np.testing.assert_allclose(norms, 1.0, atol=1e-9)
    assert still.orient.shape == (len(still), N_JOINTS, 4)


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        ({0: "1e19"}, "frame number"),
        ({0: "10000000000000000000"}, "frame number"),
        ({11: "1e308"}, "position beyond"),
        ({1: "1e300"}, "orientation matrix entry beyond"),
        ({14: "5"}, "confidence outside"),
        ({10: "-3"}, "confidence outside"),
        ({11: "1e999"}, "NaN or infinite"),
    ],
)
def test_implausible_values_skip_the_line(tmp_path: Path, change: dict, reason: str) -> None:
    good = cad60_line(1)
    fields = cad60_line(2).rstrip(",").split(",")
    for index, value in change.items():
        fields[index] = value
    path = tmp_path / "bad.txt"
    path.write_text(good + "\n" + ",".join(fields) + ",\n" + cad60_line(3) + "\n")
    skipped: list = []
    batch = read_cad60(path, skipped=skipped)
    assert len(batch) == 2
    assert [n for n, _ in skipped] == [2] and reason in skipped[0][1], skipped


def test_huge_line_and_bad_options_are_refused(tmp_path: Path) -> None:
    from poseapp.errors import InputError

    path = tmp_path / "long.txt"
    path.write_text(cad60_line(1) + "\n" + "1," * 500_000 + "\n" + cad60_line(2) + "\n")
    skipped: list = []
    assert len(read_cad60(path, skipped=skipped)) == 2
    assert skipped[0][0] == 2 and "longer than" in skipped[0][1]
    for kwargs in ({"label": "a\x1b[2J"}, {"rate": float("inf")}, {"t0": 1e300},
                   {"sides": "up"}):
        with pytest.raises(InputError):
            read_cad60(path, **kwargs)
    assert read_cad60(path, label="stand").labels[0] == "STAND"
