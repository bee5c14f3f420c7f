"""After training: what was learnt, and where to go from here.

Tabs keep every part on one screen at 80x24: an overview (the model, per-pose
cross-validated accuracy, the tree, the confusion matrix and the glossary, the warnings in
words), and a view of each part (the tree, the confusion matrix, a glossary of the features
the tree tests). Actions: recognize now with this model, continue teaching, save the model
as.

The screen opens as soon as the first tree is saved; while that tree is pruned and
cross-validated the parts say so, and the pruned tree replaces the notice once, marked
cross-validated (see :mod:`poseapp.tui.screens.result_parts`). Mounting is cheap: the
parts are laid out once into plain text, each view is filled the first time it is shown
(the overview at once), and a new training reaches the overview one part per refresh.
"""

from __future__ import annotations

import gc
from typing import Any

from textual import on
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.css.query import NoMatches
from textual.widgets import Footer, Static, TabbedContent, TabPane

from poseapp.tui.messages import ResultAction
from poseapp.tui.screens import result_parts as parts
from poseapp.tui.screens.common import PoseScreen
from poseapp.tui.screens.result_parts import per_pose_accuracy, summary_text
from poseapp.tui.widgets.header import ScreenHeader

__all__ = ["ResultScreen", "per_pose_accuracy", "summary_text"]

#: Cells the parts are laid out narrower than the screen (padding, a scroll bar).
_MARGIN = 4
#: Longest the automatic garbage collection waits for the screen to be built and filled
#: (a guard: it resumes as soon as the cross-validated model is shown).
GC_HOLD_SECONDS = 10.0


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
        from_model = set(parts.model_warnings(self.training))
        self.session_warnings = [w for w in dict.fromkeys(warnings or []) if w not in from_model]
        self._width = 0  # the width the parts were laid out at
        self._filled: set[str] = set()  # the views shown since the training last changed
        self._steps: list[tuple[str, Any]] = []  # the overview's parts still to show
        self._gc_held = False
        self._hold_gc()  # (pushed as soon as it is made: on_mount sets the guard's timer)

    @property
    def warnings(self) -> list[str]:
        return list(dict.fromkeys([*self.session_warnings,
                                   *parts.model_warnings(self.training)]))

    def compose(self) -> ComposeResult:
        yield ScreenHeader()
        with TabbedContent(id="result-tabs"):
            with TabPane("overview", id="tab-overview"), VerticalScroll():
                for part, text in self._overview().items():
                    yield Static(text, id=part)
            with TabPane("tree", id="tab-tree"), VerticalScroll(id="tree-box"):
                yield Static(id="tree")
            with TabPane("confusion", id="tab-confusion"), VerticalScroll(id="confusion-box"):
                yield Static(id="confusion")
            with TabPane("features", id="tab-features"), VerticalScroll():
                yield Static(id="glossary")
        yield Footer(compact=True)

    # -- garbage collection while the screen is built --------------------------------------

    def _hold_gc(self) -> None:
        """No automatic garbage collection while this screen is built and filled in.

        After a teaching session the heap holds the session's frames and records: a full
        collection then takes 50-170 ms (measured at load 4), and building a screen
        allocates enough to start one, which stalled the refreshes right when the results
        appear. Collection resumes once the cross-validated model is shown (or the screen
        goes, or after :data:`GC_HOLD_SECONDS`), when the screen is still."""
        if not self._gc_held and gc.isenabled():
            gc.disable()
            self._gc_held = True

    def _release_gc(self) -> None:
        if self._gc_held:
            self._gc_held = False
            gc.enable()

    def _release_gc_when_filled(self) -> None:
        if not self._steps and not self.record.get("pending"):
            self._release_gc()

    def on_mount(self) -> None:
        self.set_timer(GC_HOLD_SECONDS, self._release_gc)

    def on_unmount(self) -> None:
        self._release_gc()

    def on_resize(self) -> None:
        if self._part_width() != self._width:
            self._show_all()

    def show_training(self, training: dict[str, Any], tree: str | None = None) -> None:
        """A newer training summary for the same model (its cross-validation, which may
        arrive after the tree; ``tree``: its text when the tree changed with it)."""
        self.training = dict(training or {})
        self.record = {**self.record, "training": self.training,
                       **({"tree": tree} if tree is not None else {})}
        if self.is_mounted:
            self._show_all()

    # -- showing the parts -----------------------------------------------------------------

    def _part_width(self) -> int:
        width = self.size.width if self.is_mounted else 0
        return max((width or self.app.size.width) - _MARGIN, 20)

    def _overview(self) -> dict[str, Any]:
        """The overview's parts by widget id, laid out for the current width."""
        self._width = width = self._part_width()
        record = {**self.record, "training": self.training}
        return {"summary": summary_text(record, self.warnings),
                "accuracy": parts.accuracy_text(record, self.language, width),
                "overview-tree": parts.overview_tree_text(record),
                "overview-confusion": parts.confusion_text(record, self.language, width),
                "overview-glossary": parts.glossary_text(record, width)}

    def _show_all(self) -> None:
        """A new training (or width) in small steps, one per screen refresh, so that no
        frame waits for the whole screen: the summary, the per-pose table and the view being
        looked at now; then the overview's tree, its confusion matrix, its glossary. The
        other views are laid out when they are shown."""
        parts = self._overview()
        self._filled.clear()
        self._set("#summary", parts.pop("summary"))
        self._set("#accuracy", parts.pop("accuracy"))
        self._fill(self.query_one(TabbedContent).active)
        first = not self._steps
        self._steps = list(parts.items())
        if first:
            self.call_after_refresh(self._next_step)

    def _next_step(self) -> None:
        if not self.is_attached:  # left (c, g, q) before it was filled in: nothing to show
            self._steps.clear()
            self._release_gc()
            return
        if self._steps:
            part, text = self._steps.pop(0)
            try:
                self._set(f"#{part}", text)
            except NoMatches:  # the screen is being taken down
                self._steps.clear()
                self._release_gc()
                return
            if self._steps:
                self.call_after_refresh(self._next_step)
        self._release_gc_when_filled()

    def _fill(self, pane: str) -> None:
        """Lay out a view the first time it is shown (after a change of the training)."""
        if pane in self._filled or pane == "tab-overview":
            return
        self._filled.add(pane)
        record, width = {**self.record, "training": self.training}, self._width
        if pane == "tab-tree":
            self._set("#tree", parts.tree_view_text(record))
        elif pane == "tab-confusion":
            self._set("#confusion", parts.confusion_text(record, self.language, width))
        elif pane == "tab-features":
            self._set("#glossary", parts.glossary_text(record, width))

    def _set(self, selector: str, text: Any) -> None:
        self.query_one(selector, Static).update(text)

    @on(TabbedContent.TabActivated)
    def _tab_shown(self, event: TabbedContent.TabActivated) -> None:
        if event.pane.id:
            self._fill(event.pane.id)

    # -- keys ------------------------------------------------------------------------------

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
        pane = self.TABS[(i + step) % len(self.TABS)]
        self._fill(pane)  # before it shows: never an empty view for a frame
        tabs.active = pane

    def action_act(self, what: str) -> None:
        self.post_message(ResultAction(what, self.record))

    def action_continue(self) -> None:
        """The demo's timer moves on as Enter would."""
        self.action_act("next")
