"""Frame file speed: JSON Lines (plain and gzip) write/read, CSV export/import, CAD-60 import.

    python bench/frames_io.py [--frames 100000] [--cad60 ../shared/data/cad60-subject1]

The frames are a smooth synthetic 30 frames/s recording (a skeleton drifting and turning
slowly, with sensor noise), so file sizes are like those of a real session. Target: a
100k-frame file reads in a few seconds.
"""

from __future__ import annotations

import argparse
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
    args = parser.parse_args()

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


if __name__ == "__main__":
    main()
