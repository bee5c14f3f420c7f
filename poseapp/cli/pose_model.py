"""`poseapp model show`: what a model learnt, as J48 prints a tree, and as Graphviz dot."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's commands to the parser (cheap: no heavy imports here)."""
    p = sub.add_parser("model", help="inspect a trained model")
    msub = p.add_subparsers(dest="model_command", metavar="SUBCOMMAND", required=True)
    s = msub.add_parser("show", help="print the decision tree and the training summary",
                        description="Print the tree (as Weka's J48 does), the classes, the "
                                    "feature set and the training summary.")
    s.add_argument("model", metavar="MODEL")
    s.add_argument("--dot", metavar="OUT.dot", help="also write the tree as Graphviz dot")
    s.add_argument("--json", action="store_true", help="print the training summary as JSON")
    s.add_argument("--force", action="store_true", help="overwrite the --dot file if it exists")
    s.set_defaults(func=run_show)


def run_show(args: argparse.Namespace) -> int:
    import json

    from poseapp.cli._common import load_model
    from poseapp.cli._output import atomic_output, check_output

    if args.dot:
        check_output(args.dot, args.force)
    model = load_model(args.model)
    summary = model.training_summary
    if args.json:
        print(json.dumps({"feature_set": model.feature_set, "classes": list(model.classes_),
                          "language": model.language, "training": summary}, indent=2))
    else:
        from poseapp.cli.train import format_summary
        from poseapp.text import safe

        print(safe(f"Model {args.model}: {len(model.classes_)} poses, feature set "
                   f"{model.feature_set!r}, language {model.language!r}"))
        if summary.get("frames_per_label") and summary.get("tree"):
            print(safe(format_summary(summary), keep_newlines=True))
        print()
        print(safe(model.describe(), keep_newlines=True))
    if args.dot:
        with atomic_output(args.dot) as tmp:
            tmp.write_text(model.to_dot(), encoding="utf-8")
        print(f"Tree written to {args.dot} (render: dot -Tpng {args.dot} -o tree.png)")
    return 0
