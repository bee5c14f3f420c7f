"""Pose events out over real loopback sockets: JSON datagrams and OSC (python-osc's server)."""

from __future__ import annotations

import json
import socket
import threading
import time

import pytest
from pythonosc.dispatcher import Dispatcher
from pythonosc.osc_server import ThreadingOSCUDPServer

from poseapp.cli import main
from poseapp.live.events_out import EventSink, EventsOutError, open_events_out

POSE = {"event": "pose", "v": 1, "t": 1.25, "user": 2, "label": "SIT_TURNED_LEFT",
        "confidence": 0.875, "sentence": "x", "spoken": False}
LOST = {"event": "lost", "v": 1, "t": 3.5, "user": 2, "label": None, "confidence": 0.0,
        "sentence": "", "spoken": False}


@pytest.fixture
def receiver():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(5.0)
    yield sock
    sock.close()


@pytest.fixture
def osc_server():
    got: list[tuple] = []
    dispatcher = Dispatcher()
    dispatcher.map("/poseapp/*", lambda address, *args: got.append((address, *args)))
    server = ThreadingOSCUDPServer(("127.0.0.1", 0), dispatcher)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield server.server_address[1], got
    server.shutdown()
    server.server_close()


def wait_for(condition, timeout: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.01)
    return condition()


def test_udp_sends_one_json_record_per_datagram(receiver):
    port = receiver.getsockname()[1]
    with open_events_out(f"udp://127.0.0.1:{port}") as sink:
        sink.send(POSE)
        sink.send({"event": "warning", "message": "not a pose: stays local"})
        sink.send(LOST)
    assert json.loads(receiver.recv(65536)) == POSE
    assert json.loads(receiver.recv(65536)) == LOST
    assert sink.stats.as_dict() == {"sent": 2, "dropped": 0, "errors": 0}


def test_osc_sends_pose_and_lost_messages(osc_server):
    port, got = osc_server
    with open_events_out(f"osc://127.0.0.1:{port}") as sink:
        sink.send(POSE)
        sink.send(LOST)
    assert wait_for(lambda: len(got) == 2)
    address, user, label, confidence, t = got[0]
    assert (address, user, label) == ("/poseapp/pose", 2, "SIT_TURNED_LEFT")
    assert confidence == pytest.approx(0.875) and t == pytest.approx(1.25)
    assert got[1] == ("/poseapp/lost", 2)


class GatedSink(EventSink):
    """A real sink whose sender thread waits at a gate: a consumer that fell behind."""

    def __init__(self, *args, **kwargs):
        self.gate = threading.Event()
        super().__init__(*args, **kwargs)

    def _run(self):
        self.gate.wait()
        super()._run()


def test_a_stalled_sender_never_blocks_and_drops_the_oldest(receiver):
    port = receiver.getsockname()[1]
    sink = GatedSink("udp", "127.0.0.1", port, queue_records=4)
    sending = threading.Thread(
        target=lambda: [sink.send({**POSE, "t": float(i)}) for i in range(10)], daemon=True)
    sending.start()
    # The sender thread is stalled until the gate opens: a send that waited for it would
    # never return. All ten returned with the gate still shut (30 s: only a hang guard).
    sending.join(timeout=30)
    assert not sending.is_alive() and not sink.gate.is_set()
    sink.gate.set()
    sink.close()
    times = [json.loads(receiver.recv(65536))["t"] for _ in range(4)]
    assert times == [6.0, 7.0, 8.0, 9.0]  # the newest records survive
    assert sink.stats.dropped == 6 and sink.stats.sent == 4


def test_nobody_listening_is_not_an_error():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    with open_events_out(f"osc://127.0.0.1:{port}") as sink:
        for _ in range(3):
            sink.send(POSE)
    assert sink.stats.sent + sink.stats.errors == 3


@pytest.mark.parametrize("spec", ["tcp://x:1", "camera:0", "udp://127.0.0.1", "sim"])
def test_bad_events_out_values(spec):
    with pytest.raises(EventsOutError) as info:
        open_events_out(spec)
    assert "\n" not in str(info.value)


def test_recognize_sends_the_records_it_prints(tmp_path, capsys, receiver, pose_model):
    from builders import PEOPLE

    from poseapp.formats.jsonl import write_frames
    from poseapp.sim.simulator import BodySimulator
    from poseapp.skeleton import FrameBatch

    sim = BodySimulator(PEOPLE[0], 2, 30.0, user=1, pose="STAND_LOOKING_RIGHT")
    first = sim.run(60)
    sim.set_pose("SIT_POINTING_LEFT")
    write_frames(tmp_path / "f.jsonl", FrameBatch.concat([first, sim.run(75)]))
    pose_model.save(tmp_path / "model.json")
    port = receiver.getsockname()[1]
    code = main(["recognize", "--headless", "--no-voice", "--model", str(tmp_path / "model.json"),
                 "--frames", str(tmp_path / "f.jsonl"), "--events-out", f"udp://127.0.0.1:{port}"])
    assert code == 0
    printed = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    expected = [r for r in printed if r["event"] in ("pose", "lost")]
    assert [r["label"] for r in expected if r["event"] == "pose"] == [
        "STAND_LOOKING_RIGHT", "SIT_POINTING_LEFT"]
    received = [json.loads(receiver.recv(65536)) for _ in expected]
    assert received == expected
