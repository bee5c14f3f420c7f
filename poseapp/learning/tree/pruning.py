"""Minimal cost-complexity pruning of a grown tree (sklearn's ``ccp_alpha``), in numpy."""

from __future__ import annotations

import numpy as np

from poseapp.learning.modelfile import TreeArrays

__all__ = ["compact", "pruned_leaf", "pruned_nodes"]


def pruned_nodes(tree: TreeArrays, risk: np.ndarray, alpha: float) -> np.ndarray:
    """Nodes where minimal cost-complexity pruning at ``alpha`` cuts the tree (as leaves)."""
    m = tree.n_nodes
    best = np.zeros(m)
    prune = np.zeros(m, dtype=bool)
    for node in range(m - 1, -1, -1):  # children have larger indices than their parent
        as_leaf = risk[node] + alpha
        if tree.is_leaf[node]:
            best[node] = as_leaf
            continue
        below = best[tree.children_left[node]] + best[tree.children_right[node]]
        if as_leaf <= below + 1e-12:
            prune[node] = True
            best[node] = as_leaf
        else:
            best[node] = below
    return prune


def compact(tree: TreeArrays, prune: np.ndarray) -> TreeArrays:
    """The tree with the subtrees below the ``prune`` nodes removed (they become leaves)."""
    keep, stack = [], [0]
    while stack:
        node = stack.pop()
        keep.append(node)
        if not tree.is_leaf[node] and not prune[node]:
            stack += [tree.children_right[node], tree.children_left[node]]
    keep_arr = np.array(keep)
    new = np.full(tree.n_nodes, -1)
    new[keep_arr] = np.arange(len(keep_arr))
    cut = tree.is_leaf[keep_arr] | prune[keep_arr]
    left = np.where(cut, -1, new[tree.children_left[keep_arr]])
    right = np.where(cut, -1, new[tree.children_right[keep_arr]])
    return TreeArrays(left, right, np.where(cut, -2, tree.feature[keep_arr]),
                      np.where(cut, -2.0, tree.threshold[keep_arr]),
                      tree.missing_go_to_left[keep_arr] & ~cut, tree.value[keep_arr])


def pruned_leaf(tree: TreeArrays, prune: np.ndarray) -> np.ndarray:
    """Node -> the node that is its leaf once the ``prune`` nodes are cut (the highest
    pruned ancestor, or itself): ``pruned_leaf(tree, prune)[tree.apply(x)]`` equals
    ``tree.apply(x, prune)`` without walking the tree again."""
    top = np.arange(tree.n_nodes)
    internal = np.flatnonzero(~tree.is_leaf)  # ascending: parents before children
    for node in internal.tolist():
        stop = top[node] if top[node] != node else (node if prune[node] else -1)
        if stop >= 0:
            top[tree.children_left[node]] = stop
            top[tree.children_right[node]] = stop
    return top
