"""A real PulseAudio server with a null sink, for tests that need a microphone and a speaker.

The ``audio_server`` session fixture gives an :class:`AudioServer`: a PulseAudio daemon
whose null sink ``vmic`` is the default sink (what aplay and PortAudio play into) and
whose monitor ``vmic.monitor`` is the default source (what a microphone reads). A WAV
played with ``paplay --device=vmic`` is therefore heard by the application's microphone,
and ``parec --device=vmic.monitor`` records what the application said.

When ``.ci/run`` already started such a server (``PULSE_RUNTIME_PATH`` set and its
``vmic`` sink present) the fixture uses it; otherwise it starts a private one in a
temporary runtime folder, points this process and its children at it, and stops it at
the end of the test session. A developer's own sound server is never touched: the
fixture only uses a server that has a ``vmic`` sink. Without pulseaudio installed the
tests that need it skip (and fail under ``POSEAPP_REQUIRE_ALL=1``).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import wave
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from conftest import require

SINK = "vmic"
SOURCE = f"{SINK}.monitor"
#: Seconds of silence :meth:`AudioServer.play` plays before and after a WAV.
PLAY_LEAD, PLAY_TAIL = 0.25, 0.5


def _pactl(*args: str, env: dict[str, str] | None = None, timeout: float = 10) -> subprocess.CompletedProcess:
    return subprocess.run(["pactl", *args], capture_output=True, text=True, timeout=timeout,
                          env=env, check=False)


def server_ready(env: dict[str, str] | None = None) -> bool:
    """True when a server answers at the environment's runtime path and has the vmic sink."""
    try:
        info = _pactl("info", env=env)
        sinks = _pactl("list", "short", "sinks", env=env)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return info.returncode == 0 and any(
        line.split("\t")[1:2] == [SINK] for line in sinks.stdout.splitlines()
    )


def start_server(runtime: Path, log: Path) -> None:
    """Start PulseAudio as a daemon in ``runtime`` with the null sink as default source."""
    env = {**os.environ, "PULSE_RUNTIME_PATH": str(runtime)}
    env.pop("PULSE_SERVER", None)
    command = [
        "pulseaudio", "-n", "--daemonize=yes", "--exit-idle-time=-1", "--use-pid-file=yes",
        "--high-priority=no", "--realtime=no", "--disallow-exit=no",
        f"--log-target=file:{log}",
        "--load=module-native-protocol-unix",
        f"--load=module-null-sink sink_name={SINK}",
    ]
    done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=30,
                          check=False)
    deadline = time.monotonic() + 10
    while not server_ready(env):
        if time.monotonic() > deadline:
            reason = (done.stderr.strip().splitlines() or [f"exit {done.returncode}"])[-1]
            raise RuntimeError(f"pulseaudio did not start: {reason}")
        time.sleep(0.05)
    _pactl("set-default-sink", SINK, env=env)
    _pactl("set-default-source", SOURCE, env=env)


def stop_server(runtime: Path) -> None:
    """Stop the server of ``runtime`` (``pactl exit``, then its pid if it is still there)."""
    env = {**os.environ, "PULSE_RUNTIME_PATH": str(runtime)}
    with contextlib.suppress(OSError, subprocess.TimeoutExpired):
        _pactl("exit", env=env, timeout=5)
    pid_file = runtime / "pid"
    deadline = time.monotonic() + 5
    while pid_file.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    with contextlib.suppress(OSError, ValueError):
        os.kill(int(pid_file.read_text().split()[0]), 15)


