"""`poseapp train`: labelled frames or an ARFF/CSV dataset -> a model file.

``load_training_data(paths)`` (:mod:`poseapp.session.training_data`, imported when it runs) is
the one place that turns command line inputs into labelled data; `dataset export` and
`evaluate` use it too.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

FEATURE_CHOICES = ("body", "all", "orientation", "auto")


def format_summary(summary: dict[str, Any]) -> str:
    """The training summary in a few readable lines."""
    lines = [f"Trained on {summary['frames']} frames with the {summary['feature_set']!r} "
             f"features."]
    for label, count in summary["frames_per_label"].items():
        lines.append(f"  {label:<26} {count:7d} frames")
    tree = summary["tree"]
    lines.append(f"Tree: {tree['leaves']} leaves, {tree['nodes']} nodes, depth {tree['depth']} "
                 f"(pruning alpha {summary['ccp_alpha']:.3g})")
    cv = summary.get("cross_validation")
    if cv:
        lines.append(f"Cross-validated accuracy: {100 * cv['accuracy']:.1f} % "
                     f"(+/- {100 * cv['accuracy_se']:.1f}, {cv['folds']} folds {cv['grouping']})")
        if cv.get("estimates"):
            lines.append(f"  (it estimates the accuracy on {cv['estimates']})")
    if len(summary.get("feature_set_cv_accuracy", {})) > 1:
        parts = ", ".join(f"{k} {100 * v:.1f} %" for k, v in
                          summary["feature_set_cv_accuracy"].items() if v is not None)
        lines.append(f"Feature sets compared: {parts}")
    for warning in summary.get("warnings", []):
        lines.append(f"Warning: {warning['message']}")
    return "\n".join(lines)


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's commands to the parser (cheap: no heavy imports here)."""
    p = sub.add_parser(
        "train", help="train a pose model from labelled frames or a dataset",
        description="Train a decision tree on labelled frames (.jsonl), ARFF/CSV datasets or "
                    "session folders, print what was learnt, and save the model.")
    p.add_argument("inputs", nargs="+", metavar="FRAMES_OR_ARFF_OR_SESSION_DIR")
    p.add_argument("--features", choices=FEATURE_CHOICES, default="body",
                   help="feature set (default: body; auto picks by cross-validation)")
    p.add_argument("--split", choices=("auto", "j48"), default="auto",
                   help="how the tree picks its splits: auto (ours: a wide margin for body, "
                        "the best information gain for all/orientation) or j48 (Weka J48's gain "
                        "ratio choice; see BENCHMARKS.md for when each is better)")
    p.add_argument("--language", default="es", help="grammar language stored in the model")
    p.add_argument("-o", "--output", required=True, metavar="MODEL",
                   help="model file to write (.json or .json.gz)")
    p.add_argument("--show-tree", action="store_true", help="print the tree too")
    p.add_argument("--force", action="store_true", help="overwrite the output if it exists")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from poseapp.cli import CliError
    from poseapp.cli._output import check_output
    from poseapp.learning.tree import PoseModel
    from poseapp.text import safe

    check_output(args.output, args.force)  # before any training
    from poseapp.session.training_data import load_training_data

    _keep_freed_memory()
    data = load_training_data(args.inputs)
    for note in data.notes:
        print(safe(note), file=sys.stderr)
    model = PoseModel(feature_set=args.features, language=args.language, split=args.split)
    try:
        if data.table_set is not None:
            if args.features not in (data.table_set, "auto"):
                raise CliError(f"the dataset holds the {data.table_set!r} features only; "
                               f"use --features {data.table_set}")
            model.fit_features(data.table_x, data.table_labels, data.table_set)
        else:
            model.fit(data.batch)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    try:
        model.save(args.output)
    except OSError as exc:
        raise CliError(f"{args.output}: cannot write the model ({exc.strerror or exc})") from None
    print(safe(format_summary(model.training_summary), keep_newlines=True))
    if args.show_tree:
        print()
        print(safe(model.describe(), keep_newlines=True))
    print(f"Model saved to {args.output}")
    return 0


def _keep_freed_memory() -> None:
    """Ask glibc's malloc to keep freed memory instead of returning it to the system: growing
    a tree allocates and frees the same few-megabyte temporaries at every node, and handing
    them back made 2.1 of 10.5 CPU seconds of system time (page faults) on 100k frames
    x 120 features; kept, 0.6 s. A short-lived process; nothing happens without glibc."""
    import ctypes

    try:
        libc = ctypes.CDLL("libc.so.6")
        libc.mallopt(-3, 1 << 30)  # M_MMAP_THRESHOLD: blocks below 1 GiB come from the heap
        libc.mallopt(-1, (1 << 31) - 1)  # M_TRIM_THRESHOLD: do not trim the heap's top
    except (OSError, AttributeError):
        pass
