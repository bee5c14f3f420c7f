"""Fuzz the public readers with seeded hostile cases and count the outcomes.

For each loader (frame files, CSV, ARFF, CAD-60, ABNF grammars, model files) ``--cases``
mutated copies of valid seed files (``tests/fuzz/cases.py``) are read through the public
reader, each in a child process with a time limit, and counted as:

- crash: an exception outside the PoseappError family (a traceback reaches the user), or a
  multi-line / terminal-unsafe error message,
- hang: no answer within ``--timeout`` seconds (default 10),
- accepted: read, but something read breaks an invariant (garbage silently accepted),
- refused / ok: the expected outcomes.

Usage: ``python bench/fuzz_counts.py [--cases 3000] [--loaders frames,csv,...] [--seed 0]``
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import random
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "fuzz"))

import cases  # noqa: E402 - the shared case generator lives with the fuzz tests


def _worker(jobs, results) -> None:
    with tempfile.TemporaryDirectory() as folder:
        while True:
            job = jobs.get()
            if job is None:
                return
            index, loader, data = job
            outcome = cases.run_case(loader, data, Path(folder))
            results.put((index, outcome.kind, outcome.detail))


def _case(loader: str, rng: random.Random) -> bytes:
    seed = rng.choice(cases.seeds(loader))
    data = cases.mutate(seed, cases.random_mutations(rng, rng.randint(1, 4)))
    if seed[:2] == b"\x1f\x8b" and rng.random() < 0.5:
        import gzip
        plain = gzip.decompress(seed)
        data = gzip.compress(cases.mutate(plain, cases.random_mutations(rng, 2)), mtime=0)
        if rng.random() < 0.3:
            data = data[: rng.randrange(1, len(data))]
    return data


def run(loader: str, n: int, seed: int, timeout: float) -> dict:
    """Counts for one loader; one worker process, restarted after a hang."""
    rng = random.Random(f"{loader}-{seed}")
    counts: Counter[str] = Counter()
    examples: dict[str, list[str]] = {}
    ctx = mp.get_context("fork")
    started = time.perf_counter()
    index = 0
    while index < n:
        jobs, results = ctx.Queue(), ctx.Queue()
        worker = ctx.Process(target=_worker, args=(jobs, results), daemon=True)
        worker.start()
        try:
            while index < n:
                data = _case(loader, rng)
                jobs.put((index, loader, data))
                try:
                    _, kind, detail = results.get(timeout=timeout)
                except Exception:  # queue.Empty: a hang
                    kind, detail = "hang", f"{len(data)} bytes"
                    counts[kind] += 1
                    examples.setdefault(kind, []).append(detail)
                    index += 1
                    break
                counts[kind] += 1
                if kind in ("crash", "accepted", "hang") and len(examples.get(kind, [])) < 5:
                    examples.setdefault(kind, []).append(detail)
                index += 1
        finally:
            worker.kill()
            worker.join()
    return {"loader": loader, "cases": n, "seconds": round(time.perf_counter() - started, 1),
            "counts": dict(counts), "examples": examples}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=3000)
    parser.add_argument("--loaders", default=",".join(cases.LOADERS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=10.0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    print(f"{'loader':8} {'cases':>6} {'crash':>6} {'hang':>5} {'accepted':>8} {'refused':>8} "
          f"{'ok':>6} {'seconds':>8}")
    failed = False
    for loader in args.loaders.split(","):
        result = run(loader, args.cases, args.seed, args.timeout)
        c = result["counts"]
        print(f"{loader:8} {result['cases']:6} {c.get('crash', 0):6} {c.get('hang', 0):5} "
              f"{c.get('accepted', 0):8} {c.get('refused', 0):8} {c.get('ok', 0):6} "
              f"{result['seconds']:8}", flush=True)
        for kind, items in result["examples"].items():
            for item in items:
                print(f"    {kind}: {item}")
        if args.json:
            print(json.dumps(result))
        failed |= any(c.get(k, 0) for k in ("crash", "hang", "accepted"))
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
