"""`poseapp convert video` and `poseapp convert rosbag` (standard library only at import time)."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

#: Assumed horizontal field of view of a camera, degrees (kept here too: no heavy import).
FOV_DEGREES = 60.0


def register(convert_sub: argparse._SubParsersAction) -> None:
    """Add `video` and `rosbag` under `poseapp convert`."""
    video = convert_sub.add_parser(
        "video",
        help="skeletons of a video file through MediaPipe pose -> .jsonl(.gz)",
        description="Estimate the skeleton of the most prominent person on every picture of a "
        "video (MediaPipe pose, one person; needs poseapp[camera]) and write them as frames on "
        "the video's own clock. Pictures with nobody found are written as tracking lost.",
    )
    video.add_argument("input", type=Path, metavar="FILE", help="a video file OpenCV can read")
    video.add_argument("-o", "--output", type=Path, required=True, help=".jsonl or .jsonl.gz")
    video.add_argument(
        "--mirror", action="store_true", help="the video is mirrored (a selfie view): un-mirror it"
    )
    video.add_argument(
        "--fov", type=float, default=FOV_DEGREES, metavar="DEGREES",
        help=f"the camera's horizontal field of view, for the distance estimate ({FOV_DEGREES:g})",
    )
    video.add_argument("--label", help="label for every frame")
    video.add_argument("--force", action="store_true", help="overwrite OUTPUT if it exists")
    video.set_defaults(func=_convert_video)

    bag = convert_sub.add_parser(
        "rosbag",
        help="ROS 1 .bag / ROS 2 bag folder (pi_tracker /skeleton, openni_tracker /tf) -> .jsonl",
        description="Read skeletons from a ROS bag (no ROS install needed): pi_tracker / "
        "skeleton_markers Skeleton messages, or openni_tracker's /tf transforms "
        "(<joint>_<user> under openni_depth_frame), back into poseapp's frame convention.",
    )
    bag.add_argument("input", type=Path, metavar="BAG", help="a ROS 1 .bag file or ROS 2 folder")
    bag.add_argument("-o", "--output", type=Path, required=True, help=".jsonl or .jsonl.gz")
    bag.add_argument(
        "--topic", metavar="NAME",
        help="the topic to read (default: the first Skeleton topic, else /tf)",
    )
    bag.add_argument(
        "--tf-names", choices=("swapped", "nite"), default="swapped",
        help="/tf joint names: swapped (openni_tracker's release: NITE's LEFT_* published as "
        "right_*, the default) or nite (early releases that kept NITE's names)",
    )
    bag.add_argument("--label", help="label for every frame")
    bag.add_argument("--force", action="store_true", help="overwrite OUTPUT if it exists")
    bag.set_defaults(func=_convert_rosbag)


def _error(message: str) -> Exception:
    from poseapp.cli import CliError

    return CliError(message)


def _check_output(path: Path, force: bool) -> str:
    name = path.name.lower()
    if not (name.endswith(".jsonl") or name.endswith(".jsonl.gz")):
        raise _error(f"output must end in .jsonl or .jsonl.gz: {path}")
    if path.exists() and not force:
        raise _error(f"{path} exists; use --force to overwrite it")
    if not path.parent.exists():
        raise _error(f"directory {path.parent} does not exist")
    return ".gz" if name.endswith(".gz") else ""


def _write(output: Path, suffix: str, meta: dict[str, Any], frames: Iterable[Any],
           label: str | None) -> int:
    """Write frames to OUTPUT through a temporary file (never a half-written OUTPUT)."""
    from poseapp.formats.jsonl import FrameWriter

    tmp = output.with_name(output.name + ".part" + suffix)
    try:
        with FrameWriter(tmp, meta=meta) as writer:
            for frame in frames:
                if label is not None:
                    frame.label = label
                writer.write(frame, flush=False)
            count = writer.count
        os.replace(tmp, output)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise _error(f"cannot write {output}: {exc.strerror or exc}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return count


def _check_label(label: str | None) -> None:
    if label is not None and not label.strip():
        raise _error("--label must not be empty")


def _convert_video(args: argparse.Namespace) -> int:
    from poseapp.sources.camera import open_video

    _check_label(args.label)
    if not 1.0 <= args.fov <= 170.0:
        raise _error(f"--fov must be between 1 and 170 degrees, not {args.fov:g}")
    suffix = _check_output(args.output, args.force)
    source = open_video(args.input, mirror=args.mirror, fov_degrees=args.fov)
    print(f"poseapp: {source.notice}", file=sys.stderr)
    count = _write(args.output, suffix, source.meta(), source, args.label)
    stats = source.stats
    print(f"wrote {count} frames ({stats.found} with a person, {stats.missed} without) "
          f"to {args.output}")
    return 0


def _convert_rosbag(args: argparse.Namespace) -> int:
    from poseapp.formats.rosbag import read_rosbag

    _check_label(args.label)
    suffix = _check_output(args.output, args.force)
    result = read_rosbag(args.input, topic=args.topic, tf_names=args.tf_names)
    count = _write(args.output, suffix, result.meta, result.frames, args.label)
    print(f"wrote {count} frames of {len(result.users)} user(s) from {result.topic} "
          f"({result.kind}) to {args.output}")
    if result.skipped:
        print(f"poseapp: skipped {result.skipped} unusable messages ({result.skip_reason})",
              file=sys.stderr)
    return 0
