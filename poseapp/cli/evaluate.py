"""`poseapp evaluate`: a model on labelled frames or a dataset, reported as Weka does."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's commands to the parser (cheap: no heavy imports here)."""
    p = sub.add_parser(
        "evaluate", help="test a model on labelled frames (Weka-style report)",
        description="Classify labelled frames or an ARFF/CSV dataset with a model and print "
                    "Weka's report: accuracy, kappa, errors, per-class rates, confusion matrix. "
                    "Frame files (.jsonl[.gz], .parquet, .npz) are read in chunks, in "
                    "bounded memory; ARFF/CSV datasets and session folders are read whole.")
    p.add_argument("--model", required=True, metavar="MODEL")
    p.add_argument("inputs", nargs="+", metavar="FRAMES_OR_ARFF")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.set_defaults(func=run)


CHUNK_FRAMES = 10_000  # frames scored at a time when streaming (50k: ~3.5 KB a frame more peak)


def run(args: argparse.Namespace) -> int:
    import json

    from poseapp.cli import CliError
    from poseapp.cli._common import load_model
    model = load_model(args.model)
    counts = model.training_summary.get("frames_per_label") or {}
    train_counts = [counts.get(c, 0) for c in model.classes_] if counts else None
    if all(_streamable(p) for p in args.inputs):
        report, novelty = evaluate_stream(model, args.inputs, train_counts)
    else:
        report, novelty = _evaluate_loaded(model, args.inputs, train_counts)
    if report.total == 0 and not report.left_out:
        raise CliError("no labelled, tracked frames in the input: nothing to evaluate")
    if args.json:
        print(json.dumps({**report.to_dict(), **novelty}, indent=2))
    else:
        from poseapp.text import safe

        print(safe(report.to_text(), keep_newlines=True))
        share, untaught = novelty["rejected"], novelty["untaught"]
        line = ("Called untaught (none of the taught poses): "
                f"{'-' if share is None else f'{100 * share:.1f} %'} of the taught frames")
        if untaught["frames"]:
            line += (f", {100 * untaught['rejected']:.1f} % of the {untaught['frames']} frames "
                     "of labels the model was not taught")
        print(line)
    return 0


def _streamable(raw: str) -> bool:
    """Frame files (JSON Lines, Parquet, .npz) stream; ARFF/CSV datasets and session folders
    (fused with their events) are read whole."""
    from pathlib import Path

    path = Path(raw)
    name = path.name.lower()
    return path.is_file() and name.endswith((".jsonl", ".jsonl.gz", ".json", ".json.gz",
                                              ".parquet", ".npz"))


def _evaluate_loaded(model, inputs: list[str], train_counts):
    """The report of data read whole (ARFF/CSV datasets, session folders)."""
    from poseapp.learning.evaluation import evaluate
    from poseapp.session.training_data import load_training_data

    data = load_training_data(inputs)
    x, labels = data.features(model.feature_set)
    if len(labels) == 0:
        from poseapp.cli import CliError

        raise CliError("no labelled, tracked frames in the input: nothing to evaluate")
    proba = model.predict_proba_features(x)
    report = evaluate(labels, proba, list(model.classes_), train_counts=train_counts)
    return report, untaught_report(model, x, labels)


def _chunks(paths: list[str], size: int):
    """The labelled, tracked frames of the files as FrameBatches of about ``size`` frames."""
    import numpy as np

    from poseapp.errors import InputError
    from poseapp.formats.jsonl import FrameFileError
    from poseapp.skeleton import FrameBatch
    from poseapp.sources.files import FileSource

    pending, held = [], 0
    for raw in paths:
        try:
            source = FileSource(raw)
            for batch in source.batches():
                use = np.array([lab is not None for lab in batch.labels], dtype=bool)
                use &= batch.tracked
                if use.any():
                    pending.append(batch.select(use))
                    held += int(use.sum())
                if held >= size:
                    yield FrameBatch.concat(pending)
                    pending, held = [], 0
        except FrameFileError as exc:
            raise InputError(str(exc)) from None
        except OSError as exc:
            raise InputError(f"{raw}: cannot read it ({exc.strerror or exc})") from None
    if pending:
        yield FrameBatch.concat(pending)


def evaluate_stream(model, paths: list[str], train_counts=None, chunk: int = CHUNK_FRAMES):
    """(report, untaught figures) of frame files read ``chunk`` frames at a time: the same
    figures as reading them whole, in memory of one chunk plus 18 bytes a frame."""
    import numpy as np

    from poseapp.learning.evaluation import StreamingEvaluation
    from poseapp.learning.features import compute_features

    scores = StreamingEvaluation(list(model.classes_), train_counts=train_counts)
    classes = list(model.classes_)
    taught_n = taught_rejected = other_n = other_rejected = 0
    for batch in _chunks(paths, chunk):
        x = compute_features(model.feature_set, batch)
        labels = batch.labels
        scores.add(labels, model.predict_proba_features(x))
        taught = np.isin(np.asarray(labels, dtype=object).astype(str), classes)
        rejected = model.untaught(x)
        taught_n += int(taught.sum())
        taught_rejected += int(rejected[taught].sum())
        other_n += int((~taught).sum())
        other_rejected += int(rejected[~taught].sum())
    novelty = {"rejected": taught_rejected / taught_n if taught_n else None,
               "untaught": {"frames": other_n,
                            "rejected": other_rejected / other_n if other_n else None}}
    return scores.report(), novelty


def untaught_report(model, x, labels) -> dict:
    """Share of taught frames called untaught, and the count and share for frames whose
    true label is not one of the model's classes."""
    import numpy as np

    taught = np.isin(np.asarray(labels, dtype=object).astype(str), list(model.classes_))
    rejected = model.untaught(x)
    return {"rejected": float(rejected[taught].mean()) if taught.any() else None,
            "untaught": {"frames": int((~taught).sum()),
                         "rejected": float(rejected[~taught].mean()) if (~taught).any()
                         else None}}
