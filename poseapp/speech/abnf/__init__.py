"""Parser for the ABNF subset the pose grammars are written in.

The subset is W3C SRGS ABNF as used by the thesis's ASR skill (appendix C):

* a self-identifying header ``#ABNF 1.0 UTF-8;`` (the encoding is optional),
* declarations ``language es-ES;``, ``tag-format <loq-semantics/1.0>;``, ``root $name;``
  (``mode voice;`` is accepted),
* rules ``[public|private] $name = expansion;``,
* expansions built from quoted phrases with an optional semantic value (``"de pie":STAND``),
  rule references (``$position``), the special rule ``$GARBAGE`` (any filler words) and
  ``$NULL`` (nothing), alternatives ``|``, groups ``( )``, optional parts ``[ ]``,
* slot tags after an item, ``{<@POSITION $value>}`` (the item's phrases fill the slot with their
  own ``:VALUE``) or ``{<@POSITION STAND>}`` (a fixed value),
* comments ``// ...`` and ``/* ... */``.

:func:`parse` gives the syntax tree (:class:`AbnfGrammar`); :func:`compile_grammar` expands it
into the slot phrase table and the phrase list handed to Vosk.

Layout: ``nodes`` (limits, errors, syntax tree, compiled types), ``scanner`` (tokens),
``parser`` (:func:`parse`, :func:`decode`, :func:`read_grammar_bytes`), ``expand``
(:func:`compile_grammar`), ``cover`` (the recognizer phrase list); every public name is
importable from here.
"""

from __future__ import annotations

from poseapp.speech.abnf.cover import (
    cover_work,
    junction_cover,
    recognizer_phrases,
)
from poseapp.speech.abnf.expand import compile_grammar
from poseapp.speech.abnf.nodes import (
    MAX_BRACKETS,
    MAX_COVER_WORK,
    MAX_DEPTH,
    MAX_EXPANSIONS,
    MAX_GRAMMAR_BYTES,
    AbnfGrammar,
    Alternatives,
    CompiledGrammar,
    Concatenation,
    Garbage,
    GrammarError,
    GrammarSyntaxError,
    Node,
    OptionalGroup,
    Rule,
    RuleRef,
    Segment,
    Skeleton,
    SlotPhrase,
    Tagged,
    Terminal,
)
from poseapp.speech.abnf.parser import (
    decode,
    parse,
    read_grammar_bytes,
)

__all__ = [
    "AbnfGrammar",
    "Alternatives",
    "CompiledGrammar",
    "Concatenation",
    "Garbage",
    "GrammarError",
    "GrammarSyntaxError",
    "MAX_BRACKETS",
    "MAX_COVER_WORK",
    "MAX_DEPTH",
    "MAX_EXPANSIONS",
    "MAX_GRAMMAR_BYTES",
    "Node",
    "OptionalGroup",
    "Rule",
    "RuleRef",
    "Segment",
    "Skeleton",
    "SlotPhrase",
    "Tagged",
    "Terminal",
    "compile_grammar",
    "cover_work",
    "decode",
    "junction_cover",
    "parse",
    "read_grammar_bytes",
    "recognizer_phrases",
]
