"""`poseapp frames info|export-csv|convert` and `poseapp convert cad60`: frame files and sources."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

from poseapp.cli import convert_media, convert_utkinect

#: Oriented frames `frames info` checks the orientation convention on.
CONVENTION_SAMPLE = 600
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


def _first_skipped(skipped: list[tuple[int, str]]) -> str:
    if not skipped:
        return ""
    line, reason = skipped[0]
    return f" ({len(skipped)} lines skipped; first: line {line}: {reason})"


def discard(path: Path) -> None:
    from poseapp.cli._output import discard as _discard

    _discard(path)


def _is_csv(path: Path) -> bool:
    name = path.name.lower()
    return name.endswith(".csv") or name.endswith(".csv.gz")


def _check_output(path: Path, force: bool) -> None:
    from poseapp.cli._output import check_output

    check_output(path, force)


def summarise(path: Path | str) -> dict[str, Any]:
    """Streamed statistics of a frame file or source (never holds all frames in memory)."""
    import numpy as np

    from poseapp.formats.jsonl import FrameFileError

    skipped: list[tuple[int, str]] = []
    users: dict[int, list[np.ndarray]] = {}
    labels: dict[str, int] = {}
    unlabelled = 0
    frames = tracked = 0
    header: dict[str, Any] = {}
    sample: list[Any] = []  # the first oriented frames, for the orientation-convention check

    def add(batch: Any) -> None:
        nonlocal frames, tracked, unlabelled
        have = sum(map(len, sample))
        if have < CONVENTION_SAMPLE:  # at most CONVENTION_SAMPLE frames (batches can be 65k)
            oriented = np.flatnonzero(batch.tracked & batch.has_orient)
            sample.append(batch.select(oriented[: CONVENTION_SAMPLE - have]))
        frames += len(batch)
        tracked += int(batch.tracked.sum())
        for user in np.unique(batch.user):
            users.setdefault(int(user), []).append(batch.t[batch.user == user])
        named = batch.labels[np.not_equal(batch.labels, None)]
        unlabelled += len(batch) - len(named)
        for label, count in zip(*np.unique(named.astype(str), return_counts=True), strict=True):
            labels[str(label)] = labels.get(str(label), 0) + int(count)

    from poseapp.skeleton import FrameBatch
    from poseapp.sources import open_source, source_stats

    stats: dict[str, int] | None = None
    if _is_csv(Path(path)):
        from poseapp.formats.csv import read_csv

        try:
            add(read_csv(path))
        except FrameFileError as exc:
            raise _cli_error(str(exc)) from None
        kind = "csv"
    else:
        source = open_source(str(path))
        header = source.header
        kind = getattr(source, "format", None) or source.kind
        try:
            if hasattr(source, "batches"):
                for batch in source.batches():
                    add(batch)
            else:  # a live source: summarised in chunks until it ends (or Ctrl+C)
                if source.kind in ("udp", "osc"):
                    print(f"poseapp: listening on {source.description} (Ctrl+C to stop)",
                          file=sys.stderr, flush=True)
                pending: list[Any] = []
                try:
                    for frame in source:
                        pending.append(frame)
                        if len(pending) >= 256:
                            add(FrameBatch.from_frames(pending))
                            pending = []
                except KeyboardInterrupt:
                    pass
                add(FrameBatch.from_frames(pending))
        finally:
            source.close()
        skipped = source.skipped
        if source.live:
            stats = source_stats(source)

    per_user: dict[str, dict[str, Any]] = {}
    starts, ends, rates = [], [], []
    for user, parts in sorted(users.items()):
        t = np.concatenate(parts)
        steps = np.diff(t)
        steps = steps[steps > 0]
        rate = None
        if len(steps):
            # Mean of the regular steps: robust to pauses and to the rounding of t.
            median = np.median(steps)
            regular = steps[(steps > 0.5 * median) & (steps < 1.5 * median)]
            rate = float(1.0 / regular.mean())
        per_user[str(user)] = {
            "frames": len(t), "start": float(t[0]), "end": float(t[-1]), "rate": rate
        }
        starts.append(float(t[0]))
        ends.append(float(t[-1]))
        if rate is not None:
            rates.append(rate)
    summary = {
        "path": str(path),
        "kind": kind,
        "header": header,
        "frames": frames,
        "tracked": tracked,
        "lost": frames - tracked,
        "users": per_user,
        "start": min(starts) if starts else None,
        "end": max(ends) if ends else None,
        "duration": (max(ends) - min(starts)) if starts else 0.0,
        "rate": float(np.median(rates)) if rates else None,
        "labels": dict(sorted(labels.items())),
        "unlabelled": unlabelled,
        "skipped": len(skipped),
        "skipped_lines": [[line, reason] for line, reason in skipped],
    }
    from poseapp.learning.conventions import check_convention

    summary["orientations"] = check_convention(FrameBatch.concat(sample)).message
    if stats is not None:
        summary["source"] = stats
    return summary


def _info(args: argparse.Namespace) -> int:
    summary = summarise(args.file)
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
    from poseapp.cli._output import atomic_output
    from poseapp.formats.csv import write_csv
    from poseapp.sources.files import FileSource

    _check_output(args.output, args.force)
    reader = FileSource(args.file)
    with atomic_output(args.output) as tmp:
        rows = write_csv(tmp, reader.batches())
    print(f"wrote {rows} frames to {args.output}")
    if reader.skipped:
        line, reason = reader.skipped[0]
        print(
            f"poseapp: skipped {len(reader.skipped)} malformed lines of {args.file} "
            f"(first: line {line}: {_safe(reason)})",
            file=sys.stderr,
        )
    return 0


def _convert(args: argparse.Namespace) -> int:
    """Rewrite a frame file as Parquet / .npz / JSON Lines, through a temporary file."""
    from poseapp.formats.columnar import write_archive
    from poseapp.formats.jsonl import FrameWriter
    from poseapp.sources.files import FileSource

    name = args.output.name.lower()
    columnar = name.endswith((".parquet", ".npz"))
    if not columnar and not name.endswith((".jsonl", ".jsonl.gz")):
        raise _cli_error(f"output must end in .parquet, .npz, .jsonl or .jsonl.gz: {args.output}")
    _check_output(args.output, args.force)
    if name.endswith(".parquet"):
        from poseapp.formats.columnar import _pyarrow

        _pyarrow()  # a one-line error before reading anything when pyarrow is missing
    source = FileSource(args.file)
    meta = {k: v for k, v in source.header.items() if k not in ("format", "version")}
    suffix = "".join(args.output.suffixes[-2:]) if name.endswith(".gz") else args.output.suffix
    tmp = args.output.with_name(args.output.name + ".part" + suffix)
    try:
        if columnar:
            rows = write_archive(tmp, source.batches(), meta=meta)
        else:
            with FrameWriter(tmp, meta=meta) as writer:
                for batch in source.batches():
                    writer.write_batch(batch)
                rows = writer.count
        if rows == 0:
            raise _cli_error(f"no valid frames in {args.file}: nothing written"
                             + _first_skipped(source.skipped))
        os.replace(tmp, args.output)
    except OSError as exc:
        discard(tmp)
        raise _cli_error(f"cannot write {args.output}: {exc.strerror or exc}") from None
    except BaseException:
        discard(tmp)
        raise
    size = args.output.stat().st_size
    print(f"wrote {rows} frames to {args.output} ({size / 1e6:.1f} MB)")
    if source.skipped:
        line, reason = source.skipped[0]
        print(
            f"poseapp: skipped {len(source.skipped)} malformed lines of {args.file} "
            f"(first: line {line}: {_safe(reason)})",
            file=sys.stderr,
        )
    return 0


def _convert_cad60(args: argparse.Namespace) -> int:
    from poseapp.formats.cad60 import read_cad60

    meta = {
        "source": "CAD-60 (OpenNI/NITE)",
        "sides": args.sides,
        "inputs": [p.name for p in args.inputs],
    }
    return convert_text_files(args, read_cad60, meta)


def convert_text_files(args: argparse.Namespace, read: Any, meta: dict[str, Any]) -> int:
    """Convert ``args.inputs`` (read one by one with ``read(path, label=, t0=, rate=, sides=,
    skipped=)``) into ``args.output``, joined in time ``args.gap`` seconds apart."""
    from poseapp.formats.jsonl import FrameWriter

    name = args.output.name.lower()
    if not (name.endswith(".jsonl") or name.endswith(".jsonl.gz")):
        raise _cli_error(f"output must end in .jsonl or .jsonl.gz: {args.output}")
    labels: list[str | None]
    if not args.label:
        labels = [None] * len(args.inputs)
    elif len(args.label) == 1:
        labels = list(args.label) * len(args.inputs)
    elif len(args.label) == len(args.inputs):
        labels = list(args.label)
    else:
        raise _cli_error(
            f"{len(args.label)} --label values for {len(args.inputs)} inputs: give one label "
            "for all inputs or one per input"
        )
    if any(label is not None and not label.strip() for label in labels):
        raise _cli_error("--label must not be empty")
    if not args.rate > 0:
        raise _cli_error(f"--rate must be positive, not {args.rate}")
    if args.gap < 0:
        raise _cli_error(f"--gap must not be negative, not {args.gap}")
    for path in args.inputs:
        if not path.is_file():
            raise _cli_error(f"no such input file: {path}")
    _check_output(args.output, args.force)

    suffix = ".gz" if name.endswith(".gz") else ""
    tmp = args.output.with_name(args.output.name + ".part" + suffix)
    t0 = 0.0
    total = 0
    report = []
    all_skipped: list[tuple[int, str]] = []
    try:
        with FrameWriter(tmp, meta=meta) as writer:
            for path, label in zip(args.inputs, labels, strict=True):
                skipped: list[tuple[int, str]] = []
                try:
                    batch = read(
                        path, label=label, t0=t0, rate=args.rate, sides=args.sides,
                        skipped=skipped,
                    )
                except (OSError, UnicodeDecodeError) as exc:
                    raise _cli_error(f"cannot read {path}: {exc}") from None
                writer.write_batch(batch)
                total += len(batch)
                if len(batch):
                    report.append(
                        f"  {path.name}: {len(batch)} frames, {batch.t[0]:.3f}-{batch.t[-1]:.3f} s"
                        f", label {label or '-'}, {len(skipped)} lines skipped"
                    )
                    t0 = float(batch.t[-1]) + 1.0 / args.rate + args.gap
                else:
                    report.append(f"  {path.name}: no frames ({len(skipped)} lines skipped)")
                for line, reason in skipped[:3]:
                    report.append(f"    line {line}: {reason}")
                all_skipped.extend(skipped)
        if total == 0:
            raise _cli_error(f"no valid frames in {' '.join(str(p) for p in args.inputs)}: "
                             "nothing written" + _first_skipped(all_skipped))
        os.replace(tmp, args.output)
    except OSError as exc:
        discard(tmp)
        raise _cli_error(f"cannot write {args.output}: {exc.strerror or exc}") from None
    except BaseException:
        discard(tmp)
        raise
    print(f"wrote {total} frames from {len(args.inputs)} files to {args.output}")
    print(_safe("\n".join(report)))
    return 0