def _stop_when_gone(pid: int, runtime: Path) -> None:
    """A watchdog process: when this test process dies without its teardown (killed, timed
    out), stop the server it started and remove its folder, so no daemon is left behind."""
    script = (
        f"while kill -0 {pid} 2>/dev/null; do sleep 2; done; "
        f"PULSE_RUNTIME_PATH='{runtime}' pactl exit >/dev/null 2>&1; sleep 3; "
        f"[ -f '{runtime}/pid' ] && kill $(cat '{runtime}/pid') 2>/dev/null; "
        f"rm -rf '{runtime}'"
    )
    subprocess.Popen(["sh", "-c", script], start_new_session=True, stdin=subprocess.DEVNULL,
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


@dataclass
class AudioServer:
    """The server the tests use: play into ``sink``, record ``source``."""

    runtime: Path
    sink: str = SINK
    source: str = SOURCE
    started_here: bool = False

    @property
    def env(self) -> dict[str, str]:
        """The environment for a child process that must use this server."""
        env = {**os.environ, "PULSE_RUNTIME_PATH": str(self.runtime)}
        env.pop("PULSE_SERVER", None)
        return env

    def play(self, wav: Path, latency_ms: int = 1000) -> subprocess.Popen:
        """Start playing ``wav`` into the sink (heard by every recorder of the source),
        after ``PLAY_LEAD`` seconds of silence: the WAV's sample at t is in the sink at about
        (this call) + ``PLAY_LEAD`` + t.

        The stream keeps ``latency_ms`` of audio queued in the server, so playback is
        continuous: with 20 ms queued, paplay underran on a loaded machine (load 5-7 on 2
        cores: the stream stopped and restarted 10-20 times a session), and each underrun put
        the rest of the WAV later (0.2-0.4 s after 15 s), which test_mic_session measured as
        late segments. With that much queued the null sink mixes a new stream in at once
        (a rewind) and its monitor misses the first 80-90 ms it had already delivered: the
        lead of silence is what is lost. A tail of silence follows the WAV's own audio
        (sent through paplay's stdin).
        """
        with wave.open(str(wav)) as source:
            rate, channels, width = (source.getframerate(), source.getnchannels(),
                                     source.getsampwidth())
            data = source.readframes(source.getnframes())
        if width != 2:
            raise ValueError(f"{wav}: only 16-bit WAVs are played here")
        silence = b"\0\0" * channels
        data = silence * int(PLAY_LEAD * rate) + data + silence * int(PLAY_TAIL * rate)
        player = subprocess.Popen(
            ["paplay", "--raw", f"--device={self.sink}", f"--latency-msec={latency_ms}",
             "--format=s16le", f"--rate={rate}", f"--channels={channels}"],
            env=self.env, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )

        def feed(stream=player.stdin) -> None:
            with contextlib.suppress(OSError):  # (BrokenPipeError: the test killed it)
                stream.write(data)
                stream.close()

        threading.Thread(target=feed, daemon=True).start()
        return player

    def record(self, wav: Path, rate: int = 16000) -> subprocess.Popen:
        """Start recording what is played into the sink to ``wav`` (mono, 16-bit)."""
        return subprocess.Popen(
            ["parec", f"--device={self.source}", "--file-format=wav", f"--rate={rate}",
             "--channels=1", "--format=s16le", "--latency-msec=20", str(wav)],
            env=self.env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        )


def _refresh_portaudio() -> None:
    """PortAudio lists devices once, at initialisation: make a loaded sounddevice look again."""
    sd = sys.modules.get("sounddevice")
    if sd is not None:
        with contextlib.suppress(Exception):
            sd._terminate()
            sd._initialize()


@pytest.fixture(scope="session")
def audio_server() -> Iterator[AudioServer]:
    """A PulseAudio server with the null sink ``vmic`` (see the module doc)."""
    require(shutil.which("pulseaudio") is not None and shutil.which("pactl") is not None,
            "pulseaudio is not installed (Debian: pulseaudio pulseaudio-utils libasound2-plugins)")
    require(shutil.which("paplay") is not None and shutil.which("parec") is not None,
            "paplay/parec are missing (Debian package pulseaudio-utils)")
    existing = os.environ.get("PULSE_RUNTIME_PATH")
    if existing and server_ready():
        yield AudioServer(Path(existing))
        return
    saved = {k: os.environ.get(k) for k in ("PULSE_RUNTIME_PATH", "PULSE_SERVER")}
    runtime = Path(tempfile.mkdtemp(prefix="poseapp-pulse-"))
    try:
        start_server(runtime, runtime / "pulseaudio.log")
    except (OSError, RuntimeError, subprocess.TimeoutExpired) as exc:
        shutil.rmtree(runtime, ignore_errors=True)
        require(False, f"cannot start a PulseAudio server: {exc}")
        return
    os.environ["PULSE_RUNTIME_PATH"] = str(runtime)
    os.environ.pop("PULSE_SERVER", None)
    _stop_when_gone(os.getpid(), runtime)
    _refresh_portaudio()
    try:
        yield AudioServer(runtime, started_here=True)
    finally:
        stop_server(runtime)
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
        _refresh_portaudio()
        shutil.rmtree(runtime, ignore_errors=True)
