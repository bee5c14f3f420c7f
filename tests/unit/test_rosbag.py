"""`poseapp convert rosbag` on real bags written by rosbags itself (ROS 1 files, ROS 2 folders).

The publishers are re-enacted as their C++ sources do it, independently of the importer:
pi_tracker sends NITE's raw numbers / 1000 with NITE's names; openni_tracker sends
``change_frame * ((-X, Y, Z) / 1000, (qx, -qy, -qz, qw))`` with ``change_frame`` the rotation
``setEulerZYX(1.5708, 0, 1.5708)`` and NITE's LEFT_* joints named right_* (and the reverse).
The NITE skeleton is a person facing the sensor in NITE's mirrored mode (their right side at
larger X, as measured in the real CAD-60 recordings), left arm raised sideways.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from conftest import require
from scipy.spatial.transform import Rotation

from poseapp.cli import main
from poseapp.formats.jsonl import read_batch
from poseapp.formats.rosbag import typestore
from poseapp.skeleton import JOINT_INDEX as J
from poseapp.skeleton import JOINTS

try:
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import Writer as Writer2
except ImportError:  # the rosbag extra is missing: skipped (failed under POSEAPP_REQUIRE_ALL)
    Writer1 = Writer2 = None


@pytest.fixture(autouse=True)
def _rosbags_installed():
    require(Writer1 is not None, "rosbags is not installed (pip install -e '.[rosbag]')")


#: NITE joint -> raw position in millimetres (mirrored mode: the person's right at larger X).
NITE_MM = {
    "HEAD": (0, 650, 2500), "NECK": (0, 420, 2500), "TORSO": (0, 150, 2500),
    "LEFT_SHOULDER": (-180, 420, 2500), "LEFT_ELBOW": (-440, 440, 2480),
    "LEFT_HAND": (-700, 460, 2460),
    "RIGHT_SHOULDER": (180, 420, 2500), "RIGHT_ELBOW": (200, 150, 2520),
    "RIGHT_HAND": (210, -90, 2530),
    "LEFT_HIP": (-100, -100, 2500), "LEFT_KNEE": (-110, -540, 2490),
    "LEFT_FOOT": (-120, -960, 2520),
    "RIGHT_HIP": (100, -100, 2500), "RIGHT_KNEE": (110, -540, 2490),
    "RIGHT_FOOT": (120, -960, 2520),
}
NITE = list(NITE_MM)
#: pi_tracker names each NITE joint as it is; openni_tracker exchanges the sides.
PI_NAME = {n: n.lower() for n in NITE}
TF_NAME = {n: n.lower().replace("left", "R").replace("right", "left").replace("R", "right")
           for n in NITE}
N_FRAMES = 6
OPENNI_R = Rotation.from_euler("ZYX", [1.5708, 0, 1.5708])


def nite_quats(frame: int) -> dict[str, np.ndarray]:
    """A distinct raw NITE orientation per joint and frame (x, y, z, w)."""
    rng = np.random.default_rng(100 + frame)
    return {n: Rotation.from_rotvec(rng.normal(scale=0.6, size=3)).as_quat() for n in NITE}


def nite_mm(frame: int) -> dict[str, np.ndarray]:
    """The raw skeleton, walking 2 cm a frame towards NITE's +X."""
    return {n: np.array(v, float) + (20.0 * frame, 0, 0) for n, v in NITE_MM.items()}


def expected(frame: int) -> tuple[np.ndarray, np.ndarray]:
    """poseapp positions and orientations, from the CAD-60 convention (mirror x, keep names)."""
    pos = np.zeros((15, 3))
    quat = np.zeros((15, 4))
    raw, q = nite_mm(frame), nite_quats(frame)
    for n in NITE:
        j = J[n.lower()]
        pos[j] = (-raw[n][0] / 1000, raw[n][1] / 1000, raw[n][2] / 1000)
        quat[j] = (q[n][0], -q[n][1], -q[n][2], q[n][3])
    return pos, quat


def same_rotation(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.all(np.abs(np.abs(np.sum(a * b, axis=-1)) - 1) < 2e-4))


