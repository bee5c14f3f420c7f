"""Latency from a frame's arrival to its pose event, for each frame source, side by side.

    python bench/stream_latency.py [--seconds 20] [--users 1] [--model MODEL.json]

A sender thread plays a simulated person changing pose every 1.5 s at 30 frames/s into
each source in turn: a file (``.jsonl``, read as fast as it goes), stdin (a real pipe),
UDP datagrams and OSC messages (python-osc, real loopback sockets). The main thread runs
``RecognizeSession.on_frame`` on every frame the source hands over, with ``--events-out
udp://`` sending the pose events to a listener, as ``poseapp recognize --headless`` does.

Reported per source (milliseconds, p50 / p99 / max over every frame; pose events apart):
- ``arrival -> done``: from the receiver thread's arrival stamp (the session clock) until
  the frame has been classified and any pose event emitted; for a file, from the moment
  the reader hands the frame over;
- ``sent -> done``: from the sender's send() call (same clock), i.e. including the pipe or
  socket, the parsing and the hand-over queue;
- ``sent -> event out``: for each pose event, from the send of the frame that triggered it
  to the event's datagram arriving at the ``--events-out`` listener.
"""

from __future__ import annotations

import argparse
import os
import socket
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

RATE = 30.0


def train_model(seed: int = 0):
    from poseapp.events import ALL_LABELS
    from poseapp.learning.tree import PoseModel
    from poseapp.sim.recordings import simulate_batch

    return PoseModel("body").fit(simulate_batch(3, ALL_LABELS, seconds_per_pose=3.0, seed=seed))


def performance(seconds: float, users: int, seed: int = 5):
    """Frames of ``users`` people changing pose every 1.5 s, in time order."""
    from poseapp.events import ALL_LABELS
    from poseapp.sim.people import random_people
    from poseapp.sim.simulator import BodySimulator
    from poseapp.skeleton import FrameBatch

    rng = np.random.default_rng(seed)
    parts = []
    for user, person in enumerate(random_people(users, seed=seed), start=1):
        sim = BodySimulator(person, seed + user, RATE, user=user, pose=ALL_LABELS[0])
        chunks = []
        while sim.t < seconds:
            chunks.append(sim.run(int(1.5 * RATE)))
            sim.set_pose(ALL_LABELS[int(rng.integers(len(ALL_LABELS)))])
        parts.append(FrameBatch.concat(chunks))
    batch = FrameBatch.concat(parts)
    return batch.select(np.argsort(batch.t, kind="stable"))


def percentiles(values: list[float]) -> str:
    if not values:
        return "-"
    ms = np.asarray(values) * 1000.0
    return f"{np.percentile(ms, 50):6.2f} / {np.percentile(ms, 99):6.2f} / {ms.max():6.2f}"


class Listener:
    """Receives the --events-out datagrams and stamps them."""

    def __init__(self, clock) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.clock = clock
        self.arrivals: list[float] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self.sock.recv(65536)
            except TimeoutError:
                continue
            self.arrivals.append(self.clock.now())

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self.sock.close()


