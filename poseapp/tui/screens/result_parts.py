"""The parts of the results screen as plain styled text, laid out here at a given width.

A Rich ``Table`` in a Textual ``Static`` measures every cell again each time Textual
measures or draws it (several times per update): with 18 poses the confusion matrix, the
per-pose table and the glossary cost the first mount of the results screen over 100 ms, a
stall of the whole app. Their rows are fixed-width columns, so they are written out here
as ``Text`` (under a millisecond each), which Textual measures and draws cheaply; the
screen asks again only when the width or the training changes.

While the first tree is being pruned and cross-validated (``record["pending"]``) the parts
say so instead of showing that first, unpruned tree: the tree shown is always the one
model.json ends with (the one ``poseapp train SESSION_DIR`` gives), marked cross-validated.
"""

from __future__ import annotations

import textwrap
from typing import Any

import numpy as np
from rich.text import Text

from poseapp.tui.phrases import describe_feature, label_phrase, tree_features

#: The tree part's hint in the overview.
VIEWS_HINT = "(← → a view of each part)"


def per_pose_accuracy(training: dict[str, Any]) -> dict[str, float]:
    """Cross-validated recall of every pose (the confusion matrix's diagonal over its rows)."""
    cv = training.get("cross_validation") or {}
    confusion, classes = cv.get("confusion"), cv.get("classes")
    if not confusion or not classes:
        return {}
    m = np.asarray(confusion, dtype=float)
    rows = m.sum(axis=1)
    return {str(c): float(m[i, i] / rows[i]) for i, c in enumerate(classes) if rows[i] > 0}


def model_warnings(training: dict[str, Any]) -> list[str]:
    """The warnings in a training summary, in words (the quick tree's "not cross-validated
    yet" is not one: the screen says that itself)."""
    return [str(w.get("message")) for w in training.get("warnings") or []
            if isinstance(w, dict) and w.get("message") and w.get("kind") != "not_cross_validated"]


def pending(record: dict[str, Any]) -> bool:
    """The tree on screen is the first one, still being pruned and cross-validated."""
    training = record.get("training") or {}
    return bool(record.get("pending")) and not training.get("cross_validation")


def _tree_size(training: dict[str, Any]) -> str:
    tree = training.get("tree") or {}
    return f"{tree.get('leaves')} leaves, depth {tree.get('depth')}" if tree else ""


def summary_text(record: dict[str, Any], warnings: list[str] | None = None) -> Text:
    """Where things are, the feature set, the tree's size and accuracy, the warnings."""
    result, training = record["result"], record.get("training") or {}
    text = Text()
    if result.model_path is not None:
        text.append("model saved: ", "bold green")
        text.append(f"{result.model_path}\n")
    else:
        text.append("no model was trained ", "bold red")
        text.append("(teach at least two poses, each held a few seconds; c continues)\n")
    text.append("session folder: ", "dim")
    text.append(f"{result.out_dir}\n")
    if training.get("feature_set"):
        text.append("features: ", "dim")
        text.append(str(training["feature_set"]))
        size = _tree_size(training)
        cv = (training.get("cross_validation") or {}).get("accuracy")
        if pending(record):
            text.append(f" · first tree: {size}" if size else "")
            text.append(" · pruning and cross-validating…", "italic")
        else:
            text.append(f" · tree: {size}" if size else "")
            if isinstance(cv, (int, float)):
                text.append(" · cross-validated accuracy: ", "dim")
                text.append(f"{cv:.1%}", "bold")
        text.append("\n")
    for message in dict.fromkeys(warnings or []):
        text.append("warning: ", "bold yellow")
        text.append(f"{message}\n")
    text.rstrip()
    return text


def accuracy_text(record: dict[str, Any], language: str, width: int) -> Text:
    """Per pose: its phrase and enum name, its frames, its cross-validated accuracy (while
    the tree is cross-validated: "…")."""
    training = record.get("training") or {}
    accuracy = per_pose_accuracy(training)
    counts = dict(training.get("frames_per_label") or record["result"].counts)
    if not counts:
        return Text("")
    waiting = pending(record)
    rows = sorted(counts.items())
    names = {label: (label_phrase(label, language), label) for label, _n in rows}
    first = max(4, *(len(p) + 2 + len(e) for p, e in names.values()))
    first = min(first, max(width - 2 - 6 - 2 - 11, 10))  # the frames and accuracy columns
    text = Text("per pose", "bold", no_wrap=True, end="")
    text.append(f"\n{'pose':<{first}}  frames  cv accuracy")
    for label, n in rows:
        value = accuracy.get(label)
        phrase, enum = names[label]
        name = Text.assemble(phrase, (f"  {enum}", "dim"))
        name.truncate(first, overflow="ellipsis", pad=True)
        text.append("\n")
        text.append_text(name)
        text.append(f"  {n:>6}  ")
        shown = ("…" if waiting else "–") if value is None else f"{value:.0%}"
        style = "" if value is None else ("green" if value >= 0.9 else "yellow")
        text.append(f"{shown:>11}", style)
    return text


