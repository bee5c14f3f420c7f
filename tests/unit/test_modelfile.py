"""Hostile model files: every one refused in one line, in bounded memory, or read correctly."""

from __future__ import annotations

import gzip
import json
import pickle
import time
import tracemalloc
import zlib
from pathlib import Path

import numpy as np
import pytest
from builders import TURNED, synthetic_batch

from poseapp.learning.modelfile import (
    MAX_MODEL_BYTES,
    ModelFileError,
    canonical_digest,
    read_model_file,
    write_model_file,
)
from poseapp.learning.tree import PoseModel


@pytest.fixture(scope="module")
def payload() -> dict:
    return PoseModel().fit(synthetic_batch(TURNED, 200, seed=1, wander=False)).to_payload()


def _doc(payload: dict) -> dict:
    return {"format": "poseapp-model", "version": 1, "sha256": canonical_digest(payload),
            "payload": payload}


def _refused(path: Path, reason: str) -> str:
    with pytest.raises(ModelFileError) as info:
        PoseModel.load(path)
    message = str(info.value)
    assert reason in message and "\n" not in message, message
    return message


@pytest.mark.parametrize("where", ["threshold", "value", "training", "version"])
def test_1e999_anywhere_is_refused(tmp_path: Path, payload: dict, where: str) -> None:
    text = json.dumps(_doc(payload))
    marker = {"threshold": '"threshold": [', "value": '"value": [[',
              "training": '"training": {', "version": '"version": '}[where]
    insert = {"threshold": "1e999, ", "value": "1e999, ", "training": '"x": 1e999, ',
              "version": ""}[where]
    if where == "version":
        text = text.replace('"version": 1', '"version": 1e999', 1)
    else:
        text = text.replace(marker, marker + insert, 1)
    path = tmp_path / "m.json"
    path.write_text(text)
    _refused(path, "not finite")


@pytest.mark.parametrize("text", ["[" * 1000 + "]" * 1000, '{"a": ' * 1000 + "1" + "}" * 1000,
                                  "[" * 100_000 + "]" * 100_000, '{"version": ' + "9" * 5000 + "}"])
def test_deep_nesting_and_huge_numbers_are_refused(tmp_path: Path, text: str) -> None:
    path = tmp_path / "m.json"
    path.write_text(text)
    _refused(path, "not a poseapp model file")


def test_a_valid_20000_deep_tree_loads_predicts_and_prints(tmp_path: Path, payload: dict) -> None:
    k = len(payload["classes"])
    depth = 20_000
    m = 2 * depth + 1  # a chain: node 2i tests, its left child 2i+1 is a leaf
    left, right = [-1] * m, [-1] * m
    for i in range(depth):
        left[2 * i], right[2 * i] = 2 * i + 1, 2 * i + 2
    value = [[1.0 if c == (n % k) else 0.0 for c in range(k)] for n in range(m)]
    payload = dict(payload, tree={
        "children_left": left, "children_right": right,
        "feature": [0 if left[n] >= 0 else -2 for n in range(m)],
        "threshold": [float(n) for n in range(m)], "missing_go_to_left": [False] * m,
        "value": value,
    })
    path = tmp_path / "deep.json.gz"
    write_model_file(path, payload)
    model = PoseModel.load(path)
    assert model.tree_.depth == depth
    x = np.full((3, len(payload["feature_names"])), np.inf)
    assert model.tree_.apply(x).tolist() == [m - 1] * 3
    x[:, 0] = 5.5  # right at nodes 0, 2, 4 (5.5 > threshold), left at node 6: leaf 7
    assert model.tree_.apply(x[:1]).tolist() == [7]
    # (describe() works too, iteratively, but J48's indentation makes its text quadratic)
    assert model.to_dot().count("->") == m - 1


def test_decompression_bomb_is_refused_in_bounded_memory(tmp_path: Path) -> None:
    path = tmp_path / "bomb.json.gz"
    compressor = zlib.compressobj(9, zlib.DEFLATED, 16 + zlib.MAX_WBITS)
    block = b" " * (1 << 20)
    with open(path, "wb") as stream:
        stream.write(compressor.compress(b'{"format": "poseapp-model", "x": "'))
        for _ in range(300):  # 300 MB of spaces in ~300 KB
            stream.write(compressor.compress(block))
        stream.write(compressor.compress(b'"}') + compressor.flush())
    assert path.stat().st_size < 1 << 20
    tracemalloc.start()
    started = time.thread_time()  # CPU seconds of this thread, not the loaded wall clock
    try:
        _refused(path, "decompresses to more than")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 3 * MAX_MODEL_BYTES, peak
    assert time.thread_time() - started < 10


def test_truncated_gzip_huge_file_pickle_and_folders_are_refused(tmp_path: Path, payload) -> None:
    path = tmp_path / "m.json.gz"
    data = gzip.compress(json.dumps(_doc(payload)).encode())
    path.write_bytes(data[: len(data) // 2])
    _refused(path, "truncated or damaged")
    path.write_bytes(pickle.dumps({"format": "poseapp-model"}))
    _refused(path, "not a poseapp model file")
    _refused(tmp_path, "is a folder")
    big = tmp_path / "big.json"
    with open(big, "wb") as stream:
        stream.truncate(MAX_MODEL_BYTES + 10)
    _refused(big, "larger than")


@pytest.mark.parametrize("label", ["", "a b", "X\x1b[2J", "Ü", "X" * 65, "STAND\n"])
def test_class_names_outside_the_label_alphabet_are_refused(tmp_path: Path, payload, label):
    bad = dict(payload, classes=[label, *payload["classes"][1:]])
    path = tmp_path / "m.json"
    with pytest.raises(ModelFileError, match="label"):
        write_model_file(path, bad)
    path.write_text(json.dumps(_doc(bad)))
    message = _refused(path, "label")
    assert "\x1b" not in message


def test_a_saved_model_reads_back(tmp_path: Path, payload: dict) -> None:
    path = tmp_path / "m.json.gz"
    write_model_file(path, payload)
    assert read_model_file(path) == json.loads(json.dumps(payload))
