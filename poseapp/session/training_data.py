"""Labelled training data from what a user hands over: frame files, ARFF/CSV datasets and
session folders (``poseapp train``, ``dataset export`` and ``evaluate`` all read through it).

Session folders (also of a killed session) are fused by the session's own timing rules
(:func:`poseapp.session.store.read_session`), so training agrees with what the session
showed. Every unreadable input is an ``InputError`` with one clear line.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from poseapp.defaults import FRAME_RATE
from poseapp.errors import InputError


@dataclass
class TrainingData:
    """Labelled data from files: frames (``batch``) or a precomputed feature table.

    A table (``table_set``, ``table_x``, ``table_labels``) only comes from an ARFF/CSV
    whose columns are another feature set than ``all``; ``all`` tables are turned back
    into frames, since they hold the whole skeleton.
    """

    batch: Any = None  # FrameBatch
    table_set: str | None = None
    table_x: Any = None
    table_labels: Any = None
    notes: list[str] = field(default_factory=list)

    def features(self, feature_set: str) -> tuple[Any, Any]:
        """(x, labels) of the labelled, tracked frames in ``feature_set``."""
        import numpy as np

        from poseapp.learning.features import compute_features

        if self.table_set is not None:
            if feature_set != self.table_set:
                raise InputError(f"the dataset holds the {self.table_set!r} features only; "
                               f"use --features {self.table_set}")
            return self.table_x, self.table_labels
        batch = self.batch
        use = np.array([lab is not None for lab in batch.labels], dtype=bool) & batch.tracked
        sub = batch.select(use)
        return compute_features(feature_set, sub), sub.labels


def load_training_data(paths: list[str]) -> TrainingData:
    """Frame files (.jsonl[.gz], .parquet, .npz), ARFF/CSV datasets and session folders -> labelled data.

    Session folders (frames.jsonl + events.jsonl, also of a killed session): the logged
    commands are fused with the frames by the trainer's rules (``session.store.load_session``).
    Raises InputError with one clear line for anything unreadable.
    """
    import numpy as np

    from poseapp.skeleton import FrameBatch

    batches, tables, notes = [], [], []
    for raw in paths:
        path = Path(raw)
        if path.is_dir():
            from poseapp.session.store import SessionFolderError, load_session

            try:
                batch, skipped = load_session(path)
            except SessionFolderError as exc:
                raise InputError(str(exc)) from None
            if skipped:
                notes.append(f"{path}: skipped {len(skipped)} bad frame lines")
            notes.append(f"{path}: {len(batch)} frames labelled from the session's commands")
            batches.append(batch)
            continue
        if not path.exists():
            raise InputError(f"{path}: no such file")
        suffixes = "".join(path.suffixes[-2:]).lower()
        if path.suffix.lower() == ".arff" or path.suffix.lower() == ".csv":
            kind, value = _read_table(path)
            if kind == "frames":
                batches.append(value)
            else:
                tables.append(value)
        elif suffixes.endswith((".jsonl", ".jsonl.gz", ".json", ".json.gz")):
            from poseapp.formats.jsonl import FrameFileError, read_batch

            try:
                batch, skipped = read_batch(path)
            except FrameFileError as exc:
                raise InputError(str(exc)) from None
            except OSError as exc:
                raise InputError(f"{path}: cannot read it ({exc.strerror or exc})") from None
            if skipped:
                first = ", ".join(f"line {n}: {why}" for n, why in skipped[:3])
                notes.append(f"{path}: skipped {len(skipped)} bad lines ({first})")
            batches.append(batch)
        elif path.suffix.lower() in (".parquet", ".npz"):
            from poseapp.formats.columnar import open_archive
            from poseapp.formats.jsonl import FrameFileError

            try:
                batches.append(open_archive(path).read_all())
            except FrameFileError as exc:
                raise InputError(str(exc)) from None
            except OSError as exc:
                raise InputError(f"{path}: cannot read it ({exc.strerror or exc})") from None
        else:
            raise InputError(f"{path}: unknown kind of file (expected .jsonl, .jsonl.gz, "
                           ".parquet, .npz, .arff, .csv or a session folder)")
    data = TrainingData(notes=notes)
    if tables:
        sets = {t[0] for t in tables}
        if len(sets) > 1 or batches:
            raise InputError("cannot mix datasets of different feature sets: "
                           + ", ".join(sorted(sets | ({"frames"} if batches else set()))))
        data.table_set = tables[0][0]
        data.table_x = np.concatenate([t[1] for t in tables])
        data.table_labels = np.concatenate([t[2] for t in tables])
    else:
        data.batch = FrameBatch.concat(batches)
    return data


def _read_table(path: Path) -> tuple[str, Any]:
    """An ARFF/CSV dataset: ("frames", FrameBatch) or ("table", (set, x, labels))."""
    import numpy as np

    from poseapp.learning.arff import ArffError, read_arff, read_csv_table
    from poseapp.learning.features import FEATURE_SETS, feature_names
    from poseapp.skeleton import N_JOINTS, FrameBatch

    try:
        data = read_arff(path) if path.suffix.lower() == ".arff" else read_csv_table(path)
    except ArffError as exc:
        raise InputError(str(exc)) from None
    names = data.names
    frame_cols = ["t", "user"]
    if names[:2] == frame_cols and names[-1] == "label":  # poseapp frames CSV
        from poseapp.formats.csv import read_csv

        try:
            return "frames", read_csv(path)
        except Exception as exc:  # noqa: BLE001 - any reader error becomes one line
            raise InputError(f"{path}: {exc}") from None
    class_index = len(names) - 1
    for i, a in enumerate(data.attributes):
        if a.name.lower() in ("class", "label", "pose"):
            class_index = i
    from poseapp.text import check_label

    where = f"{path}: class value"
    checked: dict[Any, str] = {}  # each distinct value checked once (0.8 s on 100k rows)
    labels = np.array([None if v is None else checked[v] if v in checked
                       else checked.setdefault(v, check_label(str(v), where))
                       for v in data.columns[class_index]], dtype=object)
    columns = [n for i, n in enumerate(names) if i != class_index]
    for name in FEATURE_SETS:
        if columns == feature_names(name):
            x = data.numeric_matrix(columns)
            if name == "all":
                values = x.reshape(len(x), N_JOINTS, 8)
                n = len(x)
                batch = FrameBatch(
                    t=np.arange(n) / FRAME_RATE, user=np.ones(n, dtype=np.int64),
                    pos=np.nan_to_num(values[:, :, 0:3]),
                    orient=np.nan_to_num(values[:, :, 3:7]),
                    conf=np.nan_to_num(values[:, :, 7]), labels=labels)
                return "frames", batch
            keep = np.array([lab is not None for lab in labels], dtype=bool)
            return "table", (name, x[keep].astype(np.float32), labels[keep])
    raise InputError(f"{path}: its attributes are not a poseapp feature set (all, orientation, "
                   f"body): found {len(columns)} attributes starting {', '.join(columns[:3])}")