def confusion_text(record: dict[str, Any], language: str, width: int) -> Text:
    """The cross-validated confusion matrix (a row per pose taught, a column per answer).

    Written out by hand as a fixed-width grid: Rich's Table measures every cell of every
    column to lay an 18 x 20 grid out (about 40 ms, where the whole screen has 40 ms per
    frame), and a grid of right-aligned numbers needs none of that."""
    cv = (record.get("training") or {}).get("cross_validation") or {}
    confusion, classes = cv.get("confusion"), cv.get("classes")
    if not confusion or not classes:
        if pending(record):
            return Text("cross-validating…", "italic")
        return Text("no cross-validation: too little data", "italic")
    short = [chr(ord("a") + i) for i in range(len(classes))]
    cell = max(len(str(v)) for row in confusion for v in row)
    text = Text.assemble(("confusion", "bold"), (" (cross-validated)\n", "dim"),
                         ("a row is the pose taught, a column what the tree said", "dim"),
                         no_wrap=True, end="")
    gap = 2 if 1 + len(short) * (2 + cell) <= width else 1
    grid = 1 + len(short) * (gap + cell)  # the row's letter, then each column
    names = [Text.assemble(label_phrase(str(c), language), (f"  {c}", "dim")) for c in classes]
    beside = grid + 2 + max(len(n) for n in names) <= width  # else a legend under the grid
    text.append("\n" + " " + "".join(f"{'':{gap}}{s:>{cell}}" for s in short))
    for i, (s, row) in enumerate(zip(short, confusion, strict=True)):
        text.append(f"\n{s}")
        for j, v in enumerate(row):
            text.append(f"{'':{gap}}{v:>{cell}}",
                        "bold green" if i == j else ("red" if v else "dim"))
        if beside:
            text.append("  ")
            text.append_text(names[i])
    if not beside:
        for s, name in zip(short, names, strict=True):
            text.append(f"\n{s}  ")
            text.append_text(name)
    return text


def glossary_text(record: dict[str, Any], width: int) -> Text:
    """What each feature the tree tests means: its name, and its line wrapped beside it."""
    if pending(record):
        return Text.assemble(("the features the tree tests", "bold"),
                             ("  (once the tree is pruned)", "dim italic"))
    names = tree_features(record.get("tree") or "")
    if not names:
        return Text("the tree tests no feature", "italic")
    first = min(max(len(n) for n in names), 34)
    room = max(width - first - 2, 20)
    text = Text("the features the tree tests", "bold", no_wrap=True, end="")
    for name in names:
        shown = name if len(name) <= first else name[:first - 1] + "…"
        lines = textwrap.wrap(describe_feature(name), room) or [""]
        text.append(f"\n{shown:<{first}}", "bold")
        text.append(f"  {lines[0]}")
        for line in lines[1:]:
            text.append(f"\n{'':<{first}}  {line}")
    return text


def tree_marker(record: dict[str, Any]) -> Text:
    """One line over the tree: pruned and cross-validated (and how well it does), still
    being pruned, or why it is not cross-validated."""
    training = record.get("training") or {}
    size = _tree_size(training)
    if pending(record):
        return Text.assemble(("pruning the first tree", "bold italic"),
                             (f" ({size})" if size else "", "dim"),
                             (" and cross-validating it…", "italic"))
    cv = (training.get("cross_validation") or {}).get("accuracy")
    if isinstance(cv, (int, float)):
        return Text.assemble(("✓ pruned and cross-validated", "bold green"), ": ",
                             (f"{cv:.1%}", "bold"), " accuracy", (f" · {size}" if size else ""))
    return Text.assemble(("not cross-validated", "bold yellow"), (f" · {size}" if size else ""),
                         (" · see the warnings", "dim"))


def tree_view_text(record: dict[str, Any]) -> Text:
    """The tree view: the marker, then the whole tree (nothing while it is pruned)."""
    tree = (record.get("tree") or "").strip("\n")
    if not tree and not pending(record):
        return Text("no model was trained", "italic")
    text = tree_marker(record)
    if not pending(record):
        text.append("\n\n")
        text.append(tree)
    text.no_wrap = True
    return text


def overview_tree_text(record: dict[str, Any]) -> Text:
    """The tree in the overview: a title with the marker, then the tree."""
    text = Text.assemble(("the tree ", "bold"), (f"{VIEWS_HINT}\n", "dim"))
    text.append_text(tree_view_text(record))
    text.no_wrap = True
    return text
