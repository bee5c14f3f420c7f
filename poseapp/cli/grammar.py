"""`poseapp grammar show|check|parse`: inspect the pose grammar, check it against a Vosk
model, and see how a sentence is interpreted."""

from __future__ import annotations

import argparse
import json
import os
from typing import Any

from poseapp.cli import CliError
from poseapp.cli._common import add_grammar_option, load_grammar

_SLOT_ORDER = ("STOP_COMMAND", "CHANGE_COMMAND", "POSITION", "ACTION", "DIRECTION")


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's commands to the parser (cheap: no heavy imports here)."""
    parser = sub.add_parser(
        "grammar",
        help="show, check or try the pose grammar",
        description="Inspect the ABNF pose grammar, check its words against a Vosk model, "
        "or interpret a sentence the way the labeler does.",
    )
    actions = parser.add_subparsers(dest="grammar_command", metavar="ACTION", required=True)

    show = actions.add_parser("show", help="phrases, labels and vocabulary of a grammar")
    add_grammar_option(show)
    show.add_argument(
        "--phrases", action="store_true", help="also list every phrase handed to the recognizer"
    )
    show.set_defaults(func=_show)

    check = actions.add_parser(
        "check", help="list grammar words the speech model does not know"
    )
    add_grammar_option(check)
    check.add_argument("--asr-model", required=True, metavar="PATH", help="Vosk model directory")
    check.set_defaults(func=_check)

    parse = actions.add_parser(
        "parse",
        help="interpret a sentence and print the result as JSON",
        description='Example: poseapp grammar parse "estoy de pie y girado a la derecha"',
    )
    add_grammar_option(parse)
    parse.add_argument("text", nargs="+", help="the sentence (quoted or as several words)")
    parse.set_defaults(func=_parse)


def _show(args: argparse.Namespace) -> int:
    grammar = load_grammar(args.grammar)
    print(f"grammar {grammar.name} ({grammar.locale or grammar.language}): {grammar.source}")
    labels = grammar.labels
    print(f"labels: {len(labels)}")
    for i in range(0, len(labels), 3):
        print("  " + "  ".join(f"{label:<22}" for label in labels[i : i + 3]).rstrip())
    width = max(len(v) for values in grammar.slot_values.values() for v in values)
    for slot in [*_SLOT_ORDER, *sorted(set(grammar.slot_values) - set(_SLOT_ORDER))]:
        values = grammar.slot_values.get(slot)
        if not values:
            continue
        print(f"{slot}:")
        for value, phrases in values.items():
            print(f"  {value:<{width}}  {' | '.join(phrases)}")
    weak = grammar.weak_controls
    if weak:
        print(
            "weak controls (a command only when said alone, else part of a pose phrase): "
            + ", ".join(weak)
        )
    print(f"recognizer phrases: {len(grammar.phrases)}")
    print(f"vocabulary: {len(grammar.vocabulary)} words")
    if args.phrases:
        for phrase in grammar.phrases:
            print(f"  {phrase}")
    return 0


def _check(args: argparse.Namespace) -> int:
    grammar = load_grammar(args.grammar)
    path = os.path.expanduser(args.asr_model)
    if not os.path.isdir(path):
        raise CliError(f"no Vosk model directory at {args.asr_model}")
    model = _load_model(path)
    missing = grammar.missing_words(model)
    total = len(grammar.vocabulary)
    if not missing:
        print(f"grammar {grammar.name}: all {total} words are in the model {path}")
        return 0
    print(
        f"grammar {grammar.name}: {len(missing)} of {total} words are missing from the model "
        f"{path} (Vosk would drop them): {', '.join(missing)}"
    )
    return 1


def _load_model(path: str) -> Any:
    """Load a Vosk model with Kaldi's logging off; one clear line when it is not a model."""
    from poseapp.speech.asr import AsrError, SpeechModel

    try:
        return SpeechModel.load(path)
    except AsrError as exc:
        raise CliError(str(exc)) from None


def _parse(args: argparse.Namespace) -> int:
    grammar = load_grammar(args.grammar)
    meaning = grammar.interpret(" ".join(args.text))
    print(json.dumps(meaning.to_dict(), ensure_ascii=False))
    return 0
