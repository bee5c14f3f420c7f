"""Any label vocabulary: a grammar with its own LABEL tags teaches, trains, recognizes and
speaks those labels; a model in a language without sentences still recognizes."""

from __future__ import annotations

import json
from pathlib import Path

from poseapp.cli import main
from poseapp.events import Utterance
from poseapp.formats.jsonl import write_frames
from poseapp.live.teller import sentence
from poseapp.session.recognize import sentence_language
from poseapp.session.script import iter_script_frames, load_script
from poseapp.speech.grammar import Grammar
from poseapp.speech.transcript import write_transcript

DATA = Path(__file__).resolve().parents[1] / "data"
GESTURES = DATA / "gestures-es.abnf"


def lines(capsys) -> list[dict]:
    return [json.loads(x) for x in capsys.readouterr().out.splitlines() if x.strip()]


def test_a_grammar_of_its_own_labels_reads_them():
    grammar = Grammar.load(GESTURES)
    assert grammar.labels == ["WAVE", "ARMS_UP", "POINT_AT_YOU"]
    assert grammar.interpret("hola").label == "WAVE"
    assert grammar.interpret("saludando brazos arriba").kind == "REJECT"
    assert grammar.phrase("ARMS_UP") == "brazos arriba"
    assert grammar.phrase("NOT_IN_IT") == "not in it"


def test_teach_train_recognize_and_speak_a_vocabulary_of_its_own(tmp_path, capsys):
    script = load_script(DATA / "es-quick.script")  # the simulated body does its poses;
    frames = tmp_path / "frames.jsonl"               # the teacher names them as gestures
    write_frames(frames, list(iter_script_frames(script)))
    transcript = tmp_path / "said.tsv"
    write_transcript(transcript, [
        Utterance(0.8, 1.6, "saludando"), Utterance(4.0, 4.4, "cambio"),
        Utterance(5.0, 5.8, "brazos arriba"), Utterance(8.0, 8.4, "cambio"),
        Utterance(9.5, 10.3, "señalando"), Utterance(16.0, 16.4, "para"),
    ])
    out = tmp_path / "session"
    assert main(["teach", "--headless", "--grammar", str(GESTURES), "--frames", str(frames),
                 "--transcript", str(transcript), "-o", str(out)]) == 0
    trained = [r for r in lines(capsys) if r["event"] == "trained"][0]
    assert set(trained["frames_per_label"]) == {"WAVE", "ARMS_UP", "POINT_AT_YOU"}
    assert main(["recognize", "--headless", "--no-voice", "--model", str(out / "model.json"),
                 "--frames", str(frames)]) == 0
    poses = [r for r in lines(capsys) if r["event"] == "pose"]
    said = {r["label"]: r["sentence"] for r in poses}
    assert said["WAVE"] == "saludando" and said["ARMS_UP"] == "brazos arriba"
    # the session folder retrains with the same labels
    assert main(["train", str(out), "-o", str(tmp_path / "again.json")]) == 0


def test_sentences_fall_back_to_the_label_words():
    assert sentence("HANDS_ON_HIPS", "en") == "hands on hips"
    assert sentence("WAVE", "es", user=2, several=True, phrases={"WAVE": "saludando"}) == \
        "La persona 2: saludando"


def test_a_language_without_sentences_announces_in_english():
    code, notice = sentence_language("fr")
    assert code == "en" and "fr" in notice
    assert sentence_language("ko-KR") == ("ko", None)


def test_a_model_trained_in_french_recognizes_with_a_notice(tmp_path, capsys):
    script = load_script(DATA / "es-quick.script")
    frames = tmp_path / "frames.jsonl"
    write_frames(frames, list(iter_script_frames(script)))
    model = tmp_path / "fr.json"
    assert main(["train", str(frames), "--language", "fr", "-o", str(model)]) == 0
    capsys.readouterr()
    assert main(["recognize", "--headless", "--no-voice", "--model", str(model),
                 "--frames", str(frames)]) == 0
    out = lines(capsys)
    assert out[0]["event"] == "notice" and "English" in out[0]["message"]
    assert any(r["event"] == "pose" and r["sentence"].startswith("You are") for r in out)
