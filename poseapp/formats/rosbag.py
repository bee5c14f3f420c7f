"""Import skeletons from ROS bags with the ``rosbags`` library (``poseapp[rosbag]``; no ROS install).

ROS 1 ``.bag`` files and ROS 2 bag folders, read with ``rosbags.highlevel.AnyReader``. Two
publishers are understood, both running OpenNI/NITE:

- pi_tracker's ``/skeleton`` (``pi_tracker/Skeleton``, later ``skeleton_markers/Skeleton``:
  header, user_id, name[], confidence[], position[], orientation[]). Positions are NITE's raw
  numbers in metres and its joint names, orientations the raw NITE matrix as a quaternion.
- openni_tracker's ``/tf``: one transform per joint, child frame ``<joint>_<user>`` under
  ``openni_depth_frame``. openni_tracker publishes ``o = R (-X, Y, Z) / 1000`` with R the
  rotation ``setEulerZYX(pi/2, 0, pi/2)`` (so ``o = (Z, -X, Y) / 1000``, ROS's x forward, y left,
  z up), rotations ``R * (qx, -qy, -qz, qw)``, and names NITE's LEFT_* joints ``right_*`` and the
  reverse (the current release; early ones kept NITE's names: ``tf_names="nite"``).

Both are brought into poseapp's frame with the convention established for CAD-60 (see
``formats.cad60``): NITE in its default mirrored mode has x to the sensor's *left*, and its
names are the person's own sides, so poseapp's position is ``(-X, Y, Z) / 1000`` with NITE's
names and the orientation conjugated by that reflection, ``(qx, -qy, -qz, qw)``. For /tf this
means ``R^-1 o = (o_y, o_z, o_x)``, ``R^-1 q``, and the left/right names exchanged back.

Time: ``t`` is the message's header stamp in seconds, less the first stamp of the topic
(kept in the file header as ``stamp0``). Frames whose time goes backwards for their user,
malformed messages and incomplete /tf skeletons are counted and skipped.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any, Literal

import numpy as np

from poseapp.errors import DeviceUnavailable, InputError
from poseapp.skeleton import JOINT_INDEX, JOINTS, N_JOINTS, Frame

INSTALL_HINT = "ROS bags need the rosbag extra: pip install 'poseapp[rosbag]'"

#: pi_tracker/Skeleton and skeleton_markers/Skeleton, as in their .msg files.
SKELETON_MSG = """\
Header header
int32 user_id
string[] name
float32[] confidence
geometry_msgs/Vector3[] position
geometry_msgs/Quaternion[] orientation
"""
#: tf2_msgs/TFMessage and ROS 1's older tf/tfMessage.
TF_MSG = "geometry_msgs/TransformStamped[] transforms\n"
SKELETON_TYPES = ("pi_tracker/msg/Skeleton", "skeleton_markers/msg/Skeleton")
TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
TF_PARENT = "openni_depth_frame"

#: openni_tracker's frame change: ``setEulerZYX(1.5708, 0, 1.5708)`` (1.5708 as in its source,
#: so the inverse is exact), o = R p = (p_z, p_x, p_y) up to that rounding of pi/2.
TF_EULER_ZYX = (1.5708, 0.0, 1.5708)


@cache
def _tf_rotation() -> tuple[np.ndarray, np.ndarray]:
    """(R as a 3x3 matrix, R^-1 as a quaternion x, y, z, w)."""
    from scipy.spatial.transform import Rotation

    rotation = Rotation.from_euler("ZYX", TF_EULER_ZYX)
    return rotation.as_matrix(), rotation.inv().as_quat()


TfNames = Literal["swapped", "nite"]


def _swap(name: str) -> str:
    if name.startswith("left_"):
        return "right_" + name[5:]
    if name.startswith("right_"):
        return "left_" + name[6:]
    return name


@dataclass
class BagSkeletons:
    """What a bag gave: frames (in order), the topic and kind read, counts of what was skipped."""

    frames: list[Frame]
    topic: str
    kind: str  # "skeleton" or "tf"
    meta: dict[str, Any]
    users: set[int] = field(default_factory=set)
    skipped: int = 0
    skip_reason: str = ""


def typestore(ros2: bool = False) -> Any:
    """A rosbags typestore with the standard messages and both Skeleton types registered."""
    try:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    except ImportError:
        raise DeviceUnavailable(INSTALL_HINT) from None
    store = get_typestore(Stores.ROS2_HUMBLE if ros2 else Stores.ROS1_NOETIC)
    types: dict[str, Any] = {}
    for name in SKELETON_TYPES:
        types.update(get_types_from_msg(SKELETON_MSG, name))
    for name in TF_TYPES:
        if name not in store.types:
            types.update(get_types_from_msg(TF_MSG, name))
    store.register(types)
    return store


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions (x, y, z, w), broadcasting over leading axes."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ], axis=-1)


def _normalised(quats: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(unit quaternions with w >= 0, bool valid); invalid ones become the identity."""
    with np.errstate(over="ignore", invalid="ignore"):
        norm = np.linalg.norm(quats, axis=-1)
    valid = np.isfinite(norm) & (norm > 1e-6)
    out = np.tile(np.array([0.0, 0.0, 0.0, 1.0]), (len(quats), 1))
    out[valid] = quats[valid] / norm[valid, None]
    out[out[:, 3] < 0] *= -1.0
    return out, valid


