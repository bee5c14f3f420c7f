"""Position-only frames (no joint orientations) through frames, files, features and models."""

from __future__ import annotations

import gzip
import json

import numpy as np
import pytest
from builders import PEOPLE

from poseapp.events import ALL_LABELS
from poseapp.formats.csv import read_csv, write_csv
from poseapp.formats.jsonl import (
    FrameReader,
    FrameWriter,
    header_dict,
    read_batch,
    sensor_of,
    write_frames,
)
from poseapp.learning.arff import write_arff
from poseapp.learning.features import compute_features, compute_frame_features, feature_names
from poseapp.learning.model import PoseModel
from poseapp.live.tracker import IncompatibleStream, check_stream
from poseapp.sim.recordings import simulate_batch
from poseapp.skeleton import N_JOINTS, FrameBatch


def positions_only(batch: FrameBatch) -> FrameBatch:
    return FrameBatch(t=batch.t, user=batch.user, pos=batch.pos, orient=None, conf=batch.conf,
                      labels=batch.labels)


@pytest.fixture(scope="module")
def sim() -> FrameBatch:
    return simulate_batch(PEOPLE[:1], ALL_LABELS[:3], seconds_per_pose=1.0, seed=4)


def test_batch_and_frame_without_orientations(sim):
    bare = positions_only(sim)
    assert bare.orient.shape == (len(sim), N_JOINTS, 4) and np.isnan(bare.orient).all()
    assert not bare.has_orient.any() and sim.has_orient.all()
    assert bare.frame(0).orient is None and sim.frame(0).orient is not None
    mixed = FrameBatch.from_frames([sim.frame(0), bare.frame(1)])
    assert mixed.has_orient.tolist() == [True, False]
    both = FrameBatch.concat([sim.select(slice(0, 2)), bare.select(slice(2, 4))])
    assert both.has_orient.tolist() == [True, True, False, False]


def test_jsonl_orient_absent_or_null_reads_and_is_written_absent(tmp_path, sim):
    path = tmp_path / "bare.jsonl"
    f = sim.frame(0)
    lines = [json.dumps(header_dict({"sensor": {"kind": "kinect-sdk",
                                                "gives_orientations": False}}))]
    for t, orient in ((0.0, "absent"), (0.1, None), (0.2, f.orient.tolist())):
        obj = {"t": t, "user": 1, "pos": f.pos.tolist(), "conf": f.conf.tolist()}
        if orient != "absent":
            obj["orient"] = orient
        lines.append(json.dumps(obj))
    path.write_text("\n".join(lines) + "\n")
    batch, skipped = read_batch(path)
    assert skipped == [] and len(batch) == 3
    assert batch.has_orient.tolist() == [False, False, True]
    assert sensor_of(FrameReader(path).header) == {"kind": "kinect-sdk",
                                                   "gives_orientations": False}
    out = tmp_path / "out.jsonl.gz"
    write_frames(out, batch)
    with gzip.open(out, "rt") as fh:
        written = [json.loads(line) for line in fh][1:]
    assert ["orient" in obj for obj in written] == [False, False, True]
    again, _ = read_batch(out)
    np.testing.assert_array_equal(again.has_orient, batch.has_orient)
    with FrameWriter(tmp_path / "one.jsonl") as writer:
        writer.write(batch.frame(0))
    assert b"orient" not in (tmp_path / "one.jsonl").read_bytes().split(b"\n")[1]


def test_jsonl_still_refuses_bad_orientations(tmp_path, sim):
    f = sim.frame(0)
    path = tmp_path / "bad.jsonl"
    obj = {"t": 0.0, "user": 1, "pos": f.pos.tolist(), "conf": f.conf.tolist(),
           "orient": [[0, 0, 0, 0]] * N_JOINTS}
    path.write_text(json.dumps(header_dict()) + "\n" + json.dumps(obj) + "\n")
    batch, skipped = read_batch(path)
    assert len(batch) == 0 and "zero norm" in skipped[0][1]
    half = np.full((1, N_JOINTS, 4), np.nan)
    half[0, 0] = (0, 0, 0, 1)  # partly missing orientations are not a position-only frame
    with pytest.raises(ValueError, match="NaN"):
        write_frames(tmp_path / "x.jsonl", FrameBatch(t=np.zeros(1), user=np.ones(1, int),
                                                      pos=f.pos[None], orient=half,
                                                      conf=f.conf[None]))


def test_csv_writes_question_marks_and_reads_them_back(tmp_path, sim):
    mixed = FrameBatch.concat([sim.select(slice(0, 2)), positions_only(sim).select(slice(2, 4))])
    path = tmp_path / "f.csv"
    write_csv(path, mixed)
    rows = path.read_text().splitlines()
    assert rows[3].count(",?") == N_JOINTS * 4 and "?" not in rows[1]
    back = read_csv(path)
    assert back.has_orient.tolist() == [True, True, False, False]
    np.testing.assert_allclose(back.pos, np.round(mixed.pos, 4))
    cells = rows[1].split(",")
    cells[2] = "?"  # a position may not be missing
    path.write_text("\r\n".join([rows[0], ",".join(cells)]) + "\r\n")
    with pytest.raises(Exception, match="line 2 has '\\?'"):
        read_csv(path)


def test_arff_marks_missing_orientations(tmp_path, sim):
    bare = positions_only(sim.select(slice(0, 3)))
    x = compute_features("all", bare)
    names = feature_names("all")
    path = tmp_path / "f.arff"
    write_arff(path, "frames", names, x, ["STAND"] * 3, classes=["STAND"])
    data = path.read_text().split("@data", 1)[1].strip().splitlines()
    assert data[0].split(",")[names.index("torso_orient_w")] == "?"
    assert data[0].split(",")[names.index("torso_pos_y")] != "?"


def test_frame_features_without_orientations_match_batch(sim):
    bare = positions_only(sim.select(slice(0, 20)))
    for name in ("all", "body"):
        batch_x = compute_features(name, bare)
        frame_x = np.stack([compute_frame_features(name, f) for f in bare])
        np.testing.assert_allclose(frame_x, batch_x, rtol=1e-5, atol=1e-5)


def test_model_records_and_stream_is_refused_before_the_first_frame(sim):
    sure = FrameBatch(t=sim.t, user=sim.user, pos=sim.pos, orient=sim.orient,
                      conf=np.ones_like(sim.conf), labels=sim.labels)
    oriented = PoseModel("orientation", ccp_alpha=0.0).fit(sure)  # splits on orientations
    assert oriented.needs_orientations and oriented.to_payload()["needs_orientations"] is True
    header = header_dict({"sensor": {"gives_orientations": False}})
    with pytest.raises(IncompatibleStream, match="needs joint orientations") as err:
        check_stream(oriented, header)
    assert "\n" not in str(err.value)
    bare = positions_only(sim)
    with pytest.raises(IncompatibleStream, match="positions only"):
        check_stream(oriented, bare.frame(0))
    with pytest.raises(IncompatibleStream, match="positions only"):
        check_stream(oriented, bare)
    body = PoseModel("body", ccp_alpha=0.0).fit(bare)
    assert body.needs_orientations is False
    assert check_stream(body, header) is False and check_stream(body, bare.frame(0)) is True
