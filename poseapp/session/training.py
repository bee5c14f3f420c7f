"""Training a session's model in two steps: the tree at once, its cross-validation after.

Both steps come from :meth:`PoseModel.fit_stages <poseapp.learning.tree.PoseModel.fit_stages>`
(the first model is the one tree, the second the cross-validated model that ``poseapp train
SESSION_DIR`` gives). They run either here (:func:`fit_here`: the headless front end, tests)
or in a child process (:func:`fit_in_child`: the TUI, whose screen must keep refreshing
while numpy and the tree grower hold this process's GIL).

The child comes from a ``forkserver`` started once with numpy and the learning modules
imported (:func:`warm_up`, called when an app starts, off its UI thread), so a training
starts in milliseconds. It sends each model back as its model-file payload (plain JSON
data, never a pickle of code); a failure in the child, or the child dying (killed, out of
memory), arrives here as a :class:`TrainingError` with one line to show.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import threading
import traceback
from collections.abc import Iterator
from multiprocessing.connection import wait
from typing import Any

from poseapp.errors import PoseappError

#: Imported by the forkserver once, so each training child starts with them loaded.
PRELOAD = ("numpy", "poseapp.learning.tree.estimator", "poseapp.session.training")

_lock = threading.RLock()
_context: Any = None


class TrainingError(PoseappError):
    """The training did not finish (an error in it, or its process was killed)."""


def fit_here(batch: Any, feature_set: str, language: str) -> Iterator[Any]:
    """The two models, fitted in this thread (quick tree, then cross-validated)."""
    from poseapp.learning.tree import PoseModel

    stages = PoseModel(feature_set=feature_set, language=language).fit_stages(batch)
    try:
        yield from stages
    except ValueError as exc:  # e.g. too few frames: the model's own one-line reason
        raise TrainingError(str(exc)) from None


def context() -> Any:
    """The multiprocessing context training children come from (forkserver, preloaded)."""
    global _context
    with _lock:
        if _context is None:
            methods = multiprocessing.get_all_start_methods()
            ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods
                                              else "spawn")
            if ctx.get_start_method() == "forkserver":
                ctx.set_forkserver_preload(list(PRELOAD))
            _context = ctx
        return _context


def warm_up() -> None:
    """Start the forkserver now (it imports numpy and the learning code), so that the first
    training does not wait for it. Cheap to call again; safe from any thread, also while a
    Textual app has replaced ``sys.stderr`` (multiprocessing hands its helper processes
    the file descriptor of ``sys.stderr``, which the replacement does not have)."""
    ctx = context()
    if ctx.get_start_method() != "forkserver":
        return
    from multiprocessing import forkserver

    with _lock:
        replaced = sys.stderr
        try:
            usable = replaced is not None and replaced.fileno() >= 0
        except (AttributeError, OSError, ValueError):
            usable = False
        if not usable and sys.__stderr__ is not None:
            sys.stderr = sys.__stderr__
        try:
            forkserver.ensure_running()
        finally:
            sys.stderr = replaced


def fit_in_child(batch: Any, feature_set: str, language: str) -> ChildTraining:
    """The two models, fitted in a child process (see the module doc)."""
    return ChildTraining(batch, feature_set, language)


class ChildTraining:
    """An iterator over the models a child process fits; :meth:`close` stops the child."""

    def __init__(self, batch: Any, feature_set: str, language: str) -> None:
        warm_up()
        ctx = context()
        self._conn, child_end = ctx.Pipe(duplex=False)
        self.process = ctx.Process(target=_child_main, name="poseapp-training", daemon=True,
                                   args=(child_end, _arrays(batch), feature_set, language))
        self.process.start()
        child_end.close()  # the child holds the only writer: its death reads as EOF here
        self._done = False

    def __iter__(self) -> ChildTraining:
        return self

    def __next__(self) -> Any:
        from poseapp.learning.tree import ModelFileError, PoseModel

        if self._done:
            raise StopIteration
        try:
            # Waiting for the pipe alone is not enough: a child killed before it took its end
            # of the pipe (the forkserver hands it over with the frames) leaves a copy open in
            # this process, and the pipe never reads as closed. The process's sentinel says.
            wait([self._conn, self.process.sentinel])
            if not self._conn.poll():
                raise EOFError
            kind, value = self._conn.recv()
        except (EOFError, OSError):
            self.close()
            code = self.process.exitcode
            raise TrainingError("the training process ended before the model was ready"
                                + (f" (exit code {code})" if code not in (None, 0) else "")
                                ) from None
        if kind == "done":
            self.close()
            raise StopIteration
        if kind == "error":
            self.close()
            raise TrainingError(str(value))
        try:
            return PoseModel.from_payload(value, "the trained model")
        except ModelFileError as exc:
            self.close()
            raise TrainingError(str(exc)) from None

    def close(self) -> None:
        """Stop the child (if it still runs) and free the pipe; idempotent."""
        self._done = True
        if self.process.is_alive():
            self.process.terminate()
        self.process.join(timeout=5.0)
        self._conn.close()


def _arrays(batch: Any) -> dict[str, Any]:
    """A FrameBatch as plain arrays for the pipe (labels as a list of str)."""
    return {"t": batch.t, "user": batch.user, "pos": batch.pos, "orient": batch.orient,
            "conf": batch.conf, "labels": [None if v is None else str(v) for v in batch.labels]}


def _child_main(conn: Any, arrays: dict[str, Any], feature_set: str, language: str) -> None:
    """In the child: fit both stages, send each model's payload, then ``done``. Nothing
    may reach the terminal (a TUI draws on it): output goes to /dev/null, errors to the
    parent."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    os.close(devnull)
    try:
        import numpy as np

        from poseapp.skeleton import FrameBatch

        labels = np.empty(len(arrays["labels"]), dtype=object)
        labels[:] = arrays.pop("labels")
        batch = FrameBatch(**arrays, labels=labels)
        for model in fit_here(batch, feature_set, language):
            conn.send(("model", model.to_payload()))
        conn.send(("done", None))
    except TrainingError as exc:
        conn.send(("error", str(exc)))
    except Exception as exc:  # noqa: BLE001 - reported to the parent as one line
        last = traceback.extract_tb(exc.__traceback__)[-1:]
        where = f" (at {last[0].filename.rsplit('/', 1)[-1]}:{last[0].lineno})" if last else ""
        conn.send(("error", f"training failed: {type(exc).__name__}: {exc}{where}"))
    finally:
        conn.close()
