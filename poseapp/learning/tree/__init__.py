"""The pose tree, split as scikit-learn splits ``sklearn/tree``.

- :mod:`.estimator`: :class:`PoseModel` (fit / predict / save / load / describe).
- :mod:`.builder`: growing the C4.5-like tree from a feature table.
- :mod:`.pruning`: minimal cost-complexity pruning.
- :mod:`.export`: J48-like text and Graphviz dot.

Model selection (grouped folds, the pruning choice, confusion warnings) lives apart in
:mod:`poseapp.learning.model_selection`; the tree arrays and the safe model file in
:mod:`poseapp.learning.modelfile`.
"""

from typing import Any

__all__ = ["ModelFileError", "PoseModel"]


def __getattr__(name: str) -> Any:
    # lazy: model_selection imports the builder, and the estimator imports model_selection
    if name in __all__:
        from poseapp.learning.tree import estimator

        return getattr(estimator, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