def header(store, ros2: bool, t: float, frame_id: str):
    Time = store.types["builtin_interfaces/msg/Time"]
    Header = store.types["std_msgs/msg/Header"]
    stamp = Time(sec=int(t), nanosec=int(round((t % 1) * 1e9))) if ros2 else Time(
        sec=int(t), nanosec=int(round((t % 1) * 1e9)))
    if ros2:
        return Header(stamp=stamp, frame_id=frame_id)
    return Header(seq=0, stamp=stamp, frame_id=frame_id)


def skeleton_msgs(store, ros2: bool, msgtype: str = "pi_tracker/msg/Skeleton", user: int = 1):
    Vector3 = store.types["geometry_msgs/msg/Vector3"]
    Quaternion = store.types["geometry_msgs/msg/Quaternion"]
    Skeleton = store.types[msgtype]
    for f in range(N_FRAMES):
        t = 1000.0 + f / 30
        raw, q = nite_mm(f), nite_quats(f)
        yield int(t * 1e9), Skeleton(
            header=header(store, ros2, t, "openni_depth_frame"),
            user_id=user,
            name=[PI_NAME[n] for n in NITE],
            confidence=np.full(15, 1.0, dtype=np.float32),
            position=[Vector3(x=v[0] / 1000, y=v[1] / 1000, z=v[2] / 1000)
                      for v in (raw[n] for n in NITE)],
            orientation=[Quaternion(x=a[0], y=a[1], z=a[2], w=a[3]) for a in (q[n] for n in NITE)],
        )


def tf_msgs(store, ros2: bool, users=(1, 2), names=None):
    """openni_tracker: one TFMessage per joint transform, plus unrelated transforms."""
    Vector3 = store.types["geometry_msgs/msg/Vector3"]
    Quaternion = store.types["geometry_msgs/msg/Quaternion"]
    Transform = store.types["geometry_msgs/msg/Transform"]
    Stamped = store.types["geometry_msgs/msg/TransformStamped"]
    TF = store.types["tf2_msgs/msg/TFMessage"]
    for f in range(N_FRAMES):
        raw, q = nite_mm(f), nite_quats(f)
        for k, user in enumerate(users):
            for i, n in enumerate(NITE):
                t = 1000.0 + f / 30 + k * 0.002 + i * 1e-4
                p = np.array([-raw[n][0], raw[n][1], raw[n][2]]) / 1000 + (0, 0, k)
                rot = OPENNI_R * Rotation.from_quat([q[n][0], -q[n][1], -q[n][2], q[n][3]])
                o, qo = OPENNI_R.apply(p), rot.as_quat()
                transforms = [Stamped(
                    header=header(store, ros2, t, "/openni_depth_frame"),
                    child_frame_id=f"{(names or TF_NAME)[n]}_{user}",
                    transform=Transform(translation=Vector3(x=o[0], y=o[1], z=o[2]),
                                        rotation=Quaternion(x=qo[0], y=qo[1], z=qo[2], w=qo[3])),
                )]
                if i == 0:  # a robot's own transform in the same stream: ignored
                    transforms.append(Stamped(
                        header=header(store, ros2, t, "base_link"), child_frame_id="camera_link",
                        transform=Transform(translation=Vector3(x=0.1, y=0, z=1.0),
                                            rotation=Quaternion(x=0, y=0, z=0, w=1)),
                    ))
                yield int(t * 1e9), TF(transforms=transforms)


def write_bag(path, topic: str, msgtype: str, messages, ros2: bool) -> None:
    store = typestore(ros2=ros2)
    if ros2:
        with Writer2(path, version=9) as writer:
            conn = writer.add_connection(topic, msgtype, typestore=store)
            for ts, msg in messages(store, True):
                writer.write(conn, ts, store.serialize_cdr(msg, msgtype))
    else:
        with Writer1(path) as writer:
            conn = writer.add_connection(topic, msgtype, typestore=store)
            for ts, msg in messages(store, False):
                writer.write(conn, ts, store.serialize_ros1(msg, msgtype))


def convert(bag, out, *extra: str) -> int:
    return main(["convert", "rosbag", str(bag), "-o", str(out), *extra])


