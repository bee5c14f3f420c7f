"""The label alphabet at every entry, and nothing from user data drives the terminal."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from poseapp.cli import main
from poseapp.formats.jsonl import write_frames
from poseapp.sim.recordings import simulate_batch
from poseapp.text import LabelError, check_label, csv_cell, safe

TITLE = "\x1b]0;pwned\x07"
CLEAR = "\x1b[2J"


def test_safe_escapes_control_and_bidi_characters() -> None:
    assert safe(f"a{CLEAR}b") == "a\\x1b[2Jb"
    assert safe("x\ny") == "x\\ny" and safe("x\ny", keep_newlines=True) == "x\ny"
    assert safe("\u202eevil\x9b\x7f") == "\\u202eevil\\x9b\\x7f"
    assert safe("Estás sentada 안녕") == "Estás sentada 안녕"


@pytest.mark.parametrize("text", ["", " ", "a b", "STA\nND", "X" * 65, "É", "A-B", TITLE, "=1"])
def test_labels_outside_the_alphabet_are_refused(text: str) -> None:
    with pytest.raises(LabelError) as info:
        check_label(text, "somewhere")
    assert "\x1b" not in str(info.value) and "\n" not in str(info.value)


def test_labels_are_normalised() -> None:
    assert check_label(" stand_turned_left ") == "STAND_TURNED_LEFT"
    assert check_label("POSE_2") == "POSE_2"
    assert csv_cell("=X") == "'=X"


def test_file_names_and_contents_never_reach_the_terminal_raw(tmp_path: Path, capsys) -> None:
    path = tmp_path / f"a{TITLE}{CLEAR}.jsonl"
    write_frames(path, simulate_batch(1, ["SIT_TURNED_LEFT"], 1.0))
    with open(path, "ab") as stream:
        stream.write(b'{"t": 99, "user": 1, "label": "A\\u001b[2J"}\n')
    assert main(["frames", "info", str(path)]) == 0
    captured = capsys.readouterr()
    assert "\x1b" not in captured.out + captured.err and "\x07" not in captured.out
    missing = tmp_path / f"missing{CLEAR}.jsonl"
    assert main(["frames", "info", str(missing)]) == 2
    assert "\x1b" not in capsys.readouterr().err


def test_arff_class_values_are_checked_at_import(tmp_path: Path, capsys) -> None:
    from poseapp.learning.arff import write_arff
    from poseapp.learning.features import feature_names

    names = feature_names("body")
    x = np.random.default_rng(0).normal(size=(4, len(names)))
    arff = tmp_path / "d.arff"
    write_arff(arff, "r", names, x, ["STAND", f"BAD{CLEAR}", "STAND", "SIT"])
    assert main(["train", str(arff), "-o", str(tmp_path / "m.json")]) == 2
    err = capsys.readouterr().err
    assert "class value" in err and "outside A-Z" in err and "\x1b" not in err
    assert not (tmp_path / "m.json").exists()


def test_safe_json_is_the_same_json_without_terminal_controls() -> None:
    import json

    from poseapp.text import safe_json

    value = {"sensor": "cam\x9b2J\u202e", "name": "señal 안녕"}
    text = safe_json(json.dumps(value, ensure_ascii=False))
    assert "\x9b" not in text and "\u202e" not in text and "안녕" in text
    assert json.loads(text) == value
