"""The ABNF parser: the subset the grammars use, its errors (with line/col), and the phrase
list it builds for Vosk (every bigram of the full expansion, at a fraction of its size)."""

from __future__ import annotations

from itertools import product

import pytest

from poseapp.speech.abnf import (
    Alternatives,
    GrammarError,
    GrammarSyntaxError,
    OptionalGroup,
    Tagged,
    Terminal,
    compile_grammar,
    decode,
    junction_cover,
    parse,
)
from poseapp.speech.grammar import Grammar

HEADER = "#ABNF 1.0 UTF-8;\nlanguage es-ES;\ntag-format <loq-semantics/1.0>;\n"

SMALL = HEADER + """root $main;
// a line comment
/* a block
   comment */
$main = [$GARBAGE] $stop | [$GARBAGE] $pose;
$stop = ("para":STOP | "ya está bien":STOP){<@STOP_COMMAND $value>};
$pose = [$position ["y"]] $action [$GARBAGE] $direction;
$position = ("sentado":SIT | "de pie":STAND){<@POSITION $value>};
$action = ("girado" | "vuelto"){<@ACTION TURNED>} | ("mirando":LOOKING){<@ACTION $value>};
$direction = (("a" | "hacia") "la" "derecha":RIGHT | "delante":FORWARD
             | "izquierda":LEFT){<@DIRECTION $value>};
"""


def test_parses_header_rules_and_tags() -> None:
    g = parse(SMALL, "small.abnf")
    assert (g.version, g.encoding, g.language, g.tag_format) == ("1.0", "UTF-8", "es-ES", "loq-semantics/1.0")
    assert g.root == "main"
    assert set(g.rules) == {"main", "stop", "pose", "position", "action", "direction"}
    stop = g.rules["stop"].expansion
    assert isinstance(stop, Tagged) and (stop.slot, stop.value) == ("STOP_COMMAND", None)
    assert isinstance(stop.item, Alternatives)
    first = stop.item.options[0]
    assert isinstance(first, Terminal) and first.words == ("para",) and first.value == "STOP"
    assert (first.line, first.col) == (9, 10)
    pose = g.rules["pose"].expansion
    assert isinstance(pose.items[0], OptionalGroup)


def test_expansion_gives_slot_phrases_with_values() -> None:
    compiled = compile_grammar(parse(SMALL, "small.abnf"))
    table = {(p.slot, p.text): p.value for p in compiled.slot_phrases}
    assert table[("ACTION", "girado")] == "TURNED"  # fixed value from the slot tag
    assert table[("ACTION", "vuelto")] == "TURNED"
    assert table[("ACTION", "mirando")] == "LOOKING"
    assert table[("DIRECTION", "hacia la derecha")] == "RIGHT"  # value from one terminal of three
    assert table[("DIRECTION", "a la derecha")] == "RIGHT"
    assert table[("STOP_COMMAND", "ya está bien")] == "STOP"
    assert compiled.vocabulary == {
        "para", "ya", "está", "bien", "sentado", "de", "pie", "y", "girado", "vuelto",
        "mirando", "a", "hacia", "la", "derecha", "delante", "izquierda",
    }


def _bigrams(phrase: str) -> set[tuple[str, str]]:
    words = ["<s>", *phrase.split(), "</s>"]
    return set(zip(words, words[1:], strict=False))


@pytest.mark.parametrize("name", ["es", "en", "ko"])
def test_phrases_hold_every_bigram_of_the_full_expansion(name: str) -> None:
    grammar = Grammar.load(name)
    compiled = grammar.compiled
    have = set().union(*(_bigrams(p) for p in grammar.phrases))
    full_count = 0
    for skeleton in compiled.skeletons:
        for combo in product(*(segment.phrases for segment in skeleton)):
            full_count += 1
            sentence = " ".join(" ".join(part) for part in combo)
            missing = _bigrams(sentence) - have
            assert not missing, f"{sentence!r}: bigrams {missing} not in the phrase list"
    # ... and fragments (a slot said alone, after a pause) start and end a phrase too.
    for phrase in compiled.slot_phrases:
        assert _bigrams(phrase.text) <= have
    assert len(grammar.phrases) < 3000
    assert len(grammar.phrases) == len(set(grammar.phrases))
    if name != "ko":
        assert len(grammar.phrases) < full_count / 5  # the cover is much smaller than the product


def test_junction_cover_covers_all_joins() -> None:
    compiled = compile_grammar(parse(SMALL, "small.abnf"))
    for skeleton in compiled.skeletons:
        if len(skeleton) < 2:
            continue
        cover = junction_cover(skeleton)
        have = set().union(*(_bigrams(" ".join(p)) for p in cover))
        for i in range(len(skeleton) - 1):
            for a, b in product(skeleton[i].phrases, skeleton[i + 1].phrases):
                assert (a[-1], b[0]) in have


def test_garbage_is_never_a_phrase_word() -> None:
    grammar = Grammar.load("es")
    assert not any("garbage" in p.lower() or "[unk]" in p for p in grammar.phrases)
    assert grammar.vosk_phrases()[-1] == "[unk]"
    assert "[unk]" not in grammar.vosk_phrases(include_unk=False)


