"""What the frame-converting commands share: the skipped-lines notices of `frames convert`
and `frames export-csv`, and the arguments and report of `convert cad60` and `convert
utkinect` (the joining itself is ``poseapp.formats.joined``). Standard library only at
import time."""

from __future__ import annotations

import argparse
import sys
from typing import Any


def first_skipped(skipped: list[tuple[int, str]]) -> str:
    """`` (N lines skipped; first: line L: reason)``, or nothing when none were."""
    if not skipped:
        return ""
    line, reason = skipped[0]
    return f" ({len(skipped)} lines skipped; first: line {line}: {reason})"


def warn_skipped(file: object, skipped: list[tuple[int, str]]) -> None:
    """One stderr line when a frame file had malformed lines."""
    from poseapp.text import safe

    if skipped:
        line, reason = skipped[0]
        print(f"poseapp: skipped {len(skipped)} malformed lines of {file} "
              f"(first: line {line}: {safe(reason)})", file=sys.stderr)


def _labels(args: argparse.Namespace) -> list[str | None]:
    """One ``--label`` for all inputs, one per input, or none."""
    from poseapp.cli import CliError

    if not args.label:
        return [None] * len(args.inputs)
    if len(args.label) == 1:
        labels = list(args.label) * len(args.inputs)
    elif len(args.label) == len(args.inputs):
        labels = list(args.label)
    else:
        raise CliError(
            f"{len(args.label)} --label values for {len(args.inputs)} inputs: give one label "
            "for all inputs or one per input"
        )
    if any(not label.strip() for label in labels):
        raise CliError("--label must not be empty")
    return labels


def convert_text_files(args: argparse.Namespace, read: Any, meta: dict[str, Any]) -> int:
    """Convert ``args.inputs`` (read one by one with the format's ``read``) into
    ``args.output``, joined in time ``args.gap`` seconds apart; print what each gave."""
    from poseapp.cli import CliError
    from poseapp.cli._output import atomic_output, check_output

    name = args.output.name.lower()
    if not name.endswith((".jsonl", ".jsonl.gz")):
        raise CliError(f"output must end in .jsonl or .jsonl.gz: {args.output}")
    labels = _labels(args)
    if not args.rate > 0:
        raise CliError(f"--rate must be positive, not {args.rate}")
    if args.gap < 0:
        raise CliError(f"--gap must not be negative, not {args.gap}")
    for path in args.inputs:
        if not path.is_file():
            raise CliError(f"no such input file: {path}")
    check_output(args.output, args.force)

    from poseapp.formats.joined import write_joined
    from poseapp.text import safe

    with atomic_output(args.output) as tmp:
        parts = write_joined(tmp, args.inputs, labels, read, rate=args.rate, gap=args.gap,
                             sides=args.sides, meta=meta)
        total = sum(part.frames for part in parts)
        if total == 0:
            skipped = [item for part in parts for item in part.skipped]
            raise CliError(f"no valid frames in {' '.join(str(p) for p in args.inputs)}: "
                           "nothing written" + first_skipped(skipped))
    report = []
    for part in parts:
        if part.frames:
            report.append(
                f"  {part.path.name}: {part.frames} frames, {part.start:.3f}-{part.end:.3f} s"
                f", label {part.label or '-'}, {len(part.skipped)} lines skipped"
            )
        else:
            report.append(f"  {part.path.name}: no frames ({len(part.skipped)} lines skipped)")
        for line, reason in part.skipped[:3]:
            report.append(f"    line {line}: {reason}")
    print(f"wrote {total} frames from {len(args.inputs)} files to {args.output}")
    print(safe("\n".join(report), keep_newlines=True))
    return 0
