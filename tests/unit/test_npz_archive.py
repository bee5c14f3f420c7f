"""The .npz frame archive: memory-mapped uncompressed layout, older compressed files, damage."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

import poseapp.formats.columnar as columnar
from poseapp.cli import main
from poseapp.formats.columnar import NpzReader, write_npz
from poseapp.formats.jsonl import FrameFileError, read_batch, write_frames
from poseapp.sim.recordings import simulate_batch
from poseapp.skeleton import FrameBatch
from poseapp.sources.files import read_frames


@pytest.fixture(scope="module")
def batch() -> FrameBatch:
    frames = simulate_batch(2, ["STAND_TURNED_LEFT", "SIT_LOOKING_RIGHT"], 1.0, seed=3)
    frames.labels[::7] = None
    return frames


def assert_same(got: FrameBatch, want: FrameBatch) -> None:
    np.testing.assert_array_equal(got.t, want.t)
    np.testing.assert_array_equal(got.user, want.user)
    for name in ("pos", "orient", "conf"):  # float32 on disk
        np.testing.assert_array_equal(getattr(got, name),
                                      getattr(want, name).astype(np.float32).astype(np.float64))
    assert list(got.labels) == list(want.labels)


def test_written_uncompressed_and_read_memory_mapped(tmp_path: Path, batch: FrameBatch) -> None:
    path = tmp_path / "a.npz"
    assert write_npz(path, batch) == len(batch)
    with zipfile.ZipFile(path) as archive:
        assert {i.compress_type for i in archive.infolist()} == {zipfile.ZIP_STORED}
    reader = NpzReader(path)
    for name in ("t", "user", "pos", "orient", "conf", "label"):  # views of the mapped file
        assert not reader._arrays[name].flags.owndata and not reader._arrays[name].flags.writeable
    got, skipped = read_frames(path)
    assert skipped == []
    assert_same(got, batch)


def test_older_compressed_files_read_the_same(tmp_path: Path, batch: FrameBatch) -> None:
    write_npz(tmp_path / "new.npz", batch)
    write_npz(tmp_path / "old.npz", batch, compressed=True)
    with zipfile.ZipFile(tmp_path / "old.npz") as archive:
        assert {i.compress_type for i in archive.infolist()} == {zipfile.ZIP_DEFLATED}
    new, _ = read_frames(tmp_path / "new.npz")
    old, _ = read_frames(tmp_path / "old.npz")
    assert_same(old, new)


def test_streamed_batches_and_read_all_agree_across_chunks(tmp_path: Path, batch: FrameBatch,
                                                           monkeypatch) -> None:
    bad = batch.select(slice(0, len(batch)))
    bad.pos = bad.pos.copy()
    bad.conf = bad.conf.copy()
    rows = [0, 5, 6, 31, 32, 33, 64, len(bad) - 1]  # at and across chunk boundaries
    for i, row in enumerate(rows):
        if i % 2:
            bad.pos[row, 3, 0] = np.nan
        else:
            bad.conf[row, 2] = 2.0
    write_npz(tmp_path / "bad.npz", bad)
    monkeypatch.setattr(columnar, "_CACHED_ROWS", 16)
    reader = NpzReader(tmp_path / "bad.npz", batch_rows=32)
    whole = reader.read_all()
    skipped = list(reader.skipped)
    streamed = FrameBatch.concat(list(reader.batches()))
    assert [row for row, _ in skipped] == [r + 1 for r in rows]
    assert reader.skipped == skipped
    keep = np.ones(len(bad), dtype=bool)
    keep[rows] = False
    assert_same(whole, bad.select(keep))
    assert_same(streamed, bad.select(keep))


def test_frames_convert_round_trips_frame_lines(tmp_path: Path, batch: FrameBatch) -> None:
    source = tmp_path / "rec.jsonl"
    write_frames(source, batch)
    assert main(["frames", "convert", str(source), "-o", str(tmp_path / "rec.npz")]) == 0
    assert main(["frames", "convert", str(tmp_path / "rec.npz"), "-o", str(tmp_path / "b.jsonl")]) == 0
    assert ((tmp_path / "b.jsonl").read_bytes().splitlines()[1:]
            == source.read_bytes().splitlines()[1:])
    got, _ = read_frames(tmp_path / "rec.npz")
    want, _ = read_batch(source)
    assert_same(got, want)


def _refused(path: Path, match: str) -> None:
    with pytest.raises(FrameFileError, match=match) as info:
        read_frames(path)
    assert "\n" not in str(info.value)


def test_damaged_files_are_refused_in_one_line(tmp_path: Path, batch: FrameBatch) -> None:
    good = tmp_path / "good.npz"
    write_npz(good, batch)
    data = good.read_bytes()
    with zipfile.ZipFile(good) as archive:
        info = archive.getinfo("pos.npy")
    flipped = bytearray(data)
    flipped[info.header_offset + 30 + len("pos.npy") + 200] ^= 0x40  # inside the pos values
    (tmp_path / "flip.npz").write_bytes(bytes(flipped))
    _refused(tmp_path / "flip.npz", "pos.npy is damaged")
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    _refused(tmp_path / "cut.npz", "not a readable .npz")


def _save(path: Path, batch: FrameBatch, **changes) -> None:
    arrays = {"t": batch.t, "user": batch.user.astype(np.int32),
              "pos": batch.pos.astype(np.float32), "orient": batch.orient.astype(np.float32),
              "conf": batch.conf.astype(np.float32),
              "label": np.zeros(len(batch), dtype=np.int32),
              "labels": np.array(["STAND_TURNED_LEFT"]), "header": np.array(
                  '{"format": "poseapp-frames", "version": 1}')}
    arrays.update(changes)
    arrays = {k: v for k, v in arrays.items() if v is not None}
    np.savez(path, **arrays)


@pytest.mark.parametrize(("changes", "match"), [
    ({"pos": None}, "lacks the frame array"),
    ({"conf": np.zeros((3, 15), dtype=np.float32)}, "'conf' has shape"),
    ({"pos": np.full((40, 15, 3), "x")}, "'pos' has type"),
    ({"user": np.zeros(40, dtype=np.float64)}, "'user' has type"),
    ({"label": np.full(40, 5, dtype=np.int32)}, "label codes out of range"),
    ({"header": np.array("[1, 2]")}, "not a poseapp-frames header"),
    ({"labels": np.zeros(1)}, "'labels' is not a list of names"),
])
def test_malformed_arrays_are_refused_in_one_line(tmp_path: Path, batch: FrameBatch,
                                                  changes, match) -> None:
    path = tmp_path / "x.npz"
    _save(path, batch.select(slice(0, 40)), **changes)
    _refused(path, match)


def test_object_arrays_are_never_unpickled(tmp_path: Path, batch: FrameBatch) -> None:
    path = tmp_path / "x.npz"
    _save(path, batch.select(slice(0, 40)), pos=np.empty((40, 15, 3), dtype=object))
    _refused(path, "not a readable .npz")
