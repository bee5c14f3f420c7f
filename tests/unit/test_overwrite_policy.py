"""One overwrite policy: every command that writes refuses an existing file without --force
and an impossible output path, in one line, before any work; nothing half-written is left."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import CAD60_DIR

from poseapp.cli import main
from poseapp.formats.jsonl import write_frames
from poseapp.sim.recordings import simulate_batch

DATA = Path(__file__).resolve().parents[1] / "data"


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("inputs")
    frames = root / "frames.jsonl"
    write_frames(frames, simulate_batch(1, ["STAND_TURNED_LEFT", "STAND_TURNED_RIGHT"], 3.0))
    model = root / "model.json"
    assert main(["train", str(frames), "-o", str(model)]) == 0
    blocker = root / "a_file"
    blocker.write_text("not a folder")
    return {"frames": frames, "model": model, "blocker": blocker}


def _commands(files: dict[str, Path], out: Path) -> dict[str, list[str]]:
    frames, model = str(files["frames"]), str(files["model"])
    return {
        "train": ["train", frames, "-o", str(out.with_suffix(".json"))],
        "dataset export": ["dataset", "export", frames, "-o", str(out.with_suffix(".arff"))],
        "model show --dot": ["model", "show", model, "--dot", str(out.with_suffix(".dot"))],
        "frames export-csv": ["frames", "export-csv", frames, "-o", str(out.with_suffix(".csv"))],
        "convert cad60": ["convert", "cad60", str(CAD60_DIR / "0512172825.txt"), "-o",
                          str(out.with_suffix(".jsonl"))],
        "simulate": ["simulate", "-o", str(out.with_suffix(".jsonl")), "--labels", "SIT_TURNED_LEFT",
                     "--seconds-per-pose", "1"],
    }


def _output_of(argv: list[str]) -> Path:
    for flag in ("-o", "--dot"):
        if flag in argv:
            return Path(argv[argv.index(flag) + 1])
    return Path(argv[-1])


@pytest.mark.parametrize("name", ["train", "dataset export", "model show --dot",
                                  "frames export-csv", "convert cad60", "simulate"])
def test_existing_output_is_kept_without_force(name, files, tmp_path, capsys) -> None:
    argv = _commands(files, tmp_path / "out")[name]
    target = _output_of(argv)
    target.write_text("precious")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "exists; use --force to overwrite it" in err and err.count("\n") == 1, err
    assert target.read_text() == "precious"
    assert main([*argv, "--force"]) == 0
    assert target.read_text() != "precious"
    assert not list(tmp_path.glob("*.part*"))


@pytest.mark.parametrize("name", ["train", "dataset export", "model show --dot",
                                  "frames export-csv", "convert cad60", "simulate"])
def test_impossible_output_is_one_line_before_any_work(name, files, tmp_path, capsys) -> None:
    argv = _commands(files, files["blocker"] / "sub" / "out")[name]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("poseapp: ") and err.count("\n") == 1, err
    assert "is not a folder" in err or "does not exist" in err, err
    argv = _commands(files, tmp_path / "missing" / "out")[name]
    assert main(argv) == 2
    assert "does not exist" in capsys.readouterr().err


def test_script_render_refuses_to_overwrite_and_impossible_folders(files, tmp_path, capsys):
    script = str(DATA / "es-quick.script")
    out = tmp_path / "render"
    assert main(["script", "render", script, "-o", str(out)]) == 0
    capsys.readouterr()
    assert main(["script", "render", script, "-o", str(out)]) == 2
    assert "frames.jsonl exists; use --force" in capsys.readouterr().err
    assert main(["script", "render", script, "-o", str(out), "--force"]) == 0
    capsys.readouterr()
    assert main(["script", "render", script, "-o", str(files["blocker"] / "sub")]) == 2
    err = capsys.readouterr().err
    assert "is not a folder" in err and err.count("\n") == 1
    assert main(["script", "render", script, "-o", str(files["blocker"])]) == 2
    assert "it is a file" in capsys.readouterr().err


def test_convert_with_no_valid_frames_is_an_error_and_writes_nothing(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.txt"
    bad.write_text("1,2,3\nnot,a,frame\n")
    out = tmp_path / "out.jsonl"
    assert main(["convert", "cad60", str(bad), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "no valid frames" in err and "2 lines skipped" in err and err.count("\n") == 1
    assert not out.exists() and not list(tmp_path.glob("*.part*"))
