"""After training: what was learnt, and where to go from here.

Tabs keep every part on one screen at 80x24: an overview (the model, per-pose
cross-validated accuracy, the warnings in words), the tree, the confusion matrix and a
glossary of the features the tree tests. Actions: recognize now with this model, continue
teaching, save the model as.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from rich.console import Group
from rich.table import Table
from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.widgets import Footer, Header, Static, TabbedContent, TabPane

from poseapp.tui.messages import ResultAction
from poseapp.tui.phrases import describe_feature, label_phrase, tree_features
from poseapp.tui.screens.common import PoseScreen


def per_pose_accuracy(training: dict[str, Any]) -> dict[str, float]:
    """Cross-validated recall of every pose (the confusion matrix's diagonal over its rows)."""
    cv = training.get("cross_validation") or {}
    confusion, classes = cv.get("confusion"), cv.get("classes")
    if not confusion or not classes:
        return {}
    m = np.asarray(confusion, dtype=float)
    rows = m.sum(axis=1)
    return {str(c): float(m[i, i] / rows[i]) for i, c in enumerate(classes) if rows[i] > 0}


class ResultScreen(PoseScreen):
    """The training result; posts :class:`ResultAction` for the app to act on."""

    TITLE = "poseapp: what was learnt"
    AUTO_FOCUS = "TabbedContent"
    HELP = ("The tree the session taught, how well it does on frames it did not see "
            "(cross-validated), and the features it tests. From here: recognize with this "
            "model now, continue teaching this session, or save the model elsewhere.")
    BINDINGS = [
        Binding("g", "act('recognize')", "recognize now"),
        Binding("c", "act('continue')", "continue teaching"),
        Binding("a", "act('save_as')", "save as"),
        Binding("enter", "act('next')", "next", key_display="⏎"),
        Binding("q", "app.quit", "quit", show=False),
        Binding("right", "tab(1)", "next tab", show=False),
        Binding("left", "tab(-1)", "previous tab", show=False),
    ]
    TABS = ("tab-overview", "tab-tree", "tab-confusion", "tab-features")

    def __init__(self, record: dict[str, Any], warnings: list[str] | None = None,
                 actions: tuple[str, ...] = ("recognize", "continue", "save_as"),
                 language: str = "es") -> None:
        super().__init__()
        self.record = record
        self.actions = actions
        self.language = language
        self.training = record.get("training") or {}
        # the session's own warnings; the model's come with its training summary (and change
        # when a cross-validation that ran after the tree arrives)
        from_model = set(_model_warnings(self.training))
        self.session_warnings = [w for w in dict.fromkeys(warnings or []) if w not in from_model]

    @property
    def warnings(self) -> list[str]:
        return list(dict.fromkeys([*self.session_warnings, *_model_warnings(self.training)]))

    def compose(self) -> ComposeResult:
        yield Header()
        with TabbedContent(id="result-tabs"):
            with TabPane("overview", id="tab-overview"), VerticalScroll():
                yield Static(summary_text(self.record, self.warnings), id="summary")
                yield Static(self._accuracy_table(), id="accuracy")
                yield Static(self._overview_tree(), id="overview-tree")
                yield Static(self._confusion(), id="overview-confusion")
                yield Static(self._glossary(), id="overview-glossary")
            with TabPane("tree", id="tab-tree"), VerticalScroll(id="tree-box"):
                yield Static(Text(self.record.get("tree") or "no model was trained",
                                  no_wrap=True), id="tree")
            with TabPane("confusion", id="tab-confusion"), VerticalScroll():
                yield Static(self._confusion(), id="confusion")
            with TabPane("features", id="tab-features"), VerticalScroll():
                yield Static(self._glossary(), id="glossary")
        yield Footer(compact=True)

    def show_training(self, training: dict[str, Any], tree: str | None = None) -> None:
        """A newer training summary for the same model (its cross-validation, which may
        arrive after the tree; ``tree``: its text when the tree changed with it)."""
        self.training = dict(training or {})
        self.record = {**self.record, "training": self.training,
                       **({"tree": tree} if tree is not None else {})}
        self.query_one("#summary", Static).update(summary_text(self.record, self.warnings))
        self.query_one("#accuracy", Static).update(self._accuracy_table())
        for part in ("#confusion", "#overview-confusion"):
            self.query_one(part, Static).update(self._confusion())
        if tree is not None:
            self.query_one("#tree", Static).update(Text(tree, no_wrap=True))
            self.query_one("#overview-tree", Static).update(self._overview_tree())
            for part in ("#glossary", "#overview-glossary"):
                self.query_one(part, Static).update(self._glossary())

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action == "act" and parameters:
            what = parameters[0]
            if what in ("recognize", "save_as") and self.record["result"].model_path is None:
                return False
            return what in self.actions
        return True

    def action_tab(self, step: int) -> None:
        tabs = self.query_one(TabbedContent)
        i = self.TABS.index(tabs.active) if tabs.active in self.TABS else 0
        tabs.active = self.TABS[(i + step) % len(self.TABS)]

    def action_act(self, what: str) -> None:
        self.post_message(ResultAction(what, self.record))

    def action_continue(self) -> None:
        """The demo's timer moves on as Enter would."""
        self.action_act("next")

    # -- parts ---------------------------------------------------------------------------

    def _overview_tree(self) -> Text:
        return Text.assemble(("the tree ", "bold"), ("(← → a view of each part)\n", "dim"),
                             Text((self.record.get("tree") or "").strip("\n"), no_wrap=True))

    def _accuracy_table(self) -> Any:
        accuracy = per_pose_accuracy(self.training)
        counts = dict(self.training.get("frames_per_label") or self.record["result"].counts)
        if not counts:
            return Text("")
        table = Table(title="per pose", title_justify="left", title_style="bold", box=None,
                      pad_edge=False, expand=False)
        table.add_column("pose")
        table.add_column("frames", justify="right")
        table.add_column("cv accuracy", justify="right")
        for label, n in sorted(counts.items()):
            value = accuracy.get(label)
            style = "" if value is None else ("green" if value >= 0.9 else "yellow")
            table.add_row(Text.assemble(label_phrase(label, self.language), (f"  {label}", "dim")),
                          str(n), Text("–" if value is None else f"{value:.0%}", style))
        return table

    def _confusion(self) -> Any:
        cv = self.training.get("cross_validation") or {}
        confusion, classes = cv.get("confusion"), cv.get("classes")
        if not confusion or not classes:
            if self.record.get("pending"):
                return Text("cross-validating…", "italic")
            return Text("no cross-validation: too little data", "italic")
        short = [f"{chr(ord('a') + i)}" for i in range(len(classes))]
        table = Table(box=None, pad_edge=False)
        table.add_column("")
        for s in short:
            table.add_column(s, justify="right")
        table.add_column("", overflow="ellipsis", no_wrap=True)
        for i, (s, row) in enumerate(zip(short, confusion, strict=True)):
            cells = [Text(str(v), "bold green" if i == j else ("red" if v else "dim"))
                     for j, v in enumerate(row)]
            table.add_row(s, *cells, Text.assemble(label_phrase(str(classes[i]), self.language),
                                                   (f"  {classes[i]}", "dim")))
        title = Text.assemble(("confusion", "bold"), (" (cross-validated): a row is the pose "
                                                      "taught, a column what the tree said",
                                                      "dim"))
        return Group(title, table)

    def _glossary(self) -> Any:
        names = tree_features(self.record.get("tree") or "")
        if not names:
            return Text("the tree tests no feature", "italic")
        table = Table(title="the features the tree tests", title_justify="left",
                      title_style="bold", box=None, pad_edge=False, show_header=False)
        table.add_column(style="bold", no_wrap=True, max_width=34, overflow="ellipsis")
        table.add_column(ratio=1)
        for name in names:
            table.add_row(name, describe_feature(name))
        return table


def _model_warnings(training: dict[str, Any]) -> list[str]:
    return [str(w.get("message")) for w in training.get("warnings") or []
            if isinstance(w, dict) and w.get("message")]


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
        tree = training.get("tree") or {}
        if tree:
            text.append(f" · tree: {tree.get('leaves')} leaves, depth {tree.get('depth')}")
        cv = (training.get("cross_validation") or {}).get("accuracy")
        if isinstance(cv, (int, float)):
            text.append(" · cross-validated accuracy: ", "dim")
            text.append(f"{cv:.1%}", "bold")
        elif record.get("pending"):
            text.append(" · cross-validating…", "dim")
        text.append("\n")
    for message in dict.fromkeys(warnings or []):
        text.append("warning: ", "bold yellow")
        text.append(f"{message}\n")
    text.rstrip()
    return text