def test_thesis_header_form_with_public_root_rule() -> None:
    text = HEADER + 'public $root = $a;\n$a = ("x":STOP){<@STOP_COMMAND $value>};\n'
    g = parse(text)
    assert g.root == "root"
    assert compile_grammar(g).phrases == ("x",)


def test_iso_8859_1_header_is_honoured() -> None:
    text = '#ABNF 1.0 ISO-8859-1;\n$a = ("está":STOP){<@STOP_COMMAND $value>};\n'
    assert decode(text.encode("iso-8859-1")) == text
    assert decode(text.replace("ISO-8859-1", "UTF-8").encode("utf-8")).count("está") == 1


def test_invalid_bytes_are_located() -> None:
    data = '#ABNF 1.0 UTF-8;\n$a = "x\xff";\n'.encode("latin-1")
    with pytest.raises(GrammarError) as info:
        decode(data, "f.abnf")
    assert (info.value.line, info.value.col) == (2, 8)


@pytest.mark.parametrize(
    ("text", "line", "col", "expected"),
    [
        ("$a = \"x\";\n", 1, 1, "the header '#ABNF 1.0 UTF-8;'"),
        ("#ABNF 2.0;\n$a = \"x\";\n", 1, 7, "ABNF version 1.0"),
        ("#ABNF 1.0;\n$a = \"x\"\n$b = \"y\";\n", 3, 1, "';' to end the rule $a"),
        ("#ABNF 1.0;\n$a = (\"x\" | \"y\";\n", 2, 16, "')' to close the '(' on line 2, col 6"),
        ("#ABNF 1.0;\n$a = [\"x\";\n", 2, 10, "']' to close the '[' on line 2, col 6"),
        ("#ABNF 1.0;\n$a = \"x\" | ;\n", 2, 12, "a quoted phrase, a $rule, '(' or '['"),
        ("#ABNF 1.0;\n$a = \"x\":;\n", 2, 10, "a semantic value after ':'"),
        ("#ABNF 1.0;\n$a = \"unterminated;\n", 2, 6, "a closing '\"' on the same line"),
        ("#ABNF 1.0;\n$a = (\"x\"){<POSITION>};\n", 2, 11, "a slot tag such as {<@POSITION $value>}"),
        ("#ABNF 1.0;\n$a = \"\";\n", 2, 6, "a phrase with at least one word"),
        ("#ABNF 1.0;\nlanguage ;\n$a = \"x\";\n", 2, 10, "a language code"),
        ("#ABNF 1.0;\nlexicon <x>;\n", 2, 1, "a declaration (language, tag-format, root, mode) or a rule"),
        ("#ABNF 1.0;\n$a = \"x\" /* open\n", 2, 10, "'*/' to close the comment"),
        ("#ABNF 1.0;\n$a \"x\";\n", 2, 4, "'=' after the rule name $a"),
        ("#ABNF 1.0;\n", 2, 1, "at least one rule"),
    ],
)
def test_syntax_errors_give_line_column_and_expectation(text: str, line: int, col: int, expected: str) -> None:
    with pytest.raises(GrammarSyntaxError) as info:
        parse(text, "bad.abnf")
    err = info.value
    assert (err.line, err.col) == (line, col), str(err)
    assert err.expected.startswith(expected), str(err)
    assert str(err).startswith(f"bad.abnf:{line}:{col}: expected ")


@pytest.mark.parametrize(
    ("body", "line", "col", "message"),
    [
        ('$a = $missing;\n', 2, 6, "rule $missing is not defined"),
        ('$a = "x";\n$a = "y";\n', 3, 1, "rule $a is defined twice (first on line 2)"),
        ('$a = "x" $a;\n', 2, 10, "recursive rules cannot be expanded: $a -> $a"),
        ('$a = "x":STOP;\n', 2, 6, "semantic value STOP outside a slot tag"),
        ('$a = ("x"){<@ACTION $value>};\n', 2, 11, "phrase 'x' in slot ACTION has no semantic value"),
        ('$a = (("x":SIT){<@POSITION $value>}){<@ACTION $value>};\n', 2, 16, "slot tag <@POSITION> inside another slot"),
        ('$a = ("x":SIT "y":STAND){<@POSITION $value>};\n', 2, 7, "phrase 'x y' has two values: SIT and STAND"),
        ('$a = ("x":SIT){<@POSITION STAND>};\n', 2, 7, "phrase 'x' has value SIT but its slot tag says STAND"),
        ('$GARBAGE = "x";\n', 2, 1, "$GARBAGE is a special rule"),
    ],
)
def test_semantic_errors_are_located(body: str, line: int, col: int, message: str) -> None:
    with pytest.raises(GrammarError) as info:
        compile_grammar(parse("#ABNF 1.0;\n" + body, "bad.abnf"))
    err = info.value
    assert (err.line, err.col) == (line, col), str(err)
    assert err.message.startswith(message), str(err)