def skeleton_frame(msg: Any, t: float) -> Frame | None:
    """One pi_tracker Skeleton message -> a poseapp frame (None if it is malformed or empty)."""
    names = list(msg.name)
    n = len(names)
    if n == 0 or not (len(msg.position) == len(msg.orientation) == n):
        return None
    conf_in = np.asarray(msg.confidence, dtype=np.float64)
    if len(conf_in) != n:
        return None
    pos = np.zeros((N_JOINTS, 3))
    orient = np.tile(np.array([0.0, 0.0, 0.0, 1.0]), (N_JOINTS, 1))
    conf = np.zeros(N_JOINTS)
    for i, name in enumerate(names):
        j = JOINT_INDEX.get(name.strip().lstrip("/"))
        if j is None:
            continue
        p, q = msg.position[i], msg.orientation[i]
        pos[j] = (-p.x, p.y, p.z)  # NITE mirrored x -> poseapp x (the sensor's right)
        orient[j] = (q.x, -q.y, -q.z, q.w)  # conjugated by the same reflection
        conf[j] = conf_in[i]
    if not (np.isfinite(pos).all() and np.isfinite(conf).all()):
        return None
    orient, valid = _normalised(orient)
    conf = np.where(valid, np.clip(conf, 0.0, 1.0), 0.0)
    return Frame(t=t, user=int(msg.user_id), pos=pos, orient=orient, conf=conf)


def _tf_child(child: str, tf_names: TfNames) -> tuple[int, int] | None:
    """``left_hand_2`` -> (poseapp joint index, user 2), or None if not an openni joint frame."""
    name, _, user = child.strip().lstrip("/").rpartition("_")
    if not name or not user.isdigit():
        return None
    if tf_names == "swapped":
        name = _swap(name)
    j = JOINT_INDEX.get(name)
    return None if j is None else (j, int(user))


def tf_joint(transform: Any) -> tuple[np.ndarray, np.ndarray]:
    """One openni_tracker transform -> (poseapp position (3,), orientation (4,))."""
    v, r = transform.translation, transform.rotation
    matrix, inverse = _tf_rotation()
    o = np.array([v.x, v.y, v.z])
    q = np.array([r.x, r.y, r.z, r.w])
    return matrix.T @ o, _quat_mul(inverse, q)


class _TfAssembler:
    """Gathers one user's 15 joint transforms (one per message) into frames."""

    def __init__(self) -> None:
        self.partial: dict[int, dict[int, tuple[float, np.ndarray, np.ndarray]]] = {}
        self.incomplete = 0

    def add(self, user: int, joint: int, t: float, pos: np.ndarray,
            quat: np.ndarray) -> Frame | None:
        joints = self.partial.setdefault(user, {})
        if joint in joints:  # a new round began before the last one was complete
            self.incomplete += 1
            joints.clear()
        joints[joint] = (t, pos, quat)
        if len(joints) < N_JOINTS:
            return None
        del self.partial[user]
        t0 = min(v[0] for v in joints.values())
        pos_all = np.stack([joints[j][1] for j in range(N_JOINTS)])
        orient, valid = _normalised(np.stack([joints[j][2] for j in range(N_JOINTS)]))
        if not np.isfinite(pos_all).all():
            self.incomplete += 1
            return None
        conf = np.where(valid, 1.0, 0.5)  # openni_tracker sends only tracked users' joints
        return Frame(t=t0, user=user, pos=pos_all, orient=orient, conf=conf)


def _stamp(msg: Any, fallback_ns: int) -> float:
    header = getattr(msg, "header", None)
    stamp = getattr(header, "stamp", None)
    if stamp is not None:
        sec = getattr(stamp, "sec", None)
        nsec = getattr(stamp, "nanosec", getattr(stamp, "nsec", None))
        if sec is not None and nsec is not None and (sec or nsec):
            return float(sec) + float(nsec) * 1e-9
    return fallback_ns * 1e-9


def _choose(connections: list[Any], topic: str | None) -> tuple[list[Any], str]:
    if topic is not None:
        chosen = [c for c in connections if c.topic == topic]
        if not chosen:
            topics = ", ".join(sorted({c.topic for c in connections})) or "none"
            raise InputError(f"the bag has no topic {topic} (topics: {topics})")
        kind = _kind(chosen[0].msgtype)
        if kind is None:
            raise InputError(
                f"topic {topic} carries {chosen[0].msgtype}, not skeletons "
                f"(expected {', '.join(SKELETON_TYPES + TF_TYPES)})"
            )
        return chosen, kind
    for wanted in ("skeleton", "tf"):
        chosen = [c for c in connections if _kind(c.msgtype) == wanted]
        if chosen:
            first = sorted({c.topic for c in chosen})[0]
            return [c for c in chosen if c.topic == first], wanted
    found = ", ".join(sorted({f"{c.topic} ({c.msgtype})" for c in connections})) or "no topics"
    raise InputError(f"the bag has no skeleton topic (Skeleton or /tf); it has {found}")


