"""From "para" to the tree: an 18 poses x 20 s teaching session (about 10.8k labelled frames),
the old way and the new ways side by side in one run.

- before: what the session did until this round after STOP: re-read the session folder,
  rewrite dataset.arff, fit with cross-validation, save, load the model back for the screen;
- headless: the session now (``TeachSession``): the one tree on the frames it holds, saved
  and reported (``trained``), then the cross-validation (``cross_validated``), in process;
- TUI: the same in a forkserver child process (``validate_later``, as the TUI runs it): this
  process only waits, so the screen keeps refreshing.

Times run from the STOP command's record to the ``trained`` record (the tree is saved and
can be shown) and to the ``cross_validated`` record. CPU is this process's plus, for the
child, its own (read from /proc). ::

    python bench/para_to_tree.py [--seconds 20] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

TICK = os.sysconf("SC_CLK_TCK")


def script_text(seconds: float, seed: int = 7) -> str:
    """One simulated teacher, wandering, says each of the 18 poses and holds it."""
    from poseapp.events import ALL_LABELS
    from poseapp.speech.grammar import Grammar

    grammar = Grammar.load("es")
    lines = ["poseapp-script 1", "grammar es", f"seed {seed}", "person 1 height=1.70 arm=right",
             f"0.0 pose {ALL_LABELS[0]}", "0.0 wander on"]
    t = 0.5
    for i, label in enumerate(ALL_LABELS):
        if i:
            lines.append(f"{t:.2f} say cambio")
            lines.append(f"{t + 1.0:.2f} pose {label}")
            t += 2.0
        lines.append(f'{t:.2f} say "{grammar.phrase(label)}"')
        t += seconds + 2.0
    lines += [f"{t:.2f} say para", f"{t + 1.0:.2f} end"]
    return "\n".join(lines) + "\n"


def child_cpu(pid: int) -> float:
    """CPU seconds (user + system) of a live process, from /proc."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / TICK


class ChildWatch:
    """The CPU a training child used so far, sampled from /proc every few milliseconds
    (the child belongs to the forkserver: its time never reaches our RUSAGE_CHILDREN)."""

    def __init__(self, pid: int) -> None:
        self.pid, self.cpu = pid, 0.0
        self._thread = threading.Thread(target=self._poll, daemon=True)
        self._thread.start()

    def _poll(self) -> None:
        while Path(f"/proc/{self.pid}").exists():
            self.cpu = max(self.cpu, child_cpu(self.pid))
            time.sleep(0.005)

    def now(self) -> float:
        self.cpu = max(self.cpu, child_cpu(self.pid))
        return self.cpu


class Stopwatch:
    """An ``emit`` that stamps the STOP command and the training records."""

    def __init__(self) -> None:
        self.stamps: dict[str, tuple[float, float]] = {}
        self.children: list[ChildWatch] = []

    def now(self) -> tuple[float, float]:
        cpu = time.process_time() + sum(c.now() for c in self.children)
        return time.perf_counter(), cpu

    def __call__(self, record: dict[str, Any]) -> None:
        kind = record.get("event")
        if kind == "command" and record.get("kind") == "STOP":
            self.stamps["stop"] = self.now()
        elif kind in ("trained", "cross_validated"):
            self.stamps[kind] = self.now()

    def since_stop(self, kind: str) -> tuple[float, float]:
        (w0, c0), (w1, c1) = self.stamps["stop"], self.stamps[kind]
        return w1 - w0, c1 - c0


def run_session(out: Path, frames: list, said: list, child: bool) -> Stopwatch:
    from poseapp.session.runner import TranscriptFeed, run_teach
    from poseapp.session.teach import TeachSession
    from poseapp.session.training import fit_in_child
    from poseapp.speech.grammar import Grammar

    watch = Stopwatch()

    def fit(*args: Any) -> Any:
        stages = fit_in_child(*args)
        watch.children.append(ChildWatch(stages.process.pid))
        return stages

    session = TeachSession(out, Grammar.load("es"), emit=watch,
                           fit=fit if child else None, validate_later=child)
    run_teach(session, frames, TranscriptFeed(said))
    if child:
        # the TUI's driver asks for this next; until it returns this process only waits
        session.complete_training()
    return watch


def run_before(out: Path) -> tuple[float, float]:
    """The path before this round, on a finished session folder (STOP already logged)."""
    from poseapp.learning.tree import PoseModel
    from poseapp.session import store
    from poseapp.speech.grammar import Grammar

    grammar = Grammar.load("es")
    w0, c0 = time.perf_counter(), time.process_time()
    batch, _ = store.load_session(out)
    store.rewrite_dataset(out / store.DATASET, batch,
                          labels=store.dataset_labels(grammar, None, batch))
    model = PoseModel(feature_set="body", language="es").fit(batch)
    model.save(out / "model-before.json")
    shown = PoseModel.load(out / "model-before.json")  # the driver read it back
    shown.describe()
    return time.perf_counter() - w0, time.process_time() - c0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="seconds per pose")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()

    from poseapp.session.script import iter_script_frames, parse_script
    from poseapp.session.training import warm_up

    warm_up()  # as the TUI does when it starts
    script = parse_script(script_text(args.seconds))
    frames = list(iter_script_frames(script))
    said = script.transcript()
    rows: dict[str, list[tuple[float, float]]] = {}
    labelled = 0
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeats):
            for name, child in (("headless", False), ("tui", True)):
                out = Path(tmp) / f"{name}{r}"
                watch = run_session(out, frames, said, child)
                rows.setdefault(f"{name}: STOP -> tree saved and reported", []).append(
                    watch.since_stop("trained"))
                rows.setdefault(f"{name}: STOP -> cross-validated", []).append(
                    watch.since_stop("cross_validated"))
                if name == "headless":
                    rows.setdefault("before: STOP -> tree (cross-validated first)", []).append(
                        run_before(out))
                    from poseapp.session import store

                    labelled = len(store.load_session(out)[0])
    load = os.getloadavg()[0]
    print(f"18 poses x {args.seconds:g} s: {len(frames)} frames, {labelled} labelled; "
          f"{args.repeats} repeats, load average {load:.1f}")
    print(f"{'path':<48} {'wall s (median)':>16} {'CPU s (median)':>16} {'CPU s (min)':>12}")
    for name, values in rows.items():
        walls, cpus = [v[0] for v in values], [v[1] for v in values]
        print(f"{name:<48} {statistics.median(walls):>16.3f} {statistics.median(cpus):>16.3f}"
              f" {min(cpus):>12.3f}")


if __name__ == "__main__":
    main()