def test_grammar_level_checks() -> None:
    base = "#ABNF 1.0;\n$a = $p $d;\n$d = (\"derecha\":RIGHT){<@DIRECTION $value>};\n"
    with pytest.raises(GrammarError, match="slot POSITION cannot take the value LIE"):
        Grammar.from_text(base.replace("$a = $p $d;", "$a = $p $d $x;") + '$p = ("x":SIT){<@POSITION $value>};\n$x = ("y":LIE){<@POSITION $value>};\n')
    with pytest.raises(GrammarError, match="unknown slot WHERE"):
        Grammar.from_text(base + '$p = ("x":SIT){<@WHERE $value>};\n')
    with pytest.raises(GrammarError, match="no ACTION slot"):
        Grammar.from_text(base + '$p = ("x":SIT){<@POSITION $value>};\n')
    with pytest.raises(GrammarError, match="means both"):
        Grammar.from_text(
            "#ABNF 1.0;\n$a = $x | $y;\n$x = (\"sí\":SIT){<@POSITION $value>};\n"
            "$y = (\"si\":STAND){<@POSITION $value>};\n"
        )


def test_load_errors() -> None:
    with pytest.raises(GrammarError, match="no grammar file 'nope.abnf'"):
        Grammar.load("nope.abnf")


def test_load_by_path_and_language(tmp_path) -> None:
    path = tmp_path / "mine.abnf"
    path.write_text(SMALL, encoding="utf-8")
    grammar = Grammar.load(path)
    assert (grammar.name, grammar.language, grammar.locale) == ("mine", "es", "es-ES")
    assert grammar.interpret("de pie girado a la derecha").label == "STAND_TURNED_RIGHT"
    for name, language in (("es", "es"), ("en", "en"), ("ko", "ko")):
        loaded = Grammar.load(name)
        assert loaded.language == language and len(loaded.labels) == 18


_H = "#ABNF 1.0 UTF-8;\n"
_HOSTILE = {
    # one tagged item and nine references to a ten-alternative rule: 10^9 phrases
    "nine references": (_H + "$r = " + "|".join(f'"w{i}"' for i in range(10))
                        + ';\npublic $root = "go"{<@A X>} ' + " ".join(["$r"] * 9) + ";\n",
                        "rule $root expands to more than"),
    "three slots of 200": (_H + "public $root = " + " ".join(
        "(" + "|".join(f'"s{k}w{i}":V' for i in range(200)) + f"){{<@S{k} $value>}}"
        for k in range(3)) + ";\n", "use fewer synonyms"),
    "400 brackets": (_H + "public $root = " + "(" * 400 + '"a"' + ")" * 400 + ";\n",
                     "brackets nested more than"),
    "400 optional brackets": (_H + "public $root = " + "[" * 400 + '"a"' + "]" * 400 + ";\n",
                              "brackets nested more than"),
    "chain of 3000 rules": (_H + "".join(f"$r{i} = $r{i + 1};\n" for i in range(3000))
                            + '$r3000 = "a";\npublic $root = $r0 {<@A X>};\n', "more than 100 deep"),
    "3000 tags": (_H + 'public $root = "a"' + "{<@A X>}" * 3000 + ";\n", "slot tags on one item"),
    "alternatives of products": (_H + "$r = " + "|".join(f'"w{i}"' for i in range(150))
                                 + ";\n$s = $r $r;\npublic $root = ($s|$s) {<@A X>};\n",
                                 "rule $s expands to more than"),
    "long cycle": (_H + "".join(f"$r{i} = $r{i + 1};\n" for i in range(2000))
                   + "$r2000 = $r0;\npublic $root = $r0;\n", "recursive rules"),
}


@pytest.mark.parametrize("name", sorted(_HOSTILE))
def test_hostile_grammars_are_refused_fast_naming_the_rule(name: str) -> None:
    import time
    import tracemalloc

    text, reason = _HOSTILE[name]
    assert len(text.encode()) < 64 * 1024
    tracemalloc.start()
    started = time.thread_time()  # CPU seconds of this thread: other processes' load and
    try:                            # other threads do not count, only the work done here
        with pytest.raises(GrammarError) as info:
            compile_grammar(parse(text))
        elapsed = time.thread_time() - started
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert reason in str(info.value)
    assert "\n" not in str(info.value)
    assert elapsed < 5.0, elapsed  # CPU: 1 s idle; the wall clock took 2.7 s at load 7.6
    assert peak < 200 << 20, peak


def test_grammars_within_the_budget_still_compile() -> None:
    text = _H + "public $root = " + " ".join(
        "(" + "|".join(f'"s{k}w{i}":V' for i in range(30)) + f"){{<@S{k} $value>}}"
        for k in range(3)) + ";\n"
    compiled = compile_grammar(parse(text))
    assert len(compiled.phrases) > 900
    deep = _H + "".join(f"$r{i} = $r{i + 1};\n" for i in range(40)) + '$r40 = "a";\n' \
        + "public $root = $r0 {<@A X>};\n"
    assert compile_grammar(parse(deep)).slot_phrases[0].words == ("a",)
    nested = _H + "public $root = " + "(" * 30 + '"a"' + ")" * 30 + "{<@A X>};\n"
    assert compile_grammar(parse(nested)).slot_phrases[0].value == "X"