def _kind(msgtype: str) -> str | None:
    if msgtype in TF_TYPES:
        return "tf"
    if msgtype.endswith("/Skeleton"):
        return "skeleton"
    return None


def read_rosbag(
    path: str | Path, topic: str | None = None, tf_names: TfNames = "swapped"
) -> BagSkeletons:
    """Every skeleton in a bag as poseapp frames; InputError for a bag that cannot be read."""
    try:
        from rosbags.highlevel import AnyReader, AnyReaderError
    except ImportError:
        raise DeviceUnavailable(INSTALL_HINT) from None
    path = Path(path)
    if not path.exists():
        raise InputError(f"no such bag: {path}")
    try:
        with AnyReader([path], default_typestore=typestore(ros2=path.is_dir())) as reader:
            connections, kind = _choose(list(reader.connections), topic)
            frames, skipped, reason = _read(reader, connections, kind, tf_names)
    except InputError:
        raise
    except (AnyReaderError, *_STORAGE_ERRORS) as exc:
        raise InputError(f"cannot read {path} as a ROS bag: {_reason(exc)}") from None
    except Exception as exc:  # the storage layers' own classes (rosbags, apsw / sqlite, yaml)
        if type(exc).__module__.split(".")[0] in _STORAGE_MODULES:
            raise InputError(f"cannot read {path} as a ROS bag: {_reason(exc)}") from None
        raise
    users = {f.user for f in frames}
    stamp0 = frames[0].t if frames else 0.0
    for frame in frames:
        frame.t = round(frame.t - stamp0, 6)
    meta = {
        "source": f"ROS bag {path.name}, topic {connections[0].topic} ({connections[0].msgtype})",
        "sensor": {"kind": "openni-nite", "gives_orientations": True},
        "sides": "mirror-x",
        "stamp0": stamp0,
    }
    return BagSkeletons(frames, connections[0].topic, kind, meta, users, skipped, reason)


#: What a damaged bag's container raises while it is opened or its chunks are read.
_STORAGE_ERRORS = (OSError, ValueError, KeyError, IndexError, AssertionError, EOFError,
                   struct.error, zlib.error)
_STORAGE_MODULES = {"rosbags", "apsw", "sqlite3", "ruamel", "yaml", "lz4", "zstandard", "mcap"}


def _reason(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return text


def _read(reader: Any, connections: list[Any], kind: str,
          tf_names: TfNames) -> tuple[list[Frame], int, str]:
    frames: list[Frame] = []
    last_t: dict[int, float] = {}
    bad = backwards = 0
    assembler = _TfAssembler()
    for frame in _frames(reader, connections, kind, tf_names, assembler):
        if frame is None:
            bad += 1
            continue
        if frame.t < last_t.get(frame.user, -np.inf):
            backwards += 1
            continue
        last_t[frame.user] = frame.t
        frames.append(frame)
    incomplete = assembler.incomplete + sum(1 for v in assembler.partial.values() if v)
    reasons = []
    if bad:
        reasons.append(f"{bad} malformed")
    if backwards:
        reasons.append(f"{backwards} going back in time")
    if incomplete:
        reasons.append(f"{incomplete} incomplete /tf skeletons")
    return frames, bad + backwards + incomplete, ", ".join(reasons)


def _frames(reader: Any, connections: list[Any], kind: str, tf_names: TfNames,
            assembler: _TfAssembler) -> Iterator[Frame | None]:
    for connection, timestamp, raw in reader.messages(connections=connections):
        try:
            msg = reader.deserialize(raw, connection.msgtype)
        except Exception:  # noqa: BLE001 - a damaged message: counted as malformed, skipped
            yield None
            continue
        if kind == "skeleton":
            yield skeleton_frame(msg, _stamp(msg, timestamp))
            continue
        for transform in msg.transforms:
            if transform.header.frame_id.strip().lstrip("/") != TF_PARENT:
                continue
            joint_user = _tf_child(transform.child_frame_id, tf_names)
            if joint_user is None:
                continue
            pos, quat = tf_joint(transform.transform)
            frame = assembler.add(joint_user[1], joint_user[0], _stamp(transform, timestamp),
                                  pos, quat)
            if frame is not None:
                yield frame


__all__ = [
    "INSTALL_HINT",
    "JOINTS",
    "SKELETON_MSG",
    "BagSkeletons",
    "read_rosbag",
    "skeleton_frame",
    "tf_joint",
    "typestore",
]
