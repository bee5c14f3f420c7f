"""Frame file speed: JSON Lines (plain and gzip) write/read, CSV export/import, CAD-60 import,
and the columnar archives (Parquet, .npz) against JSON Lines with and without orjson.

    python bench/frames_io.py [--frames 100000] [--cad60 ../shared/data/cad60-subject1]
    python bench/frames_io.py --archives [--people 6 --minutes 60] [--formats parquet npz] [--repeats 3]

The frames are a smooth synthetic 30 frames/s recording (a skeleton drifting and turning
slowly, with sensor noise), so file sizes are like those of a real session. Targets: a
100k-frame file reads in a few seconds; an hour of 6 people (648,000 frames) is read by any
command in <= 3 s (issue 14): ``--archives`` times, side by side in one run, reading the
same frames as .jsonl, .jsonl.gz (orjson on and off), .parquet, .npz (uncompressed, memory-mapped)
and the zlib .npz of earlier versions (``--formats`` picks some), in process
(``read_frames`` -> one FrameBatch) and as a whole ``poseapp frames info`` process.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def synthetic_batch(n: int, seed: int = 0):
    from scipy.spatial.transform import Rotation

    from poseapp.skeleton import N_JOINTS, FrameBatch

    rng = np.random.default_rng(seed)
    base = rng.uniform(-0.4, 0.4, size=(N_JOINTS, 3)) + [0.0, 0.0, 2.5]
    drift = np.cumsum(rng.normal(scale=0.002, size=(n, 1, 3)), axis=0)
    pos = base + drift + rng.normal(scale=0.003, size=(n, N_JOINTS, 3))
    yaw = np.cumsum(rng.normal(scale=0.01, size=n))
    angles = np.stack([np.zeros(n), yaw, np.zeros(n)], axis=1)
    turn = Rotation.from_euler("xyz", angles).as_quat()
    orient = np.repeat(turn[:, None, :], N_JOINTS, axis=1)
    orient += rng.normal(scale=0.003, size=orient.shape)
    orient /= np.linalg.norm(orient, axis=2, keepdims=True)
    conf = np.where(rng.uniform(size=(n, N_JOINTS)) < 0.05, 0.5, 1.0)
    labels = np.empty(n, dtype=object)
    labels[:] = ["STAND_TURNED_LEFT" if (i // 300) % 2 else "SIT_LOOKING_FORWARD" for i in range(n)]
    return FrameBatch(t=np.arange(n) / 30.0, user=np.ones(n, dtype=np.int64), pos=pos,
                      orient=orient, conf=conf, labels=labels)


def timed(fn):
    """(result, (wall seconds, CPU seconds of this process))."""
    wall, cpu = time.perf_counter(), time.process_time()
    result = fn()
    return result, (time.perf_counter() - wall, time.process_time() - cpu)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=100_000)
    parser.add_argument("--cad60", type=Path, default=Path(__file__).resolve().parents[2] / "shared" / "data" / "cad60-subject1")
    parser.add_argument("--archives", action="store_true",
                        help="compare JSON Lines (orjson on/off), Parquet and .npz instead")
    parser.add_argument("--people", type=int, default=6)
    parser.add_argument("--minutes", type=float, default=60.0)
    parser.add_argument("--tmp", type=Path, default=None, help="folder for the files (/tmp)")
    parser.add_argument("--formats", nargs="+", default=list(ARCHIVE_FORMATS),
                        choices=ARCHIVE_FORMATS, help="with --archives: the formats to time")
    parser.add_argument("--repeats", type=int, default=1,
                        help="with --archives: reads per columnar format (best and worst shown)")
    args = parser.parse_args()
    if args.archives:
        archives(args.people, args.minutes, args.tmp, args.formats, args.repeats)
        return

    from poseapp.formats.cad60 import read_cad60
    from poseapp.formats.csv import read_csv, write_csv
    from poseapp.formats.jsonl import FrameReader, FrameWriter, read_batch, write_frames

    n = args.frames
    batch = synthetic_batch(n)
    rows: list[tuple[str, int, tuple[float, float], str]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for suffix in (".jsonl", ".jsonl.gz"):
            path = Path(tmp) / f"frames{suffix}"
            _, seconds = timed(lambda path=path: write_frames(path, batch))
            size = f"{path.stat().st_size / n:.0f} B/frame"
            rows.append((f"write_frames {suffix}", n, seconds, size))
            (read, skipped), seconds = timed(lambda path=path: read_batch(path))
            assert len(read) == n and not skipped
            rows.append((f"read_batch {suffix}", n, seconds, ""))
            count, seconds = timed(lambda path=path: sum(1 for _ in FrameReader(path)))
            rows.append((f"FrameReader iteration {suffix}", count, seconds, ""))
        live = Path(tmp) / "live.jsonl.gz"
        m = min(n, 20_000)

        def write_live() -> int:
            with FrameWriter(live) as writer:
                for i in range(m):
                    writer.write(batch.frame(i))  # one flushed line per frame
            return m

        _, seconds = timed(write_live)
        rows.append(("FrameWriter.write (flush each) .gz", m, seconds,
                     f"{live.stat().st_size / m:.0f} B/frame"))
        csv_path = Path(tmp) / "frames.csv"
        _, seconds = timed(lambda: write_csv(csv_path, batch))
        rows.append(("write_csv", n, seconds, f"{csv_path.stat().st_size / n:.0f} B/frame"))
        read, seconds = timed(lambda: read_csv(csv_path))
        rows.append(("read_csv", len(read), seconds, ""))
    if args.cad60.is_dir():
        files = sorted(args.cad60.glob("0*.txt"))
        frames, seconds = timed(lambda: sum(len(read_cad60(f)) for f in files))
        rows.append((f"read_cad60 ({len(files)} real files)", frames, seconds, ""))

    # CPU time is what the code costs; wall time also shows a busy machine.
    print(f"{'operation':<40} {'frames':>8} {'wall s':>7} {'cpu s':>7} {'frames/s cpu':>13}  note")
    for name, count, (wall, cpu), note in rows:
        print(f"{name:<40} {count:>8} {wall:>7.2f} {cpu:>7.2f} {count / cpu:>13,.0f}  {note}")


def several_people(people: int, minutes: float):
    """``people`` users side by side for ``minutes`` at 30 frames/s (interleaved in time)."""
    n = int(people * minutes * 60 * 30)
    batch = synthetic_batch(n)
    rng = np.random.default_rng(1)
    batch.user = (np.arange(n) % people).astype(np.int64) + 1
    batch.t = (np.arange(n) // people) / 30.0
    batch.pos += rng.uniform(-0.8, 0.8, size=(people, 1, 3))[np.arange(n) % people] * [1, 0, 1]
    return batch


def _orjson(on: bool) -> None:
    import poseapp.formats.jsonl.lines as jsonl_lines

    if on:
        from orjson import loads
    else:
        loads = json.loads
    jsonl_lines._fast_loads = loads


def _process(path: Path, orjson: bool = True) -> tuple[float, float]:
    """(wall, CPU) seconds of a whole `poseapp frames info PATH --json` process."""
    import resource

    code = ("import sys, poseapp.formats.jsonl.lines as j, json; "
            + ("" if orjson else "j._fast_loads = json.loads; ")
            + "from poseapp.cli import main; sys.exit(main(['frames', 'info', sys.argv[1], '--json']))")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True)
    seconds = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(done.stderr.decode())
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return seconds, cpu


ARCHIVE_FORMATS = ("jsonl", "jsonl.gz", "parquet", "npz", "npz-zlib")


def archives(people: int, minutes: float, tmp_root: Path | None,
             formats: tuple[str, ...] | list[str] = ARCHIVE_FORMATS, repeats: int = 1) -> None:
    """``npz`` is the uncompressed, memory-mapped layout written now; ``npz-zlib`` the
    compressed one of earlier versions (still read)."""
    import os

    from poseapp.formats.columnar import write_archive, write_npz
    from poseapp.formats.jsonl import write_frames
    from poseapp.sources.files import read_frames

    batch = several_people(people, minutes)
    n = len(batch)
    print(f"{people} people x {minutes:g} min at 30 frames/s = {n:,} frames")
    rows: list[tuple[str, float, float, tuple[float, float], str]] = []
    with tempfile.TemporaryDirectory(dir=tmp_root) as tmp:
        files = {name: Path(tmp) / f"hour.{name.replace('-zlib', '.zlib.npz')}"
                 for name in ARCHIVE_FORMATS}
        reference = batch
        if {"jsonl", "jsonl.gz"} & set(formats):
            _, (wall, cpu) = timed(lambda: write_frames(files["jsonl"], batch))
            print(f"  wrote jsonl in {wall:.1f} s")
        if "jsonl.gz" in formats:
            # the same bytes FrameWriter's gzip level 6 makes, compressed by gzip(1) in parallel
            with open(files["jsonl.gz"], "wb") as out:
                subprocess.run(["gzip", "-6", "-c", "-n", str(files["jsonl"])], stdout=out,
                               check=True)
        for name in [f for f in ("jsonl", "jsonl.gz") if f in formats]:
            for orjson in (True, False):
                _orjson(orjson)
                (got, skipped), (wall, cpu) = timed(lambda name=name: read_frames(files[name]))
                assert len(got) == n and not skipped
                reference = got
                proc = _process(files[name], orjson)
                rows.append((f"{name}, orjson {'on' if orjson else 'off'}", wall, cpu, proc,
                             f"{files[name].stat().st_size / n:.0f} B/frame"))
                print("  ", rows[-1])
        _orjson(True)
        columnar = [f for f in ("parquet", "npz", "npz-zlib") if f in formats]
        for name in columnar:
            def write(name=name):
                if name == "npz-zlib":
                    return write_npz(files[name], reference, compressed=True)
                return write_archive(files[name], reference)
            _, (wall, cpu) = timed(write)
            print(f"  wrote {name} in {wall:.1f} s (cpu {cpu:.1f} s)")
        # interleaved, so that every format sees the same load
        timings: dict[str, list] = {name: [] for name in columnar}
        for _ in range(repeats):
            for name in columnar:
                (got, skipped), took = timed(lambda name=name: read_frames(files[name]))
                assert len(got) == n and not skipped
                assert np.abs(got.pos - reference.pos).max() < 1e-6
                assert list(got.labels[:1000]) == list(reference.labels[:1000])
                del got
                timings[name].append((took, _process(files[name])))
                print(f"   {name}: read {took[0]:.2f} s wall, {took[1]:.2f} s cpu; frames info "
                      f"{timings[name][-1][1][0]:.2f} s wall, {timings[name][-1][1][1]:.2f} s "
                      f"cpu (load {os.getloadavg()[0]:.1f})", flush=True)
        for name in columnar:
            size = f"{files[name].stat().st_size / n:.0f} B/frame"
            for (wall, cpu), proc in sorted(timings[name], key=lambda r: r[0][1]):
                rows.append((name, wall, cpu, proc, size))
    if not any(r[0] == "jsonl.gz, orjson on" for r in rows):
        rows.append(("jsonl.gz, orjson on", float("nan"), float("nan"), (np.nan, np.nan), "-"))
    base = next(r for r in rows if r[0] == "jsonl.gz, orjson on")[2]
    print(f"\n{'format':<22} {'read wall s':>11} {'read cpu s':>10} {'frames/s cpu':>13} "
          f"{'x gz':>6} {'info wall s':>11} {'info cpu s':>10}  size")
    for name, wall, cpu, (pwall, pcpu), note in rows:
        print(f"{name:<22} {wall:>11.2f} {cpu:>10.2f} {n / cpu:>13,.0f} {base / cpu:>6.1f} "
              f"{pwall:>11.2f} {pcpu:>10.2f}  {note}")


if __name__ == "__main__":
    main()
