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
    from poseapp.cli.train import load_training_data
    from poseapp.learning.evaluation import evaluate
    model = load_model(args.model)
    data = load_training_data(args.inputs)
    x, labels = data.features(model.feature_set)
    if len(labels) == 0:
        raise CliError("no labelled, tracked frames in the input: nothing to evaluate")
    proba = model.predict_proba_features(x)
    counts = model.training_summary.get("frames_per_label") or {}
    train_counts = [counts.get(c, 0) for c in model.classes_] if counts else None
    report = evaluate(labels, proba, list(model.classes_), train_counts=train_counts)
    if args.json:
        print(json.dumps(report.to_dict(), indent=2))
    else:
        from poseapp.text import safe

        print(safe(report.to_text(), keep_newlines=True))
    return 0
