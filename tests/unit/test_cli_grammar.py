"""`poseapp grammar show|check|parse` (in process, real grammars, real Korean Vosk model)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from poseapp.cli import main
from poseapp.speech.grammar import Grammar


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    """Run ``poseapp ARGV`` in process; return (exit code, stdout, stderr)."""
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_parse_prints_the_interpretation_as_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "grammar", "parse", "estoy de pie y girado a la derecha")
    assert code == 0 and err == ""
    result = json.loads(out)
    assert result["kind"] == "LABEL" and result["label"] == "STAND_TURNED_RIGHT"
    assert (result["position"], result["action"], result["direction"]) == ("STAND", "TURNED", "RIGHT")
    assert result["text"] == "estoy de pie y girado a la derecha"


def test_parse_rejections_and_other_grammars(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "grammar", "parse", "girado")
    assert code == 0
    result = json.loads(out)
    assert result["kind"] == "REJECT" and result["reason"] == "no direction heard for 'girado'"
    _, out, _ = run(capsys, "grammar", "parse", "--grammar", "en", "sitting", "pointing", "left")
    assert json.loads(out)["label"] == "SIT_POINTING_LEFT"
    _, out, _ = run(capsys, "grammar", "parse", "--grammar", "ko", "앉아 왼쪽 봐")
    assert json.loads(out)["label"] == "SIT_LOOKING_LEFT"
    _, out, _ = run(capsys, "grammar", "parse", "para")
    assert json.loads(out)["kind"] == "STOP"


@pytest.mark.parametrize("name", ["es", "en", "ko"])
def test_show(capsys: pytest.CaptureFixture[str], name: str) -> None:
    grammar = Grammar.load(name)
    code, out, _ = run(capsys, "grammar", "show", "--grammar", name)
    assert code == 0
    assert "labels: 18" in out and "STAND_POINTING_RIGHT" in out
    assert f"recognizer phrases: {len(grammar.phrases)}\n" in out
    assert f"vocabulary: {len(grammar.vocabulary)} words\n" in out
    for slot in ("POSITION:", "ACTION:", "DIRECTION:", "STOP_COMMAND:", "CHANGE_COMMAND:"):
        assert slot in out
    assert ("weak controls" in out) == (name == "es")


def test_show_lists_phrases_on_request(capsys: pytest.CaptureFixture[str]) -> None:
    _, out, _ = run(capsys, "grammar", "show", "--grammar", "ko", "--phrases")
    listed = [line.strip() for line in out.splitlines() if line.startswith("  ") and "_" not in line]
    assert set(Grammar.load("ko").phrases) <= set(listed)


def test_bad_grammar_is_one_clear_line(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, out, err = run(capsys, "grammar", "show", "--grammar", "nosuch")
    assert code == 2 and out == ""
    assert err == "poseapp: cannot load grammar 'nosuch': no grammar file 'nosuch' (built-in grammars: es, en, ko)\n"
    bad = tmp_path / "bad.abnf"
    bad.write_text('#ABNF 1.0;\n$a = ("x":SIT{<@POSITION $value>};\n', encoding="utf-8")
    code, _, err = run(capsys, "grammar", "parse", "--grammar", str(bad), "x")
    assert code == 2
    assert err.strip() == (
        f"poseapp: cannot load grammar '{bad}': {bad}:2:34: expected ')' to close the '(' on line 2, col 6, "
        "found ';'"
    )
    assert len(err.splitlines()) == 1


def test_check_with_a_missing_model_path(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, _, err = run(capsys, "grammar", "check", "--grammar", "ko", "--asr-model", str(tmp_path / "none"))
    assert code == 2 and err == f"poseapp: no Vosk model directory at {tmp_path / 'none'}\n"
    code, _, err = run(capsys, "grammar", "check", "--grammar", "ko", "--asr-model", str(tmp_path))
    assert code == 2 and err.startswith(f"poseapp: {tmp_path} is not a Vosk model") and len(err.splitlines()) == 1


def test_check_korean_grammar_against_the_korean_model(
    capfd: pytest.CaptureFixture[str], korean_model: str, tmp_path: Path
) -> None:
    capsys = capfd  # file-descriptor level: Kaldi logs to the C stderr
    code, out, err = run(capsys, "grammar", "check", "--grammar", "ko", "--asr-model", korean_model)
    assert code == 0, out + err
    assert out == f"grammar ko: all 11 words are in the model {korean_model}\n"  # with 취소 (UNDO)

    ko = Grammar.load("ko")
    made_up = tmp_path / "ko-plus.abnf"
    made_up.write_text(
        Path(ko.source).read_text(encoding="utf-8").replace('"전방":FORWARD', '"전방":FORWARD | "쀍쀍":FORWARD'),
        encoding="utf-8",
    )
    code, out, err = run(capsys, "grammar", "check", "--grammar", str(made_up), "--asr-model", korean_model)
    assert code == 1
    assert out == (
        f"grammar ko-plus: 1 of 12 words are missing from the model {korean_model} "
        "(Vosk would drop them): 쀍쀍\n"
    )
    assert "LOG" not in err and "VLOG" not in err  # Kaldi's logging stays off the terminal
