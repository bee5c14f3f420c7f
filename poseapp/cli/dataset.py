"""`poseapp dataset export`: labelled frames -> a Weka ARFF or CSV table of features."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's commands to the parser (cheap: no heavy imports here)."""
    p = sub.add_parser("dataset", help="export labelled frames as a Weka ARFF or CSV dataset")
    dsub = p.add_subparsers(dest="dataset_command", metavar="SUBCOMMAND", required=True)
    e = dsub.add_parser(
        "export", help="write the labelled frames' features with the class as ARFF or CSV",
        description="Write the labelled, tracked frames as a table: one row per frame, the "
                    "feature columns, and the label as the class (last column). Unlabelled "
                    "and lost frames are left out. Opens directly in Weka.")
    e.add_argument("inputs", nargs="+", metavar="FRAMES")
    e.add_argument("-o", "--output", required=True, metavar="OUT.arff|OUT.csv")
    e.add_argument("--features", choices=("all", "orientation", "body"), default="all",
                   help="feature columns (default: all, the thesis's 120 attributes)")
    e.add_argument("--relation", default=None, help="ARFF @relation name")
    e.add_argument("--force", action="store_true", help="overwrite the output if it exists")
    e.set_defaults(func=run_export)


def run_export(args: argparse.Namespace) -> int:
    from poseapp import __version__
    from poseapp.cli import CliError
    from poseapp.learning.arff import write_arff, write_csv
    from poseapp.learning.features import feature_names
    from poseapp.session.training_data import load_training_data

    out = args.output
    lower = out.lower()
    if not lower.endswith((".arff", ".csv")):
        raise CliError(f"{out}: the output must end in .arff or .csv")
    from poseapp.cli._output import check_output

    check_output(out, args.force)
    data = load_training_data(args.inputs)
    x, labels = data.features(args.features)
    if len(labels) == 0:
        raise CliError("no labelled, tracked frames in the input: nothing to export")
    names = feature_names(args.features)
    try:
        if lower.endswith(".arff"):
            relation = args.relation or f"poseapp_{args.features}"
            write_arff(out, relation, names, x, labels,
                       comments=[f"poseapp {__version__} dataset, feature set {args.features!r}",
                                 "sources: " + " ".join(args.inputs)])
        else:
            write_csv(out, names, x, labels)
    except OSError as exc:
        raise CliError(f"{out}: cannot write it ({exc.strerror or exc})") from None
    counts: dict[str, int] = {}
    for lab in labels:
        counts[lab] = counts.get(lab, 0) + 1
    per = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
    print(f"Wrote {len(labels)} frames x {len(names)} features ({args.features}) to {out}: {per}")
    return 0