def test_skeleton_definition_matches_the_published_md5():
    # skeleton_markers' generated code gives this md5 for its Skeleton message.
    assert typestore().generate_msgdef("skeleton_markers/msg/Skeleton")[1] == (
        "34722af981b6a61700ff31df5a97c2e0"
    )


@pytest.mark.parametrize("ros2", [False, True], ids=["ros1-bag", "ros2-folder"])
@pytest.mark.parametrize("msgtype", ["pi_tracker/msg/Skeleton", "skeleton_markers/msg/Skeleton"])
def test_pi_tracker_skeleton_round_trip(tmp_path, capsys, ros2, msgtype):
    bag = tmp_path / ("bag2" if ros2 else "pi.bag")
    write_bag(bag, "/skeleton", msgtype, lambda s, r: skeleton_msgs(s, r, msgtype, user=3), ros2)
    out = tmp_path / "out.jsonl"
    assert convert(bag, out) == 0
    assert f"wrote {N_FRAMES} frames of 1 user(s) from /skeleton" in capsys.readouterr().out
    batch, skipped = read_batch(out)
    assert skipped == [] and len(batch) == N_FRAMES
    assert set(batch.user) == {3}
    assert np.allclose(batch.t, np.arange(N_FRAMES) / 30, atol=1e-4)
    for f in range(N_FRAMES):
        pos, quat = expected(f)
        assert np.allclose(batch.pos[f], pos, atol=1e-4)
        assert same_rotation(batch.orient[f], quat)
    first = batch.pos[0]
    # Facing the sensor: the person's left at larger x (the sensor's right), head up, 2.5 m away.
    assert first[J["left_shoulder"], 0] > first[J["right_shoulder"], 0]
    assert first[J["left_hand"], 0] > 0.6  # the raised left arm
    assert first[J["head"], 1] > first[J["torso"], 1] > first[J["left_foot"], 1]
    assert np.allclose(first[:, 2], 2.5, atol=0.05)
    # Walking towards NITE's +X is walking to poseapp's -x.
    assert batch.pos[-1, J["torso"], 0] < batch.pos[0, J["torso"], 0]


@pytest.mark.parametrize("ros2", [False, True], ids=["ros1-bag", "ros2-folder"])
def test_openni_tracker_tf_gives_the_same_skeletons(tmp_path, capsys, ros2):
    bag = tmp_path / ("tf2" if ros2 else "tf.bag")
    write_bag(bag, "/tf", "tf2_msgs/msg/TFMessage", tf_msgs, ros2)
    out = tmp_path / "out.jsonl.gz"
    assert convert(bag, out) == 0
    assert "2 user(s) from /tf (tf)" in capsys.readouterr().out
    batch, skipped = read_batch(out)
    assert skipped == []
    for user, dz in ((1, 0.0), (2, 1.0)):
        mine = batch.select(batch.user == user)
        assert len(mine) == N_FRAMES
        for f in range(N_FRAMES):
            pos, quat = expected(f)
            assert np.allclose(mine.pos[f], pos + (0, 0, dz), atol=1e-4), JOINTS
            assert same_rotation(mine.orient[f], quat)


def test_tf_names_of_early_openni_tracker_releases(tmp_path):
    """Early releases published NITE's names unchanged: --tf-names nite reads them."""
    bag = tmp_path / "early.bag"
    write_bag(bag, "/tf", "tf2_msgs/msg/TFMessage",
              lambda store, ros2: tf_msgs(store, ros2, names=PI_NAME), False)
    assert convert(bag, tmp_path / "a.jsonl", "--tf-names", "nite") == 0
    assert convert(bag, tmp_path / "b.jsonl") == 0
    right, _ = read_batch(tmp_path / "a.jsonl")
    wrong, _ = read_batch(tmp_path / "b.jsonl")
    pos, _ = expected(0)
    assert np.allclose(right.select(right.user == 1).pos[0], pos, atol=1e-4)
    assert not np.allclose(wrong.select(wrong.user == 1).pos[0], pos, atol=1e-2)


