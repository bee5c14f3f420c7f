"""Compatibility name: the pose model now lives in :mod:`poseapp.learning.tree`.

``from poseapp.learning.model import PoseModel`` keeps working; new code imports from
``poseapp.learning.tree`` (estimator, builder, pruning, export) and
``poseapp.learning.model_selection`` (folds, pruning choice, confusion warnings).
"""

from poseapp.learning.model_selection import confusion_warnings, default_groups
from poseapp.learning.tree.estimator import ModelFileError, PoseModel

__all__ = ["ModelFileError", "PoseModel", "confusion_warnings", "default_groups"]
