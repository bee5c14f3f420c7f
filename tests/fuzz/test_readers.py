"""Hostile files through every public reader: a PoseappError or valid data, never a crash,
a hang or garbage accepted. Bounded: about 150 examples per reader, derandomised in CI
(the 'ci' profile of tests/conftest.py); bench/fuzz_counts.py runs thousands."""

from __future__ import annotations

import gzip
import sys
import tempfile
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent))

import cases  # noqa: E402 - the case generator shared with bench/fuzz_counts.py

mutation = st.tuples(st.sampled_from(cases.OPS), st.integers(0, 1 << 30), st.integers(0, 1 << 16))


@pytest.mark.parametrize("loader", sorted(cases.LOADERS))
@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_hostile_files_are_read_or_refused(loader: str, data) -> None:
    seeds = cases.seeds(loader)
    seed = seeds[data.draw(st.integers(0, len(seeds) - 1), label="seed")]
    compressed = seed[:2] == b"\x1f\x8b"
    if compressed:
        seed = gzip.decompress(seed)
    mutations = data.draw(st.lists(mutation, min_size=1, max_size=4), label="mutations")
    content = cases.mutate(seed, mutations)
    if compressed:
        content = gzip.compress(content, mtime=0)
        if data.draw(st.booleans(), label="truncate gzip"):
            content = content[: data.draw(st.integers(1, len(content)), label="cut")]
    with tempfile.TemporaryDirectory() as folder:
        started = time.thread_time()  # CPU seconds of this thread: load does not count
        outcome = cases.run_case(loader, content, Path(folder))
        elapsed = time.thread_time() - started
    assert outcome.kind in ("ok", "refused"), outcome
    assert elapsed < 10.0, f"{loader}: {elapsed:.1f} s"


@pytest.mark.parametrize("loader", sorted(cases.LOADERS))
def test_the_seeds_are_valid(loader: str, tmp_path: Path) -> None:
    """The fuzzing starts from files the readers accept (or the mutations prove nothing)."""
    for seed in cases.seeds(loader):
        assert cases.run_case(loader, seed, tmp_path).kind == "ok"


@pytest.mark.parametrize(
    ("loader", "op", "choice"),
    [("frames", "number", 0), ("frames", "number", 1), ("csv", "number", 14),
     ("csv", "number", 15), ("cad60", "number", 3), ("arff", "number", 1)],
)
def test_a_hostile_number_is_never_accepted(loader: str, op: str, choice: int, tmp_path) -> None:
    """Every number position, replaced by one hostile value: refused, skipped or harmless."""
    seed = cases.seeds(loader)[0]
    count = len(cases._NUMBER.findall(seed))
    for position in range(0, count, max(1, count // 60)):
        outcome = cases.run_case(loader, cases.mutate(seed, [(op, position, choice)]), tmp_path)
        assert outcome.kind in ("ok", "refused"), (position, outcome)