def test_incomplete_tf_skeletons_are_counted_not_fatal(tmp_path, capsys):
    def some(store, ros2):
        for k, (ts, msg) in enumerate(tf_msgs(store, ros2, users=(1,))):
            if k != 20:  # frame 1 loses one joint transform
                yield ts, msg

    bag = tmp_path / "gap.bag"
    write_bag(bag, "/tf", "tf2_msgs/msg/TFMessage", some, False)
    assert convert(bag, tmp_path / "o.jsonl") == 0
    captured = capsys.readouterr()
    assert f"wrote {N_FRAMES - 1} frames" in captured.out
    assert "1 incomplete /tf skeletons" in captured.err


def test_topic_option_and_labels(tmp_path, capsys):
    bag = tmp_path / "pi.bag"
    write_bag(bag, "/people/skeleton", "pi_tracker/msg/Skeleton", skeleton_msgs, False)
    out = tmp_path / "o.jsonl"
    assert convert(bag, out, "--topic", "/people/skeleton", "--label", "STAND") == 0
    batch, _ = read_batch(out)
    assert list(batch.labels) == ["STAND"] * N_FRAMES
    assert convert(bag, tmp_path / "p.jsonl", "--topic", "/skeleton") == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "no topic /skeleton (topics: /people/skeleton)" in err


def test_bad_bags_give_one_line(tmp_path, capsys):
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"this is not a bag\n" * 10)
    real = tmp_path / "real.bag"
    write_bag(real, "/skeleton", "pi_tracker/msg/Skeleton", skeleton_msgs, False)
    cut = tmp_path / "cut.bag"
    cut.write_bytes(real.read_bytes()[: len(real.read_bytes()) // 2])
    empty_dir = tmp_path / "nobag"
    empty_dir.mkdir()
    other = tmp_path / "other.bag"
    with Writer1(other) as writer:
        store = typestore()
        conn = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        msg = store.types["std_msgs/msg/String"](data="hi")
        writer.write(conn, 1, store.serialize_ros1(msg, "std_msgs/msg/String"))
    for bag, words in (
        (junk, "cannot read"), (cut, "cannot read"), (empty_dir, "cannot read"),
        (tmp_path / "missing.bag", "no such bag"), (other, "no skeleton topic"),
    ):
        assert convert(bag, tmp_path / "x.jsonl") == 2, bag
        err = capsys.readouterr().err
        assert err.startswith("poseapp: ") and err.count("\n") == 1, err
        assert words in err, err
        assert not (tmp_path / "x.jsonl").exists()


@pytest.mark.parametrize("kind", ["ros1", "ros2"])
def test_damaged_bags_are_read_or_refused_in_one_line(tmp_path, kind):
    """Truncated and byte-flipped copies of a real bag: frames or an InputError, nothing else."""
    from poseapp.errors import InputError
    from poseapp.formats.rosbag import read_rosbag

    ros2 = kind == "ros2"
    bag = tmp_path / ("good" if ros2 else "good.bag")
    write_bag(bag, "/skeleton", "pi_tracker/msg/Skeleton", skeleton_msgs, ros2)
    target = next(bag.glob("*.db3")) if ros2 else bag
    data = target.read_bytes()
    rng = np.random.default_rng(11)
    outcomes = {"read": 0, "refused": 0}
    for case in range(int(os.environ.get("ROSBAG_FUZZ_CASES", "40"))):  # 400 passed too
        damaged = bytearray(data)
        if case % 2:
            damaged = damaged[: int(rng.integers(0, len(data)))]
        else:
            for at in rng.integers(0, len(data), size=int(rng.integers(1, 20))):
                damaged[at] = int(rng.integers(0, 256))
        copy = tmp_path / f"case{case}"
        if ros2:
            copy.mkdir()
            (copy / "metadata.yaml").write_bytes((bag / "metadata.yaml").read_bytes())
            (copy / target.name).write_bytes(bytes(damaged))
        else:
            copy = copy.with_suffix(".bag")
            copy.write_bytes(bytes(damaged))
        try:
            result = read_rosbag(copy)
        except InputError as exc:
            assert "\n" not in str(exc)
            outcomes["refused"] += 1
        else:
            assert len(result.frames) <= N_FRAMES
            outcomes["read"] += 1
    assert outcomes["refused"] > 0
