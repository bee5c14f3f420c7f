"""`poseapp simulate`: write labeled frames of simulated people taking the 18 poses."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    """Add `simulate` (cheap: no heavy imports here)."""
    parser = sub.add_parser(
        "simulate",
        help="write labeled skeleton frames of simulated people",
        description="Simulate people taking poses in front of the sensor and write the labeled "
        "frames (label null during the ~1 s transitions) as a .jsonl or .jsonl.gz frame file. "
        "Each user is a different random person (height, proportions, pointing arm, how far "
        "they turn, look and point), performing the labels one after another.",
        epilog="Examples: poseapp simulate -o d2.jsonl --users 1 --stay "
        "--labels STAND_TURNED_LEFT,STAND_TURNED_FORWARD,STAND_TURNED_RIGHT --seconds-per-pose 20; "
        "poseapp simulate -o test.jsonl.gz --all-labels --users 12 --wander --seed 7",
    )
    parser.add_argument("-o", "--output", type=Path, required=True,
                        help="frame file to write (.jsonl, or .jsonl.gz for gzip)")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--labels", metavar="L1,L2,...",
                       help="comma-separated poses, e.g. STAND_TURNED_LEFT,SIT_POINTING_RIGHT")
    which.add_argument("--all-labels", action="store_true",
                       help="all 18 poses (the default)")
    parser.add_argument("--users", type=int, default=1, metavar="N",
                        help="number of simulated people (default 1)")
    parser.add_argument("--seconds-per-pose", type=float, default=5.0, metavar="S",
                        help="seconds each pose is held after its transition (default 5)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--stay", dest="wander", action="store_false",
                       help="stay at the centre of the user area (the thesis's D2; default)")
    where.add_argument("--wander", dest="wander", action="store_true",
                       help="walk around the user area between and during poses (the thesis's D1)")
    parser.set_defaults(wander=False)
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--rate", type=float, default=30.0, metavar="HZ",
                        help="frames per second (default 30)")
    parser.add_argument("--together", action="store_true",
                        help="all users in the scene at once (side by side) instead of in turn")
    parser.add_argument("--shuffle", action="store_true",
                        help="each user performs the labels in a random order")
    parser.add_argument("--glitches", type=float, default=0.0, metavar="PER_MIN",
                        help="tracking losses per minute (frames with confidence 0; default 0)")
    parser.add_argument("--force", action="store_true", help="overwrite OUTPUT if it exists")
    parser.set_defaults(func=_simulate)


def parse_labels(text: str | None) -> list[str]:
    """Comma-separated pose names (case-insensitive) -> canonical names; CliError if unknown."""
    from poseapp.cli import CliError
    from poseapp.events import ALL_LABELS

    if text is None:
        return list(ALL_LABELS)
    labels = [part.strip().upper() for part in text.split(",") if part.strip()]
    if not labels:
        raise CliError("--labels is empty; give poses like STAND_TURNED_LEFT,SIT_LOOKING_RIGHT")
    unknown = [label for label in labels if label not in ALL_LABELS]
    if unknown:
        raise CliError(
            f"unknown pose {unknown[0]!r} in --labels; poses are {', '.join(ALL_LABELS)}"
        )
    return labels


def _simulate(args: argparse.Namespace) -> int:
    from poseapp.cli import CliError

    labels = parse_labels(args.labels)
    if args.users < 1:
        raise CliError("--users must be at least 1")
    if not args.seconds_per_pose > 0:
        raise CliError("--seconds-per-pose must be positive")
    if not 1.0 <= args.rate <= 1000.0:
        raise CliError("--rate must be between 1 and 1000 Hz")
    if args.glitches < 0:
        raise CliError("--glitches must not be negative")
    out: Path = args.output
    if out.is_dir():
        raise CliError(f"{out} is a directory; give a file name like {out / 'frames.jsonl'}")
    if out.exists() and not args.force:
        raise CliError(f"{out} exists; use --force to overwrite it")
    if not out.parent.is_dir():
        raise CliError(f"directory {out.parent} does not exist")
    if not (out.name.endswith(".jsonl") or out.name.endswith(".jsonl.gz")):
        raise CliError(f"{out}: the output must end in .jsonl or .jsonl.gz")

    from poseapp.formats.jsonl import FrameWriter
    from poseapp.sim.people import random_people
    from poseapp.sim.recordings import simulate_batches

    crowd = random_people(args.users, args.seed)
    meta = {
        "source": "poseapp simulate",
        "seed": args.seed,
        "wander": args.wander,
        "rate": args.rate,
        "people": [person.traits() for person in crowd],
    }
    frames = 0
    first = last = None
    try:
        with FrameWriter(out, meta=meta) as writer:
            for batch in simulate_batches(
                crowd, labels, args.seconds_per_pose, args.wander, args.seed,
                rate=args.rate, together=args.together, shuffle=args.shuffle,
                glitch_rate=args.glitches,
            ):
                writer.write_batch(batch)
                frames += len(batch)
                first = float(batch.t[0]) if first is None else first
                last = float(batch.t[-1])
    except OSError as exc:
        raise CliError(f"cannot write {out}: {exc.strerror or exc}") from None
    duration = (last - first) if first is not None and last is not None else 0.0
    mode = "wandering" if args.wander else "staying"
    print(
        f"wrote {frames} frames: {args.users} user{'s' if args.users != 1 else ''} {mode}, "
        f"{len(labels)} label{'s' if len(labels) != 1 else ''}, {duration:.1f} s at "
        f"{args.rate:g} Hz -> {out}"
    )
    return 0
