"""`poseapp script render`: frames, transcript and audio from a session script."""

from __future__ import annotations

import argparse

from poseapp.cli import CliError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("script", help="render session scripts (frames, transcript, audio)")
    s = p.add_subparsers(dest="script_command", metavar="SUBCOMMAND", required=True)
    r = s.add_parser(
        "render",
        help="write frames.jsonl, transcript.tsv (and audio.wav) for a script",
        description="Render a session script: the simulator makes the frames, the 'say' lines "
        "make a timed transcript, and with --audio espeak-ng speaks them into one 16 kHz WAV "
        "(the transcript then holds the times actually spoken).",
    )
    r.add_argument("script", metavar="SCRIPT")
    r.add_argument("-o", "--out", required=True, metavar="DIR")
    r.add_argument("--audio", action="store_true", help="also synthesize audio.wav (espeak-ng)")
    r.add_argument("--voice", help="espeak-ng voice (default: the script's voice or grammar)")
    r.add_argument("--force", action="store_true",
                   help="overwrite frames.jsonl, transcript.tsv, audio.wav in DIR if there")
    r.add_argument(
        "--word-by-word",
        action="store_true",
        help="synthesize word by word with short gaps (espeak-ng's Korean needs it)",
    )
    r.set_defaults(func=render)


def render(args: argparse.Namespace) -> int:
    from pathlib import Path

    from poseapp.formats.jsonl import FrameWriter
    from poseapp.session.script import ScriptError, iter_script_frames, load_script
    from poseapp.speech.transcript import write_transcript

    try:
        script = load_script(args.script)
    except ScriptError as exc:
        raise CliError(str(exc)) from None
    from poseapp.cli._output import atomic_output, check_output_dir, make_dir

    out = check_output_dir(args.out, args.force, ("frames.jsonl", "transcript.tsv", "audio.wav"))
    make_dir(out)
    frames = 0
    with atomic_output(out / "frames.jsonl") as tmp, FrameWriter(tmp) as writer:
        for frame in iter_script_frames(script):
            writer.write(frame, flush=False)
            frames += 1
    utterances = script.transcript()
    if args.audio:
        from poseapp.speech.synth import SynthError, synthesize_timeline

        voice = args.voice or script.voice or Path(script.grammar).stem
        try:
            utterances = synthesize_timeline(
                [(s.t, s.args[0]) for s in script.says],
                voice,
                out / "audio.wav",
                word_by_word=args.word_by_word,
                duration=script.duration,
            )
        except SynthError as exc:
            raise CliError(str(exc)) from None
    with atomic_output(out / "transcript.tsv") as tmp:
        write_transcript(tmp, utterances)
    extra = ", audio.wav" if args.audio else ""
    print(
        f"{out}: frames.jsonl ({frames} frames, {len(script.people)} people, "
        f"{script.duration:.1f} s), transcript.tsv ({len(utterances)} utterances){extra}"
    )
    return 0
