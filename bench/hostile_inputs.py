"""Time and peak memory of poseapp on a few hostile inputs, each in a child process.

Cases: a 1 MB ``.jsonl.gz`` holding one 1 GB line; a ``.json.gz`` model inflating to 1 GB;
the 213-byte grammar with nine references to a ten-alternative rule; three grammar slots
of 200 synonyms; 400 nested brackets; a chain of 3,000 rules. Each child is limited to
``--memory`` MB of address space and ``--timeout`` seconds, so an older poseapp that
explodes on them is stopped and reported (run with ``PYTHONPATH=<old checkout>``).

Usage: ``python bench/hostile_inputs.py [--memory 3000] [--timeout 60]``
"""

from __future__ import annotations

import argparse
import gzip
import resource
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path

H = "#ABNF 1.0 UTF-8;\n"
GRAMMARS = {
    "grammar: 9 refs x 10 alternatives": H + "$r = " + "|".join(f'"w{i}"' for i in range(10))
    + ';\npublic $root = "go"{<@A X>} ' + " ".join(["$r"] * 9) + ";\n",
    "grammar: 3 slots x 200 synonyms": H + "public $root = " + " ".join(
        "(" + "|".join(f'"s{k}w{i}":V' for i in range(200)) + f"){{<@S{k} $value>}}"
        for k in range(3)) + ";\n",
    "grammar: 400 nested brackets": H + "public $root = " + "(" * 400 + '"a"' + ")" * 400
    + "{<@A X>};\n",
    "grammar: chain of 3000 rules": H + "".join(f"$r{i} = $r{i + 1};\n" for i in range(3000))
    + '$r3000 = "a";\npublic $root = $r0 {<@A X>};\n',
}

CHILD = r"""
import sys, time, resource
kind, path = sys.argv[1], sys.argv[2]
start = time.perf_counter()
try:
    if kind == "frames":
        from poseapp.formats.jsonl import read_batch
        batch, skipped = read_batch(path)
        result = f"read {len(batch)} frames, {len(skipped)} lines skipped"
    elif kind == "model":
        try:
            from poseapp.learning.tree import PoseModel
        except ImportError:
            from poseapp.learning.model import PoseModel
        PoseModel.load(path)
        result = "loaded"
    else:
        from poseapp.speech.abnf import compile_grammar, parse
        g = compile_grammar(parse(open(path, encoding="utf-8").read()))
        result = f"compiled, {len(g.phrases)} phrases"
except Exception as exc:
    result = f"{type(exc).__name__}: {str(exc)[:90]}"
elapsed = time.perf_counter() - start
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(f"{elapsed:.2f}\t{peak:.0f}\t{result}")
"""


def _files(folder: Path) -> list[tuple[str, str, Path]]:
    cases = []
    frames = folder / "line.jsonl.gz"
    header = (b'{"format":"poseapp-frames","version":1,"joints":["head","neck","torso",'
              b'"left_shoulder","left_elbow","left_hand","right_shoulder","right_elbow",'
              b'"right_hand","left_hip","left_knee","left_foot","right_hip","right_knee",'
              b'"right_foot"],"units":"m"}\n')
    with gzip.open(frames, "wb", compresslevel=9) as stream:
        stream.write(header)
        block = b" " * (1 << 20)
        for _ in range(1024):
            stream.write(block)
        stream.write(b"\n")
    cases.append(("frames: one 1 GB line in a gzip", "frames", frames))
    model = folder / "bomb.json.gz"
    compressor = zlib.compressobj(9, zlib.DEFLATED, 16 + zlib.MAX_WBITS)
    with open(model, "wb") as stream:
        stream.write(compressor.compress(b'{"format": "poseapp-model", "pad": "'))
        for _ in range(1024):
            stream.write(compressor.compress(b" " * (1 << 20)))
        stream.write(compressor.compress(b'"}') + compressor.flush())
    cases.append(("model: gzip inflating to 1 GB", "model", model))
    for name, text in GRAMMARS.items():
        path = folder / f"g{len(cases)}.abnf"
        path.write_text(text)
        cases.append((name, "grammar", path))
    return cases


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--memory", type=int, default=3000, help="MB of address space per case")
    parser.add_argument("--timeout", type=float, default=60.0)
    args = parser.parse_args(argv)
    limit = args.memory << 20

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    with tempfile.TemporaryDirectory() as folder:
        cases = _files(Path(folder))
        print(f"{'case':38} {'bytes':>9} {'seconds':>8} {'peak MB':>8}  result")
        for name, kind, path in cases:
            size = path.stat().st_size
            started = time.perf_counter()
            try:
                done = subprocess.run([sys.executable, "-c", CHILD, kind, str(path)],
                                      capture_output=True, text=True, timeout=args.timeout,
                                      preexec_fn=cap)
                line = done.stdout.strip().splitlines()[-1] if done.stdout.strip() else (
                    f"{time.perf_counter() - started:.2f}\t-\tdied: "
                    + (done.stderr.strip().splitlines() or ["?"])[-1][:80])
            except subprocess.TimeoutExpired:
                line = f">{args.timeout:.0f}\t-\tstopped after {args.timeout:.0f} s"
            seconds, peak, result = line.split("\t", 2)
            print(f"{name:38} {size:9} {seconds:>8} {peak:>8}  {result}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
