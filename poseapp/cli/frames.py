"""`poseapp frames info|export-csv|convert` and `poseapp convert cad60`: frame files and sources."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from poseapp.cli import convert_media, convert_utkinect

#: How many skipped lines `frames info` lists by default.
SHOW_SKIPPED = 5


def register(sub: argparse._SubParsersAction) -> None:
    """Add `frames` and `convert` (cheap: no heavy imports here)."""
    frames = sub.add_parser(
        "frames",
        help="inspect, export and convert skeleton frame files",
        description="Inspect skeleton frame files (.jsonl, .jsonl.gz, .parquet, .npz, .csv) or a "
        "live source, export them as CSV, convert them to a columnar archive.",
    )
    frames_sub = frames.add_subparsers(dest="frames_command", metavar="COMMAND", required=True)

    info = frames_sub.add_parser(
        "info",
        help="frames, users, duration, rate, labels and skipped lines of a file or source",
        description="Summarise a frame file or source: frames, users, duration, frame rate, label "
        "counts and the lines that were skipped as malformed (with line numbers and reasons). "
        "A live source (-, udp://, osc://, camera:N) is summarised when it ends or on Ctrl+C.",
    )
    info.add_argument(
        "file", metavar="SOURCE",
        help="a .jsonl, .jsonl.gz, .parquet, .npz or .csv file, or a live source (see --frames)",
    )
    info.add_argument("--json", action="store_true", help="print the summary as JSON")
    info.add_argument(
        "--show-skipped", type=int, default=SHOW_SKIPPED, metavar="N",
        help=f"list the first N skipped lines (default {SHOW_SKIPPED})",
    )
    info.set_defaults(func=_info)

    export = frames_sub.add_parser(
        "export-csv",
        help="write a frame file as CSV (Weka-style column names)",
        description="Write frames as CSV: t, user, <joint>_pos_x ... <joint>_conf per joint, label.",
    )
    export.add_argument("file", help="a .jsonl, .jsonl.gz, .parquet or .npz frame file")
    export.add_argument("-o", "--output", type=Path, required=True, help="the CSV file to write")
    export.add_argument("--force", action="store_true", help="overwrite OUTPUT if it exists")
    export.set_defaults(func=_export_csv)

    conv = frames_sub.add_parser(
        "convert",
        help="rewrite frames as Parquet, .npz or JSON Lines (by the output's name)",
        description="Convert a frame file to a columnar archive for fast reading (.parquet: "
        "needs pyarrow, pip install 'poseapp[parquet]'; .npz: always available) or back to "
        "JSON Lines (.jsonl, .jsonl.gz). Every command that reads frames reads all of them.",
    )
    conv.add_argument("file", metavar="IN", help="a .jsonl, .jsonl.gz, .parquet or .npz file")
    conv.add_argument(
        "-o", "--output", type=Path, required=True,
        help="the file to write: .parquet, .npz, .jsonl or .jsonl.gz",
    )
    conv.add_argument("--force", action="store_true", help="overwrite OUTPUT if it exists")
    conv.set_defaults(func=_convert)

    convert = sub.add_parser(
        "convert",
        help="import skeleton recordings from other formats",
        description="Convert skeleton recordings from other formats into poseapp frame files.",
    )
    convert_sub = convert.add_subparsers(dest="convert_format", metavar="FORMAT", required=True)
    cad60 = convert_sub.add_parser(
        "cad60",
        help="CAD-60 / OpenNI-NITE skeleton text files -> .jsonl(.gz)",
        description="Convert CAD-60 skeleton files (one frame per line, 171 values) into one "
        "poseapp frame file. Several inputs are joined in time, GAP seconds apart.",
    )
    cad60.add_argument("inputs", nargs="+", type=Path, metavar="IN", help="CAD-60 .txt files")
    cad60.add_argument(
        "-o", "--output", type=Path, required=True, help="output .jsonl or .jsonl.gz file"
    )
    cad60.add_argument(
        "--label", action="append", default=[], metavar="LABEL",
        help="label for the frames: give it once for all inputs or once per input, in order",
    )
    cad60.add_argument(
        "--gap", type=float, default=1.0, help="seconds between consecutive inputs (default 1)"
    )
    cad60.add_argument("--rate", type=float, default=30.0, help="frames per second (default 30)")
    cad60.add_argument(
        "--sides", choices=("mirror-x", "swap", "raw"), default="mirror-x",
        help="how to bring NITE's left/right into poseapp's frame (default mirror-x: negate x, "
        "keep names; swap: keep x, exchange left/right names; raw: as in the file)",
    )
    cad60.add_argument("--force", action="store_true", help="overwrite OUTPUT if it exists")
    cad60.set_defaults(func=_convert_cad60)
    convert_media.register(convert_sub)
    convert_utkinect.register(convert_sub)


def _cli_error(message: str) -> Exception:
    from poseapp.cli import CliError

    return CliError(message)


def _safe(text: str) -> str:
    """Terminal-safe text from user data (control sequences escaped, newlines kept)."""
    from poseapp.text import safe

    return safe(text, keep_newlines=True)


def _listening(message: str) -> None:
    print(f"poseapp: {message}", file=sys.stderr, flush=True)


def _info(args: argparse.Namespace) -> int:
    from poseapp.sources.summary import summarise

    summary = summarise(args.file, notice=_listening)
    if args.json:
        from poseapp.text import safe_json

        print(safe_json(json.dumps(summary, indent=2, ensure_ascii=False)))
        return 0
    out = []
    out.append(f"file:      {summary['path']} ({summary['kind']})")
    out.append(
        f"frames:    {summary['frames']} (tracked {summary['tracked']}, lost {summary['lost']})"
    )
    users = summary["users"]
    out.append(f"users:     {len(users)}")
    for user, info in users.items():
        out.append(
            f"  user {user}: {info['frames']} frames, {info['start']:.3f}-{info['end']:.3f} s"
        )
    out.append(f"duration:  {summary['duration']:.3f} s")
    rate = summary["rate"]
    out.append(f"rate:      {rate:.2f} frames/s" if rate else "rate:      -")
    out.append(f"labels:    {len(summary['labels'])} ({summary['unlabelled']} frames unlabelled)")
    width = max((len(label) for label in summary["labels"]), default=0)
    for label, count in summary["labels"].items():
        out.append(f"  {label:<{width}}  {count}")
    out.append(f"orient:    {summary['orientations']}")
    count = summary["skipped"]
    out.append(f"skipped:   {count} line{'' if count == 1 else 's'}")
    shown = summary["skipped_lines"][: max(args.show_skipped, 0)]
    for line, reason in shown:
        out.append(f"  line {line}: {reason}")
    if summary["skipped"] > len(shown):
        out.append(f"  ... and {summary['skipped'] - len(shown)} more (--show-skipped N, --json)")
    if "source" in summary:
        counts = summary["source"]
        out.append(
            f"source:    {counts['received']} received, {counts['malformed']} malformed, "
            f"{counts['oversized']} oversized, {counts['dropped']} dropped"
        )
    print(_safe("\n".join(out)))
    return 0


def _export_csv(args: argparse.Namespace) -> int:
    from poseapp.cli._convert import warn_skipped
    from poseapp.cli._output import atomic_output, check_output
    from poseapp.formats.csv import write_csv
    from poseapp.sources.files import FileSource

    check_output(args.output, args.force)
    reader = FileSource(args.file)
    with atomic_output(args.output) as tmp:
        rows = write_csv(tmp, reader.batches())
    print(f"wrote {rows} frames to {args.output}")
    warn_skipped(args.file, reader.skipped)
    return 0


def _convert(args: argparse.Namespace) -> int:
    """Rewrite a frame file as Parquet / .npz / JSON Lines, through a temporary file."""
    from poseapp.cli._convert import first_skipped, warn_skipped
    from poseapp.cli._output import atomic_output, check_output
    from poseapp.formats.columnar import write_archive
    from poseapp.formats.jsonl import FrameWriter
    from poseapp.sources.files import FileSource

    name = args.output.name.lower()
    columnar = name.endswith((".parquet", ".npz"))
    if not columnar and not name.endswith((".jsonl", ".jsonl.gz")):
        raise _cli_error(f"output must end in .parquet, .npz, .jsonl or .jsonl.gz: {args.output}")
    check_output(args.output, args.force)
    if name.endswith(".parquet"):
        from poseapp.formats.columnar import _pyarrow

        _pyarrow()  # a one-line error before reading anything when pyarrow is missing
    source = FileSource(args.file)
    meta = {k: v for k, v in source.header.items() if k not in ("format", "version")}
    # the writers choose the format by the name's ending: keep it on the temporary file
    suffix = "".join(args.output.suffixes[-2:]) if name.endswith(".gz") else args.output.suffix
    with atomic_output(args.output, args.output.with_name(args.output.name + ".part" + suffix)
                       ) as tmp:
        if columnar:
            rows = write_archive(tmp, source.batches(), meta=meta)
        else:
            with FrameWriter(tmp, meta=meta) as writer:
                for batch in source.batches():
                    writer.write_batch(batch)
                rows = writer.count
        if rows == 0:
            raise _cli_error(f"no valid frames in {args.file}: nothing written"
                             + first_skipped(source.skipped))
    size = args.output.stat().st_size
    print(f"wrote {rows} frames to {args.output} ({size / 1e6:.1f} MB)")
    warn_skipped(args.file, source.skipped)
    return 0


def _convert_cad60(args: argparse.Namespace) -> int:
    from poseapp.cli._convert import convert_text_files
    from poseapp.formats.cad60 import read_cad60

    meta = {
        "source": "CAD-60 (OpenNI/NITE)",
        "sides": args.sides,
        "inputs": [p.name for p in args.inputs],
    }
    return convert_text_files(args, read_cad60, meta)
