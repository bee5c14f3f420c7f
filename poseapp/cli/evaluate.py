"""`poseapp evaluate`: a model on labelled frames or a dataset, reported as Weka does."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's commands to the parser (cheap: no heavy imports here)."""
    p = sub.add_parser(
        "evaluate", help="test a model on labelled frames (Weka-style report)",
        description="Classify labelled frames or an ARFF/CSV dataset with a model and print "
                    "Weka's report: accuracy, kappa, errors, per-class rates, confusion matrix.")
    p.add_argument("--model", required=True, metavar="MODEL")
    p.add_argument("inputs", nargs="+", metavar="FRAMES_OR_ARFF")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import json

    from poseapp.cli import CliError
    from poseapp.cli._common import load_model
    from poseapp.learning.evaluation import evaluate
    from poseapp.session.training_data import load_training_data
    model = load_model(args.model)
    data = load_training_data(args.inputs)
    x, labels = data.features(model.feature_set)
    if len(labels) == 0:
        raise CliError("no labelled, tracked frames in the input: nothing to evaluate")
    proba = model.predict_proba_features(x)
    counts = model.training_summary.get("frames_per_label") or {}
    train_counts = [counts.get(c, 0) for c in model.classes_] if counts else None
    report = evaluate(labels, proba, list(model.classes_), train_counts=train_counts)
    novelty = untaught_report(model, x, labels)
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
