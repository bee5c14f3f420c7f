"""The headless front end as a user runs it: real files, the real CLI, JSON lines out."""

from __future__ import annotations

import json
import time
from pathlib import Path

from poseapp.cli import main
from poseapp.formats.jsonl import FrameWriter
from poseapp.session.script import iter_script_frames, load_script
from poseapp.speech.transcript import write_transcript

DATA = Path(__file__).resolve().parents[1] / "data"


def run(capsys, *args: str) -> tuple[int, list[dict], str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, [json.loads(line) for line in out.splitlines() if line.strip()], err


def render(tmp_path: Path, script: str = "es-quick.script") -> tuple[Path, list]:
    parsed = load_script(DATA / script)
    frames = tmp_path / "frames.jsonl"
    with FrameWriter(frames) as writer:
        for frame in iter_script_frames(parsed):
            writer.write(frame, flush=False)
    return frames, parsed.transcript()


def test_teach_reports_everything_as_json_lines(tmp_path, capsys):
    frames, said = render(tmp_path)
    lines = frames.read_text().splitlines()
    lines.insert(40, '{"t": 1.3, "user": 1, "pos": "broken"}')
    lines.insert(80, "not json at all")
    frames.write_text("\n".join(lines) + "\n")
    # a phrase with no direction, said while the last pose is held
    said.insert(5, type(said[0])(start=13.0, end=13.4, text="girado"))
    transcript = tmp_path / "speech.tsv"
    write_transcript(transcript, said)

    code, records, _ = run(
        capsys, "teach", "--headless", "--frames", str(frames), "--transcript", str(transcript),
        "-o", str(tmp_path / "session"),
    )
    assert code == 0
    kinds = [r["event"] for r in records]
    # the tree is reported first, then its cross-validation
    assert kinds[0] == "session" and kinds[-1] == "cross_validated"
    assert kinds.index("trained") < kinds.index("cross_validated")
    utterance = next(r for r in records if r["event"] == "utterance")
    assert utterance["interpretation"]["label"] == "STAND_TURNED_FORWARD"
    rejected = [r for r in records if r["event"] == "rejected"]
    assert len(rejected) == 1 and "direction" in rejected[0]["reason"]
    skipped = [r["message"] for r in records if r["event"] == "warning" and "frame line" in
               r["message"]]
    assert [m.split(":")[0] for m in skipped] == ["skipped frame line 41", "skipped frame line 81"]
    opened = [r["label"] for r in records if r["event"] == "segment_open"]
    assert opened == ["STAND_TURNED_FORWARD", "STAND_TURNED_LEFT", "SIT_POINTING_RIGHT"]
    assert kinds.count("transition") == 2 and kinds.count("segment_close") == 3
    trained = records[-1]
    assert trained["feature_set"] == "body"
    assert set(trained["frames_per_label"]) == set(opened)
    summary = json.loads((tmp_path / "session" / "summary.json").read_text())
    assert summary["finished"] and summary["frames_per_label"] == trained["frames_per_label"]


def test_teach_refuses_to_overwrite_a_session(tmp_path, capsys):
    frames, said = render(tmp_path)
    transcript = tmp_path / "speech.tsv"
    write_transcript(transcript, said)
    args = ("teach", "--headless", "--frames", str(frames), "--transcript", str(transcript),
            "-o", str(tmp_path / "session"))
    assert run(capsys, *args)[0] == 0
    before = (tmp_path / "session" / "frames.jsonl").read_bytes()
    code, _, err = run(capsys, *args)
    assert code == 2 and "already holds a session" in err
    assert (tmp_path / "session" / "frames.jsonl").read_bytes() == before


def test_recognize_prints_pose_events_and_paces_in_realtime(tmp_path, capsys):
    frames, said = render(tmp_path)
    transcript = tmp_path / "speech.tsv"
    write_transcript(transcript, said)
    assert run(capsys, "teach", "--headless", "--frames", str(frames), "--transcript",
               str(transcript), "-o", str(tmp_path / "s"))[0] == 0
    model = str(tmp_path / "s" / "model.json")

    code, records, _ = run(capsys, "recognize", "--headless", "--model", model, "--frames",
                           str(frames), "--no-voice")
    assert code == 0
    poses = [r for r in records if r["event"] == "pose"]
    assert [r["label"] for r in poses] == [
        "STAND_TURNED_FORWARD", "STAND_TURNED_LEFT", "SIT_POINTING_RIGHT"
    ]
    assert poses[2]["sentence"] == "Estás sentado y señalando a la derecha"
    assert all(0.6 <= r["confidence"] <= 1.0 for r in poses)

    short = tmp_path / "short.jsonl"
    with FrameWriter(short) as writer:
        for frame in iter_script_frames(load_script(DATA / "es-quick.script")):
            if frame.t < 1.0:
                writer.write(frame)
    start = time.monotonic()
    assert run(capsys, "recognize", "--headless", "--model", model, "--frames", str(short),
               "--no-voice", "--realtime")[0] == 0
    assert time.monotonic() - start >= 0.9


def test_demo_runs_the_whole_loop_headless(tmp_path, capsys):
    code, records, err = run(capsys, "demo", "--headless", "--json", "--no-voice",
                             "--transcript-only", "-o", str(tmp_path / "demo"))
    assert code == 0, err
    trained = next(r for r in records if r["event"] == "trained")
    assert len(trained["frames_per_label"]) == 6
    people = {r["user"] for r in records if r["event"] == "pose"}
    assert people == {2, 3}
    result = records[-1]
    assert result["event"] == "demo_result"
    assert result["frame_accuracy"] > 0.8
    assert (tmp_path / "demo" / "teach" / "model.json").exists()
    assert result["session"] == str(tmp_path / "demo")


def test_the_demo_removes_its_temporary_folder_and_does_not_name_it(tmp_path, capsys,
                                                                     monkeypatch):
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where mkdtemp puts it
    code, records, err = run(capsys, "demo", "--headless", "--json", "--no-voice",
                             "--transcript-only")
    assert code == 0, err
    trained = next(r for r in records if r["event"] == "trained")
    assert Path(trained["model"]).is_relative_to(tmp_path)  # it really was used
    assert records[-1]["event"] == "demo_result" and records[-1]["session"] is None
    assert list(tmp_path.iterdir()) == []

    assert main(["demo", "--headless", "--no-voice", "--transcript-only"]) == 0
    out = capsys.readouterr().out
    assert "Cross-user accuracy" in out and "Session folder" not in out
    assert list(tmp_path.iterdir()) == []
