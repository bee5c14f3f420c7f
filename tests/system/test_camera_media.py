"""Real MediaPipe pose on real photographs and a real video (tests/data/media, see its README).

Standing people give a standing skeleton (head above hips above knees above feet, straight
knees and hips, bone lengths of a person); sitting people give bent hips and knees; the
video gives a skeleton on nearly every picture; a mirrored picture read with ``mirror=True``
gives the same person as the original; a camera slower than its pictures drops, not queues;
the head's yaw estimated from the face landmarks reads people looking to their right, their
mirror images looking left, and people looking ahead as such.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import require

from poseapp.cli import main
from poseapp.formats.jsonl import FrameReader, read_batch
from poseapp.skeleton import JOINT_INDEX as J

MEDIA = Path(__file__).resolve().parents[1] / "data" / "media"
STANDING = ["COCO_val2014_000000000338.jpg", "COCO_val2014_000000000569.jpg"]
SITTING = [
    "COCO_val2014_000000000241.jpg", "COCO_val2014_000000000328.jpg",
    "COCO_val2014_000000000536.jpg",
]
VIDEO = MEDIA / "street-60.mp4"
VIDEO_FRAMES = 60


def _mediapipe_present() -> bool:
    try:
        from poseapp.sources.camera import require_mediapipe

        require_mediapipe()
    except Exception:
        return False
    return True


@pytest.fixture(scope="module")
def camera():
    require(_mediapipe_present(), "MediaPipe is not installed (pip install -e '.[camera]')")
    from poseapp.sources import camera

    return camera


def angle(pos: np.ndarray, a: str, b: str, c: str) -> float:
    """Angle at joint b, degrees (180 = straight)."""
    u, v = pos[J[a]] - pos[J[b]], pos[J[c]] - pos[J[b]]
    return float(np.degrees(np.arccos(u @ v / np.linalg.norm(u) / np.linalg.norm(v))))


def bend(pos: np.ndarray) -> tuple[float, float]:
    """(mean knee angle, mean hip angle between the trunk and the thigh), degrees."""
    knee = (angle(pos, "left_hip", "left_knee", "left_foot")
            + angle(pos, "right_hip", "right_knee", "right_foot")) / 2
    hip = (angle(pos, "left_shoulder", "left_hip", "left_knee")
           + angle(pos, "right_shoulder", "right_hip", "right_knee")) / 2
    return knee, hip


def length(pos: np.ndarray, a: str, b: str) -> float:
    return float(np.linalg.norm(pos[J[a]] - pos[J[b]]))


@pytest.mark.parametrize("name", STANDING)
def test_standing_people_give_a_standing_skeleton(camera, name):
    result = camera.estimate_image(MEDIA / name)
    assert result is not None, f"nobody found in {name}"
    pos, conf = result
    assert pos.shape == (15, 3) and conf.shape == (15,)
    assert ((conf >= 0) & (conf <= 1)).all() and conf[J["torso"]] > 0.5
    y = pos[:, 1]
    hips = (y[J["left_hip"]] + y[J["right_hip"]]) / 2
    knees = (y[J["left_knee"]] + y[J["right_knee"]]) / 2
    feet = (y[J["left_foot"]] + y[J["right_foot"]]) / 2
    assert y[J["head"]] > y[J["neck"]] > y[J["torso"]] > hips > knees > feet
    assert 1.2 < y[J["head"]] - feet < 2.1  # a person's height less the top of the head
    knee, hip = bend(pos)
    assert knee > 140 and hip > 140, (knee, hip)
    for a, b, low, high in (
        ("left_shoulder", "right_shoulder", 0.2, 0.55), ("left_hip", "right_hip", 0.12, 0.45),
        ("left_shoulder", "left_elbow", 0.18, 0.45), ("right_shoulder", "right_elbow", 0.18, 0.45),
        ("left_hip", "left_knee", 0.28, 0.6), ("right_hip", "right_knee", 0.28, 0.6),
        ("left_knee", "left_foot", 0.28, 0.6), ("right_knee", "right_foot", 0.28, 0.6),
    ):
        assert low < length(pos, a, b) < high, (a, b, length(pos, a, b))
    assert 0.5 < pos[J["torso"], 2] < 15  # somewhere in front of the camera


@pytest.mark.parametrize("name", SITTING)
def test_sitting_people_give_bent_hips_and_knees(camera, name):
    result = camera.estimate_image(MEDIA / name)
    assert result is not None, f"nobody found in {name}"
    pos, _ = result
    knee, hip = bend(pos)
    assert knee < 140 and hip < 130, (knee, hip)
    assert pos[J["head"], 1] > pos[J["torso"], 1]


def test_sitting_and_standing_are_told_apart(camera):
    standing = [bend(camera.estimate_image(MEDIA / n)[0]) for n in STANDING]
    sitting = [bend(camera.estimate_image(MEDIA / n)[0]) for n in SITTING]
    assert min(k + h for k, h in standing) > max(k + h for k, h in sitting) + 60


def test_mirrored_picture_with_mirror_gives_the_same_person(camera):
    import cv2

    from poseapp.formats.cad60 import SWAP_SIDES

    picture = cv2.imread(str(MEDIA / SITTING[0]))  # a large person facing the camera
    flipped = cv2.flip(picture, 1)  # what a selfie view shows
    pos, _ = camera.estimate_image(picture)
    same, _ = camera.estimate_image(flipped, mirror=True)
    raw, _ = camera.estimate_image(flipped)
    body = pos - pos[J["torso"]]
    # Un-mirrored: every joint where it was (up to the model's noise), on the same side.
    assert np.abs((same - same[J["torso"]]) - body).max() < 0.12
    assert abs(same[J["torso"], 0] - pos[J["torso"], 0]) < 0.1
    # Without --mirror it is the mirror-image person: x negated, left and right exchanged.
    assert abs(raw[J["torso"], 0] + pos[J["torso"], 0]) < 0.1
    reflected = (raw - raw[J["torso"]]) * (-1, 1, 1)
    swapped_error = np.linalg.norm(reflected[SWAP_SIDES] - body, axis=1).mean()
    unswapped_error = np.linalg.norm(reflected - body, axis=1).mean()
    assert swapped_error < 0.08 and unswapped_error > 2 * swapped_error


def test_video_gives_skeletons_on_nearly_every_picture(camera):
    source = camera.open_video(VIDEO)
    frames = list(source)
    assert len(frames) == VIDEO_FRAMES
    assert source.stats.found >= 0.95 * VIDEO_FRAMES
    assert source.stats.dropped == 0  # a file is read in full: nothing dropped
    t = np.array([f.t for f in frames])
    assert np.allclose(np.diff(t), 1 / 50)  # the file's own clock (50 pictures/s)
    tracked = [f for f in frames if f.tracked]
    heights = np.array([f.pos[J["head"], 1] - f.pos[J["left_foot"], 1] for f in tracked])
    assert (heights > 1.0).all() and heights.std() < 0.1  # one standing person throughout
    # The person stands with their back to the camera: their left on the camera's left.
    assert np.mean([f.pos[J["left_shoulder"], 0] < f.pos[J["right_shoulder"], 0]
                    for f in tracked]) > 0.9
    # ... so their face is not seen: no head yaw is read (the head's confidence is 0).
    assert np.mean([f.conf[J["head"]] == 0.0 for f in tracked]) > 0.9


def test_convert_video_writes_the_skeletons(camera, tmp_path, capsys):
    out = tmp_path / "street.jsonl"
    assert main(["convert", "video", str(VIDEO), "-o", str(out), "--label", "STAND"]) == 0
    captured = capsys.readouterr()
    assert "one person" in captured.err
    assert f"wrote {VIDEO_FRAMES} frames" in captured.out
    batch, skipped = read_batch(out)
    assert skipped == [] and len(batch) == VIDEO_FRAMES
    assert batch.tracked.sum() >= 0.95 * VIDEO_FRAMES
    assert set(batch.labels) == {"STAND"}
    header = FrameReader(out).header
    sensor = header["sensor"]
    assert sensor["kind"] == "mediapipe-pose" and sensor["people"] == 1
    assert sensor["gives_orientations"] is True and "face landmarks" in sensor["orientations"]
    assert batch.has_orient[batch.tracked].all()  # estimated orientations, written and read
    assert not batch.has_orient[~batch.tracked].any()  # nobody found: no orientations
    assert main(["frames", "info", str(out)]) == 0
    assert f"frames:    {VIDEO_FRAMES}" in capsys.readouterr().out


def test_convert_video_refuses_bad_input_in_one_line(camera, tmp_path, capfd):
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"not a video at all" * 100)
    for argv, words in (
        (["convert", "video", str(junk), "-o", str(tmp_path / "a.jsonl")], "cannot read"),
        (["convert", "video", str(tmp_path / "none.mp4"), "-o", str(tmp_path / "b.jsonl")],
         "no such video"),
        (["convert", "video", str(VIDEO), "-o", str(tmp_path / "c.txt")], "must end in .jsonl"),
    ):
        assert main(argv) == 2
        err = capfd.readouterr().err
        assert err.startswith("poseapp: ") and err.count("\n") == 1 and words in err, err


def test_slow_estimation_drops_old_pictures_instead_of_queueing(camera):
    # The video played as a live camera at 4x its rate (200 pictures/s): estimation (tens of
    # ms a picture here) cannot keep up, so the newest picture wins and the rest are dropped.
    source = camera.CameraSource(str(VIDEO), pace=200.0)
    frames = list(source)
    stats = source.stats
    assert stats.received == VIDEO_FRAMES - 1  # the first picture warmed the estimator up
    assert stats.dropped > 0 and stats.processed == len(frames)
    assert stats.processed + stats.dropped == stats.received
    t = [f.t for f in frames]
    assert t == sorted(t)
    assert "dropped" in stats.line()


def test_unopenable_camera_is_a_one_line_device_error(camera):
    from poseapp.errors import DeviceUnavailable

    with pytest.raises(DeviceUnavailable, match="cannot open camera 97"):
        camera.open_camera(97)


def test_without_the_extra_one_line_says_how_to_install(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "mediapipe", None)  # as if it were not installed
    for name in list(sys.modules):
        if name.startswith("mediapipe."):
            monkeypatch.delitem(sys.modules, name)
    assert main(["convert", "video", str(VIDEO), "-o", str(tmp_path / "v.jsonl")]) == 2
    err = capsys.readouterr().err
    assert err == "poseapp: camera and video input need the camera extra: " \
        "pip install 'poseapp[camera]'\n"


def test_frames_info_reads_a_video_source(camera, capsys):
    assert main(["frames", "info", f"video:{VIDEO}"]) == 0
    out = capsys.readouterr().out
    assert f"frames:    {VIDEO_FRAMES} (tracked" in out and "rate:      50.00" in out


def test_recognize_a_video_with_a_model_taught_on_the_simulator(camera, tmp_path, capsys):
    import json

    from poseapp.formats.jsonl import FrameWriter
    from poseapp.session.script import iter_script_frames, load_script
    from poseapp.speech.transcript import write_transcript

    script = load_script(MEDIA.parent / "es-quick.script")
    frames = tmp_path / "frames.jsonl"
    with FrameWriter(frames) as writer:
        for frame in iter_script_frames(script):
            writer.write(frame, flush=False)
    write_transcript(tmp_path / "speech.tsv", script.transcript())
    assert main(["teach", "--headless", "--frames", str(frames), "--transcript",
                 str(tmp_path / "speech.tsv"), "-o", str(tmp_path / "s")]) == 0
    capsys.readouterr()
    model = str(tmp_path / "s" / "model.json")
    assert main(["recognize", "--headless", "--model", model, "--video", str(VIDEO),
                 "--no-voice", "--no-reject-untaught"]) == 0
    out, err = capsys.readouterr()
    assert "one person" in err
    records = [json.loads(line) for line in out.splitlines()]
    poses = [r for r in records if r["event"] == "pose"]
    # The person in the street stands throughout: every announcement is a standing pose.
    assert poses and all(r["label"].startswith("STAND_") for r in poses)
    summary = records[-1]
    assert summary["event"] == "summary" and summary["frames"] == VIDEO_FRAMES
    # By default frames far from every taught pose are none of them: this walker's chest is
    # turned some 130 degrees from the sensor, which no taught pose (forward, turned left
    # 75 degrees, seated) is; nothing seated is announced either way.
    assert main(["recognize", "--headless", "--model", model, "--video", str(VIDEO),
                 "--no-voice"]) == 0
    records = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    labels = {r["label"] for r in records if r["event"] == "pose"}
    assert labels and all(label == "UNKNOWN" or label.startswith("STAND_") for label in labels)


def test_teach_with_a_missing_camera_says_so_in_one_line(camera, tmp_path, capfd):
    # capfd: OpenCV writes to file descriptor 2 directly; nothing of it may show.
    code = main(["teach", "--headless", "--camera", "97", "--transcript", str(tmp_path / "t"),
                 "-o", str(tmp_path / "s")])
    err = capfd.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "cannot open camera 97" in err, err


async def test_tui_says_one_person_and_shows_the_dropped_pictures(camera):
    import time

    from textual.widgets import Static

    from poseapp.learning.tree import PoseModel
    from poseapp.sim.people import Person
    from poseapp.sim.recordings import simulate_batch
    from poseapp.tui.app import recognize_app, recognize_driver
    from poseapp.tui.widgets import UserPanel

    labels = ["STAND_TURNED_LEFT", "STAND_TURNED_FORWARD", "SIT_LOOKING_RIGHT"]
    batch = simulate_batch([Person(1.72, seed=1)], labels, seconds_per_pose=4, seed=1)
    model = PoseModel(feature_set="body", ccp_alpha=0.0).fit(batch)
    # 30 pictures/s for 2 s: long enough for the tracker to announce (0.4 s dwell).
    source = camera.CameraSource(str(VIDEO), pace=30.0)
    driver = recognize_driver(model, source, manual_clock=True)
    # One clock for the pictures' stamps and the session (as poseapp.clock gives a real
    # session): the test's manual clock, so the machine's load cannot age the frames.
    source.clock = driver.clock
    app = recognize_app(driver)
    try:
        async with app.run_test(size=(120, 40)) as pilot:
            # The camera starts once the screen is up: started before, its 2 s of pictures
            # could all be over while a loaded machine was still starting the app (every
            # one stamped at session time 0: no pose).
            source.start()
            deadline = time.monotonic() + 60
            started = time.monotonic()
            while not source.done:
                assert time.monotonic() < deadline, "the camera source did not finish"
                # The pictures come in real time (30/s): the session's clock follows the
                # wall clock while they play (advancing a fixed 0.1 s a turn made the 2 s
                # video last 0.7 s of session time when a loaded machine turned slowly, too
                # short for the tracker to announce), and stops once they end (a real clock
                # would go on and forget the person: "tracking lost" with nothing missed).
                behind = time.monotonic() - started - driver.clock.now()
                if behind > 0:
                    driver.advance(behind)
                await pilot.pause(0.05)
            driver.advance(0.1)

            def shown_a_pose() -> bool:  # the screen has taken the session's last records
                panels = list(app.screen.query(UserPanel))
                return bool(panels) and (panels[0].label is not None or panels[0].lost)

            while not shown_a_pose():  # (slower on a loaded machine: a condition, no delay)
                assert time.monotonic() < deadline, "no pose reached the person's panel"
                await pilot.pause(0.05)
            await pilot.pause()
            assert "tracks one person" in str(app.screen.query_one("#notice").render())
            # (the status line wraps to the screen's width: its words, joined again)
            status = " ".join(str(app.screen.query_one("#body-pose", Static).render()).split())
            assert "dropped" in status and f"{source.stats.dropped} dropped" in status
            panels = list(app.screen.query(UserPanel))
            assert [p.user for p in panels] == [1]
            # standing, or (this walker's chest is turned ~130 degrees from the sensor,
            # unlike any taught pose) "none of the taught poses"; never seated
            label = panels[0].label
            assert label is None or label == "UNKNOWN" or label.startswith("STAND_")
            shown = panels[0].describe().plain
            if panels[0].lost:  # only after a picture where MediaPipe found nobody
                assert source.stats.missed > 0 and "tracking lost" in shown
            elif label == "UNKNOWN":
                assert "none of the taught poses" in shown
    finally:
        source.close()


# Head yaw from the face landmarks (poseapp.sources.headpose). By eye: in 328 the cadet on the
# right turns his head to his right, resting it on his hand, chest to the camera; in 241 the
# standing man (not the one on the sofa MediaPipe picks from the whole picture) looks to his
# right; 459 (a man in a suit), the other two cadets of 328 and the woman in the armchair of
# 536 look at the camera. Boxes: (left, top, right, bottom) pixels of the stored photo.
LOOKING_RIGHT = {"cadet": ("COCO_val2014_000000000328.jpg", (400, 0, 640, 491)),
                 "standing": ("COCO_val2014_000000000241.jpg", (110, 0, 350, 640))}
LOOKING_AHEAD = {"suit": ("COCO_val2014_000000000459.jpg", None),
                 "cadet-left": ("COCO_val2014_000000000328.jpg", (0, 40, 280, 491)),
                 "cadet-middle": ("COCO_val2014_000000000328.jpg", (210, 60, 420, 491)),
                 "armchair": ("COCO_val2014_000000000536.jpg", (280, 100, 448, 336))}


def _picture(name: str, box: tuple[int, int, int, int] | None, flip: bool) -> np.ndarray:
    import cv2

    picture = cv2.imread(str(MEDIA / name))
    if box is not None:
        picture = picture[box[1]:box[3], box[0]:box[2]]
    return cv2.flip(picture, 1) if flip else picture


def _head_turn(camera, picture: np.ndarray) -> tuple[float, float]:
    """(estimated head yaw in degrees, the ``head_turn`` feature of its frame)."""
    from poseapp.learning.features import compute_frame_features, feature_names

    pose = camera.estimate_pose(picture)
    assert pose is not None, "nobody found"
    frame = camera.make_frame(0.0, pose)
    value = compute_frame_features("body", frame)[feature_names("body").index("head_turn")]
    return pose.head_yaw, float(value)


@pytest.mark.parametrize("who", sorted(LOOKING_RIGHT))
def test_a_head_turned_right_reads_right_and_its_mirror_image_left(camera, who):
    name, box = LOOKING_RIGHT[who]
    yaw, turn = _head_turn(camera, _picture(name, box, flip=False))
    mirrored_yaw, mirrored_turn = _head_turn(camera, _picture(name, box, flip=True))
    # + = the person's left. MediaPipe reads these turns (some 30-45 degrees by eye) at
    # 16-24 degrees; people looking ahead read within 11 (the next test).
    assert -35.0 < yaw < -14.0 and 14.0 < mirrored_yaw < 35.0, (yaw, mirrored_yaw)
    assert turn < -0.45 and mirrored_turn > 0.45, (turn, mirrored_turn)  # the feature agrees


@pytest.mark.parametrize("who", sorted(LOOKING_AHEAD))
def test_a_head_looking_ahead_reads_ahead_in_the_picture_and_its_mirror_image(camera, who):
    name, box = LOOKING_AHEAD[who]
    for flip in (False, True):
        yaw, turn = _head_turn(camera, _picture(name, box, flip))
        assert abs(yaw) < 12.5 and abs(turn) < 0.42, (flip, yaw, turn)


def test_every_camera_frame_follows_nites_convention(camera):
    from poseapp.learning.conventions import check_convention
    from poseapp.skeleton import FrameBatch

    batch = FrameBatch.from_frames(list(camera.open_video(VIDEO)))
    verdict = check_convention(batch)
    # the estimated orientations agree with the bones the positions show (1 = perfectly)
    assert verdict.convention == "nite" and verdict.agreement["nite"] > 0.95, verdict
