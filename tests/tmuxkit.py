"""A real terminal for TUI tests: tmux, each test on a tmux server of its own.

A private server (``tmux -L NAME``) keeps tests apart from the user's tmux and from other
test runs on the machine: with the shared default server, one run's last session closing
could take the server down while another run was creating its session.
"""

from __future__ import annotations

import os
import subprocess
import time
import uuid

from conftest import require_program

#: Printed by the pane's shell when the program ends, followed by its exit code.
EXITED = "POSEAPP-EXITED-"


def tmux_command(server: str) -> list[str]:
    """``tmux -L SERVER``: every call of one test goes to that test's own server."""
    return [require_program("tmux"), "-L", server]


class Tmux:
    """One detached tmux session running a shell command; keys in, screen text out."""

    def __init__(self, command: str, cwd: str, size: tuple[int, int] = (80, 24)) -> None:
        self.name = f"poseapp-test-{uuid.uuid4().hex[:8]}"
        self.tmux = tmux_command(self.name)
        env = {**os.environ, "TERM": "xterm-256color"}
        subprocess.run([*self.tmux, "new-session", "-d", "-s", self.name, "-x", str(size[0]),
                        "-y", str(size[1]), "-c", cwd, command], check=True, env=env)

    def keys(self, *keys: str) -> None:
        subprocess.run([*self.tmux, "send-keys", "-t", self.name, *keys], check=True)

    def text(self, *keys: str) -> None:
        """Literal text, all at once (machine typing speed)."""
        subprocess.run([*self.tmux, "send-keys", "-t", self.name, "-l", *keys], check=True)

    def screen(self, joined: bool = False) -> str:
        """The visible screen (``joined``: wrapped lines joined)."""
        out = subprocess.run([*self.tmux, "capture-pane", "-p", *(["-J"] if joined else []),
                              "-t", self.name], check=False, capture_output=True, text=True)
        return out.stdout

    def history(self) -> str:
        """The whole pane, scrollback included (what a crash printed before the screen)."""
        out = subprocess.run([*self.tmux, "capture-pane", "-p", "-J", "-S", "-", "-t",
                              self.name], check=False, capture_output=True, text=True)
        return out.stdout or f"(no pane: {out.stderr.strip()})"

    def wait_for(self, *needles: str, timeout: float = 30.0, joined: bool = False) -> str:
        """The screen once it shows every one of ``needles`` (``timeout``: a hang guard)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            shown = self.screen(joined)
            if all(needle in shown for needle in needles):
                return shown
            if EXITED in shown:  # the program ended: no use waiting
                break
            time.sleep(0.2)
        raise AssertionError(f"{needles!r} never appeared; the pane:\n{self.history()}")

    def pane_pid(self) -> int:
        """The pid of the pane's shell (the program is its child)."""
        out = subprocess.run([*self.tmux, "list-panes", "-t", self.name, "-F",
                              "#{pane_pid}"], capture_output=True, text=True, check=True)
        return int(out.stdout.strip())

    def close(self) -> None:
        subprocess.run([*self.tmux, "kill-server"], capture_output=True, check=False)