def run_source(kind: str, model, batch, directory: Path) -> dict[str, str]:
    from poseapp.clock import SessionClock
    from poseapp.formats.jsonl import frame_line, header_dict, write_frames
    from poseapp.live.events_out import open_events_out
    from poseapp.session.recognize import RecognizeSession
    from poseapp.sources.files import FileSource
    from poseapp.sources.lines import StdinSource, UdpSource
    from poseapp.sources.osc import FRAME_ADDRESS, OscSource, frame_args

    clock = SessionClock()
    listener = Listener(clock)
    sink = open_events_out(f"udp://127.0.0.1:{listener.port}")
    event_frames: list[int] = []
    done: list[float] = []
    arrived: list[float] = []

    def emit(record):
        sink.send(record)
        if record["event"] == "pose":
            event_frames.append(len(done))  # the frame being processed triggered it

    session = RecognizeSession(model, emit=emit)
    frames = [batch.frame(i) for i in range(len(batch))]
    sent: list[float] = []
    sender = None
    if kind == "file":
        path = directory / "perf.jsonl"
        write_frames(path, batch)
        source = FileSource(path)
    else:
        if kind == "stdin":
            read_end, write_end = os.pipe()
            pipe_out = os.fdopen(write_end, "wb")
            pipe_out.write(
                (__import__("json").dumps(header_dict()) + "\n").encode())
            pipe_out.flush()
            source = StdinSource(os.fdopen(read_end, "rb"), clock=clock)

            def send(frame):
                pipe_out.write(frame_line(frame))
                pipe_out.flush()

            def finish():
                pipe_out.close()
        elif kind == "udp":
            source = UdpSource("127.0.0.1", 0, clock=clock)
            out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

            def send(frame):
                out.sendto(frame_line(frame), source.address)

            def finish():
                out.close()
        else:
            from pythonosc.udp_client import SimpleUDPClient

            source = OscSource("127.0.0.1", 0, clock=clock)
            client = SimpleUDPClient(*source.address)

            def send(frame):
                client.send_message(FRAME_ADDRESS, frame_args(frame))

            def finish():
                pass
        source.start()
        lines = frames

        def play():
            start = clock.now()
            for i, frame in enumerate(lines):
                delay = start + i / (RATE * max(1, len(set(batch.user.tolist())))) - clock.now()
                if delay > 0:
                    time.sleep(delay)
                sent.append(clock.now())
                send(frame)
            time.sleep(0.3)
            finish()
            if kind != "stdin":
                source.close()

        sender = threading.Thread(target=play, daemon=True)
        sender.start()
    for frame in source:
        got = clock.now()
        arrived.append(got if kind == "file" else frame.t)
        session.on_frame(frame)
        done.append(clock.now())
    if sender is not None:
        sender.join()
    sink.close()
    time.sleep(0.2)
    listener.close()
    n = len(done)
    lat_arrival = [d - a for d, a in zip(done, arrived, strict=True)]
    row = {"frames": f"{n}/{len(frames)}", "arrival -> done": percentiles(lat_arrival)}
    if sent:
        row["sent -> done"] = percentiles([d - s for d, s in zip(done, sent, strict=False)])
        outs = [listener.arrivals[k] - sent[i] for k, i in enumerate(event_frames)
                if k < len(listener.arrivals) and i < len(sent)]
        row["sent -> event out"] = percentiles(outs)
    else:
        outs = [listener.arrivals[k] - arrived[i] for k, i in enumerate(event_frames)
                if k < len(listener.arrivals)]
        row["sent -> event out"] = percentiles(outs) + " (from read)"
    row["events"] = str(len(event_frames))
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--users", type=int, default=1)
    parser.add_argument("--model", type=Path)
    args = parser.parse_args()
    if args.model:
        from poseapp.learning.tree import PoseModel

        model = PoseModel.load(args.model)
    else:
        model = train_model()
    batch = performance(args.seconds, args.users)
    print(f"{len(batch)} frames, {args.users} user(s), {args.seconds:g} s at {RATE:g} frames/s; "
          f"load average {os.getloadavg()[0]:.1f}")
    print(f"{'source':<7} {'frames':>10}  {'arrival -> done ms':>24}  {'sent -> done ms':>24}  "
          f"{'sent -> event out ms':>24}  events   (p50 / p99 / max)")
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("file", "stdin", "udp", "osc"):
            row = run_source(kind, model, batch, Path(tmp))
            print(f"{kind:<7} {row['frames']:>10}  {row['arrival -> done']:>24}  "
                  f"{row.get('sent -> done', '-'):>24}  {row['sent -> event out']:>24}  "
                  f"{row['events']:>6}", flush=True)


if __name__ == "__main__":
    main()
