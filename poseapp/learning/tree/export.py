"""Reading a fitted tree: J48-like text and Graphviz dot (as ``sklearn/tree/_export.py``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from poseapp.learning.modelfile import TreeArrays

__all__ = ["export_text", "export_dot", "format_threshold", "tree_heading"]


def format_threshold(value: float) -> str:
    text = f"{value:.6f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def tree_heading(summary: Mapping[str, Any] | None) -> str:
    """The first line of :func:`export_text` for a model's ``training_summary``: whether
    the tree is pruned and whether it was cross-validated, as far as the summary says.

    - ``pruned, cross-validated``: grouped cross-validation estimated its accuracy;
    - ``unpruned first tree, not cross-validated yet``: the quick tree shown the moment
      teaching ends (``cross_validate=False``);
    - ``unpruned, too little data to cross-validate``;
    - no summary (a tree on its own): no claim about either.
    """
    summary = summary or {}
    if not summary:
        return "poseapp decision tree (C4.5-like)"
    alpha = summary.get("ccp_alpha") or 0.0
    pruned = "pruned" if float(alpha) > 0 else "unpruned"
    kinds = {w.get("kind") for w in summary.get("warnings") or () if isinstance(w, Mapping)}
    if summary.get("cross_validation"):
        state = f"{pruned}, cross-validated"
    elif "not_cross_validated" in kinds:
        state = f"{pruned} first tree, not cross-validated yet"
    elif "no_cross_validation" in kinds:
        state = f"{pruned}, too little data to cross-validate"
    else:
        state = f"{pruned}, not cross-validated"
    return f"poseapp decision tree (C4.5-like, {state})"


def export_text(tree: TreeArrays, feature_names: Sequence[str], classes: Sequence[str],
                heading: str | None = None) -> str:
    """The tree as J48 prints it: indented tests, leaves ``LABEL (frames/errors)``, under
    ``heading`` (by default :func:`tree_heading` of no summary: no claim about pruning)."""
    lines: list[str] = []

    def leaf(node: int) -> str:
        counts = tree.value[node]
        best = int(np.argmax(counts))
        total, wrong = counts.sum(), counts.sum() - counts[best]
        tail = f"({total:.1f}/{wrong:.1f})" if wrong > 0 else f"({total:.1f})"
        return f"{classes[best]} {tail}"

    # iterative depth-first walk (a deep tree must not hit the recursion limit); the stack
    # holds lines still to print (str) and subtrees still to walk ((node, depth))
    stack: list[str | tuple[int, int]] = [] if tree.is_leaf[0] else [(0, 0)]
    while stack:
        item = stack.pop()
        if isinstance(item, str):
            lines.append(item)
            continue
        node, depth = item
        name = feature_names[tree.feature[node]]
        thr = format_threshold(tree.threshold[node])
        todo: list[str | tuple[int, int]] = []
        for child, op in ((tree.children_left[node], "<="), (tree.children_right[node], ">")):
            prefix = "|   " * depth + f"{name} {op} {thr}"
            if tree.is_leaf[child]:
                todo.append(f"{prefix}: {leaf(child)}")
            else:
                todo += [prefix, (int(child), depth + 1)]
        stack += reversed(todo)
    if tree.is_leaf[0]:
        lines.append(f": {leaf(0)}")
    title = heading or tree_heading(None)
    header = [title, "-" * len(title), ""]
    footer = ["", f"Number of Leaves  : \t{tree.n_leaves}", "",
              f"Size of the tree : \t{tree.n_nodes}"]
    return "\n".join(header + lines + footer)


def export_dot(tree: TreeArrays, feature_names: Sequence[str], classes: Sequence[str]) -> str:
    """Graphviz dot of the tree (``dot -Tpng tree.dot -o tree.png``)."""
    out = ["digraph PoseTree {", '  node [fontname="Helvetica"];']
    for node in range(tree.n_nodes):
        if tree.is_leaf[node]:
            counts = tree.value[node]
            best = int(np.argmax(counts))
            label = f"{classes[best]}\\n{counts.sum():.0f} frames"
            wrong = counts.sum() - counts[best]
            if wrong:
                label += f" ({wrong:.0f} other)"
            out.append(f'  n{node} [shape=box, style=rounded, label="{label}"];')
        else:
            out.append(f'  n{node} [shape=ellipse, label="{feature_names[tree.feature[node]]}"];')
            thr = format_threshold(tree.threshold[node])
            out.append(f'  n{node} -> n{tree.children_left[node]} [label="<= {thr}"];')
            out.append(f'  n{node} -> n{tree.children_right[node]} [label="> {thr}"];')
    out.append("}")
    return "\n".join(out) + "\n"
