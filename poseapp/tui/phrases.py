"""Words the screens show: pose labels as phrases in the session's language, and a short
glossary of the features a tree tests (from learning/features.py's docstring and
docs/features.md, in a line each).

One interface language per session: the screens speak English
(``poseapp.speech.reasons.INTERFACE_LANGUAGE``), rejection reasons included (they come as
codes, rendered by ``poseapp.speech.reasons``); the poses are shown the way the teacher says
them, in the session's language, with the enum name beside.
"""

from __future__ import annotations

import re

from poseapp.events import UNKNOWN

#: The row for "none of the taught poses" in recognition.
NONE_OF_THEM = "none of the taught poses"

_PREFIXES = ("Estás ", "You are ")


def label_phrase(label: str | None, language: str = "es") -> str:
    """``STAND_TURNED_LEFT`` -> "de pie y girado a la izquierda" (es), "standing and turned
    to the left" (en), "서서 왼쪽으로 돌아 있어요" (ko); the teller's wording without "you are"."""
    if label is None:
        return ""
    if label == UNKNOWN:
        return NONE_OF_THEM
    from poseapp.live.teller import sentence

    try:
        text = sentence(label, language)
    except (ValueError, KeyError):
        return label
    for prefix in _PREFIXES:
        if text.startswith(prefix):
            return text[len(prefix):]
    return text


# -- the glossary -------------------------------------------------------------------------

_SCALARS = {  # the body set's named columns (poseapp/learning/features.py)
    "torso_yaw": "where the chest faces, in degrees from the line of sight to the sensor "
                 "(0 = facing it, + = turned to the person's left)",
    "shoulder_twist": "how far the shoulders are turned against the hips, in degrees",
    "head_turn": "how far the head is turned from the chest, -1 to 1 (1 = 45 degrees or more "
                 "to the person's left; needs joint orientations)",
    "torso_pitch": "how far the upper body leans forward, in degrees",
    "raised_hand_height_rel_shoulder": "height of the higher hand above its shoulder, in body "
                                       "sizes (the raised arm is the pointing one)",
    "raised_arm_yaw_rel_torso": "where the raised arm points, degrees from the chest's "
                                "forward direction (+ = to the person's left)",
    "raised_arm_elevation": "how high the raised arm points, degrees above horizontal",
    "raised_arm_reach": "how far the raised hand is from its shoulder, in body sizes "
                        "(about 1 = arm stretched out)",
    "thigh_horizontal": "how horizontal the more horizontal thigh is (0 = hanging straight "
                        "down, 1 = level: sitting)",
    "thighs_forward": "how far the knees are ahead of the hips, per thigh length (0 = "
                      "hanging or behind, about 1 = seated)",
}
_AXES = {"right": "the person's own right", "up": "up",
         "forward": "where the chest points"}
_LIMB_DIR = re.compile(r"^(?P<limb>[a-z_]+)_dir_(?P<axis>right|up|forward)$")
_JOINT_PART = re.compile(r"^(?P<joint>[a-z_]+)_(?P<part>pos|orient)_(?P<axis>[xyzw])$")


def describe_feature(name: str) -> str:
    """One line saying what a feature column means (from learning/features.py's docs)."""
    if name in _SCALARS:
        return _SCALARS[name]
    match = _LIMB_DIR.match(name)
    if match:
        limb = match["limb"].replace("_", " ")
        return (f"direction of the {limb} along {_AXES[match['axis']]}, from -1 to 1 "
                "(1 = pointing fully that way)")
    match = _JOINT_PART.match(name)
    if match:
        joint = match["joint"].replace("_", " ")
        if match["part"] == "pos":
            return f"the {joint}'s {match['axis']} position in the camera frame, in metres"
        return f"the {joint}'s orientation quaternion, component {match['axis']}"
    if name.endswith("_conf"):
        return f"how sure the sensor is of the {name[:-5].replace('_', ' ')} (0 to 1)"
    return "(no description)"


def tree_features(tree_text: str) -> list[str]:
    """Feature names tested in a tree as ``describe()`` prints it, in order of first use."""
    names = re.findall(r"([a-z][a-z0-9_]*)\s*(?:<=|>|<|>=|=)\s*-?[0-9]", tree_text)
    return list(dict.fromkeys(names))
