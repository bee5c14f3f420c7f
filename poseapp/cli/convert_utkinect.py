"""`poseapp convert utkinect`: UTKinect-Action3D skeleton files -> a poseapp frame file."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(convert_sub: argparse._SubParsersAction) -> None:
    """Add the `utkinect` converter (cheap: no heavy imports here)."""
    p = convert_sub.add_parser(
        "utkinect",
        help="UTKinect-Action3D skeleton text files (Kinect SDK, 20 joints) -> .jsonl(.gz)",
        description="Convert UTKinect-Action3D skeleton files (x y z per line, 20 lines a "
        "frame, Kinect SDK v1 joints, positions only) into one poseapp frame file (15 joints, "
        "no orientations). Several inputs are joined in time, GAP seconds apart.",
    )
    p.add_argument("inputs", nargs="+", type=Path, metavar="IN", help="UTKinect .txt files")
    p.add_argument("-o", "--output", type=Path, required=True,
                   help="output .jsonl or .jsonl.gz file")
    p.add_argument("--label", action="append", default=[], metavar="LABEL",
                   help="label for the frames: give it once for all inputs or once per input")
    p.add_argument("--gap", type=float, default=1.0,
                   help="seconds between consecutive inputs (default 1)")
    p.add_argument("--rate", type=float, default=30.0,
                   help="nominal frames per second (the dataset's spacing is unknown; default 30)")
    p.add_argument("--sides", choices=("mirror-x", "swap", "raw"), default="mirror-x",
                   help="default mirror-x: negate x (the SDK's x points to the sensor's left), "
                   "keep names; swap: keep x, exchange left/right names; raw: as in the file")
    p.add_argument("--force", action="store_true", help="overwrite OUTPUT if it exists")
    p.set_defaults(func=_convert)


def _convert(args: argparse.Namespace) -> int:
    from poseapp.cli._convert import convert_text_files
    from poseapp.formats.utkinect import SENSOR, read_utkinect

    meta = {"source": "UTKinect-Action3D (Kinect SDK v1)", "sensor": dict(SENSOR),
            "sides": args.sides, "inputs": [p.name for p in args.inputs]}
    return convert_text_files(args, read_utkinect, meta)
