"""Teaching: the body, the pose cards, what was heard; typed phrases in the phrase box."""

from __future__ import annotations

import time
from typing import Any

from rich.text import Text
from textual import events, on
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.widgets import Footer, RichLog, Static

from poseapp import records
from poseapp.speech.reasons import reason_of
from poseapp.tui.drivers import SimulatorControl, TeachDriver
from poseapp.tui.messages import SessionRecord, TeachFinished, TrainingValidated
from poseapp.tui.phrases import label_phrase
from poseapp.tui.screens.common import SIMULATOR_BINDINGS, LiveScreen, body_views, update_static
from poseapp.tui.widgets import CardInfo, NoticeBar, PoseCards
from poseapp.tui.widgets.header import ScreenHeader
from poseapp.tui.widgets.phrase_box import PhraseBox

LOADING_SPEECH = "loading speech recognition…"
#: Phrases shown in the phrase box, per grammar language.
TYPING_EXAMPLES = {
    "es": "de pie girado a la izquierda / cambio / borra eso / para",
    "en": "standing turned left / change / undo / stop",
    "ko": "일어서 돌아서 왼쪽 / 변경 / 취소 / 정지",
}
_STATE_STYLE = {"recording": "bold green", "training": "bold cyan", "finished": "bold cyan"}

#: Seconds between two updates of the counters (clock, frames) of the "now" panel and the
#: cards; what they say (state, pose, a card added or gone) is shown at once.
STATUS_PERIOD = 0.25

#: Empty to full, in eight steps.
_METER_CELLS = 8


def mic_meter(dbfs: float, floor: float = -60.0) -> str:
    """``mic ████···· -28 dB``: a block's level from ``floor`` dBFS (empty) to 0 dBFS (full)."""
    fill = max(0.0, min(1.0, (dbfs - floor) / -floor))
    cells = round(fill * _METER_CELLS)
    return f"mic {'█' * cells}{'·' * (_METER_CELLS - cells)} {max(dbfs, -99.0):3.0f} dB"


class TeachScreen(LiveScreen):
    """Teaching: body keys steer the simulated body; Enter opens the phrase box."""

    TITLE = "poseapp teach"
    AUTO_FOCUS = ""  # keys steer the body until Enter opens the phrase box
    HELP = ("Take a pose and say it (or press Enter and type it): the frames after it are "
            "that pose's. 'cambio' marks a transition, 'para' ends the session and trains the "
            "tree. u (or saying 'borra eso') drops the last segment; a card can be deleted (x) "
            "or recorded again (r).")
    BINDINGS = [
        Binding("enter", "open_box", "say", key_display="⏎"),
        Binding("enter", "send", "send", key_display="⏎"),  # shown while typing
        Binding("escape", "cancel", "cancel", key_display="esc"),  # (the box does both)
        Binding("u", "undo", "undo"),
        Binding("x", "delete_card", "delete"),
        Binding("r", "rerecord_card", "re-record"),
        Binding("left_square_bracket", "card(-1)", "previous card", show=False),
        Binding("right_square_bracket", "card(1)", "next card", show=False),
        *SIMULATOR_BINDINGS,
    ]

    def __init__(self, driver: TeachDriver, control: SimulatorControl | None = None,
                 notices: list[str] | None = None, typing: bool = True) -> None:
        super().__init__()
        self.driver = driver
        self.control = control
        self.notices = list(notices or [])
        self.typing = typing
        self.language = driver.language
        self.said: dict[str, str] = {}
        self.warnings: list[str] = []
        self._snapshot: Any = None
        self._status_shown: tuple[Any, float, float] | None = None
        self._finished = False
        self.listening = False  # the microphone delivers audio
        #: Cross-validated accuracy per pose, once trained.
        self.accuracy: dict[str, float] = {}
        self._trained_counts: dict[str, int] = {}  # the frames the accuracy was measured on
        self._final_counts: dict[str, int] | None = None
        self._early: tuple[str, str | None] | None = None  # shown early, final not in yet

    def compose(self) -> ComposeResult:
        yield ScreenHeader()
        yield NoticeBar(self.notices)
        with Horizontal(id="main"):
            yield from body_views(self.control)
            with Vertical(id="side"):
                yield Static(id="segment")
                yield PoseCards(self.language, editable=self.typing)
                heard = RichLog(id="heard", markup=False, wrap=True, min_width=20, max_lines=500)
                heard.can_focus = False
                yield heard
        example = TYPING_EXAMPLES.get(self.language)
        yield PhraseBox("type what you would say; Enter sends, Esc cancels"
                        + (f" (e.g. {example})" if example else ""))
        yield Footer(compact=True)

    def on_mount(self) -> None:
        self.query_one("#heard").border_title = "heard"
        cards = self.query_one(PoseCards)
        cards.border_title = "poses taught"
        self.query_one("#segment").border_title = "now"
        self._show_segment()
        self._start_driver()

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        typing = self._box.is_open
        if action == "open_box":
            return self.typing and not typing and not self._finished
        if action in ("send", "cancel"):
            return typing
        if action in ("undo", "delete_card", "rerecord_card", "card"):
            # a scripted teacher (the demo, typing off) is not edited under its feet
            return self.typing and not self._finished and not typing
        return super().check_action(action, parameters)

    async def on_key(self, event: events.Key) -> None:
        """Every key, in the order typed (nothing has the focus: see widgets/phrase_box.py).
        While the box is open the keys are its; otherwise this screen's bindings run here
        at once rather than after the key went back through the app's queue, where a key
        typed later could overtake it (a body key typed just before Enter is the body's,
        an undo typed just before Enter runs before the box opens)."""
        box = self._box
        if box.is_open:
            if await box.feed(event):
                event.stop()
                event.prevent_default()
                if not box.is_open:
                    self.refresh_bindings()
            return
        for binding in self._bindings.key_to_bindings.get(event.key, ()):
            if not binding.priority and await self.app.run_action(binding.action, self):
                event.stop()
                event.prevent_default()
                return

    def on_paste(self, event: events.Paste) -> None:
        if self._box.is_open:
            event.stop()
            self._box.paste(event.text)

    @property
    def finished(self) -> bool:
        """The session trained (or the frames ran out): nothing more is taught here."""
        return self._finished

    @property
    def _box(self) -> PhraseBox:
        return self.query_one(PhraseBox)

    # -- the frame path ----------------------------------------------------------------

    def refresh_frame(self) -> None:
        """Pull frames, redraw the body; the cards and status follow the session snapshot."""
        self._draw_bodies()
        if self.listening:
            self._show_level()
        snap = self.driver.snapshot
        if snap is not self._snapshot and self._status_due(snap):
            self._snapshot = snap
            self._show_cards()
            self._show_segment()

    def _status_due(self, snap: Any) -> bool:
        """Show a new snapshot at once when what it says changed (state, pose, cards), its
        counters (clock, frames) at most every ``STATUS_PERIOD`` seconds: at 30 frames a
        second they would otherwise repaint the panel and the cards with every frame."""
        key = (snap.state, snap.segment, snap.finished,
               tuple((c.label, c.current) for c in snap.cards))
        wall = time.monotonic()
        shown = self._status_shown
        if (shown is None or key != shown[0] or snap.now - shown[1] >= STATUS_PERIOD
                or wall - shown[2] >= STATUS_PERIOD):
            self._status_shown = (key, snap.now, wall)
            return True
        return False

    @on(SessionRecord)
    def _on_record(self, message: SessionRecord) -> None:
        self.apply(message.record)

    def apply(self, record: dict[str, Any]) -> None:
        """Show one session record (read through :mod:`poseapp.records`)."""
        if record.get("event") == "result":  # the driver's in-memory result, not a record
            self._on_result(record)
            return
        if record.get("event") == "validated":  # the same, once cross-validated
            self.post_message(TrainingValidated(record, list(dict.fromkeys(self.warnings))))
            return
        rec = records.from_json(record)
        if rec is None:
            return  # a kind this screen does not know: skipped
        log = self.query_one("#heard", RichLog)
        stamp = (f"{float(rec.t or 0.0):6.1f} ", "dim")
        if isinstance(rec, records.Utterance):
            log.write(Text.assemble(stamp, ("heard ", "dim"), (f"“{rec.text}”", "bold")))
        elif isinstance(rec, records.EarlyCommand):  # early commit: shown now
            self._early = (rec.kind, rec.label)
            self._on_command(rec, log, stamp)
        elif isinstance(rec, records.EarlyCorrected):
            self._early = None
            log.write(Text.assemble(stamp, ("corrected: ", "bold yellow"),
                                    f"not {rec.early_label or rec.early_kind.lower()}"))
        elif isinstance(rec, records.Command):
            if self._early is not None and self._early == (rec.kind, rec.label):
                self._early = None  # the final result confirmed what is shown
                if rec.label:
                    self.said[rec.label] = rec.text
            else:
                self._on_command(rec, log, stamp)
        elif isinstance(rec, records.Rejected):
            log.write(Text.assemble(stamp, ("not understood: ", "bold red"), reason_of(rec)))
        elif isinstance(rec, records.SegmentDropped):
            log.write(Text.assemble(stamp, (f"dropped ({rec.why}) ", "bold yellow"),
                                    label_phrase(rec.label, self.language),
                                    f" · {rec.frames} frames, kept on disk" if rec.frames
                                    else ""))
        elif isinstance(rec, records.Listening):
            self.notice_bar.drop(LOADING_SPEECH)
            self.listening = True
        elif isinstance(rec, records.Warning):
            self.warnings.append(rec.message)
            log.write(Text.assemble(stamp, ("warning: ", "bold yellow"), rec.message))
        elif isinstance(rec, records.Trained):
            log.write(Text.assemble(stamp, ("trained ", "bold green"), rec.model))
        elif isinstance(rec, records.SpeechLoading):
            self.notice_bar.add(LOADING_SPEECH)
        elif isinstance(rec, records.SpeechReady):
            self.notice_bar.drop(LOADING_SPEECH)
        elif isinstance(rec, records.SpeechUnavailable):
            self.notice_bar.drop(LOADING_SPEECH)
            self.notice_bar.add(f"no speech recognition: press ⏎ and type what you would say"
                                f" · {rec.message}")
            log.write(Text.assemble(("speech recognition unavailable: ", "bold yellow"),
                                    rec.message))
        elif isinstance(rec, records.Notice):
            self.notice_bar.add(rec.message)
        elif isinstance(rec, records.Error):
            self.notice_bar.add(f"error: {rec.message}")

    def _on_result(self, record: dict[str, Any]) -> None:
        self._finished = True
        self._final_counts = dict(record["result"].counts)
        self._timer.stop()  # the session is over: stop pulling frames
        if self._box.is_open:
            self._box.close()
        self.refresh_bindings()
        self._show_segment()
        self.show_training(record.get("training") or {})
        self.post_message(TeachFinished(record, list(self.warnings)))

    def _on_command(self, cmd: records.Command | records.EarlyCommand, log: RichLog,
                    stamp: tuple[str, str]) -> None:
        if cmd.kind == "REJECT":
            return  # the "rejected" record says why
        if cmd.kind == "LABEL":
            label = cmd.label or ""
            self.said[label] = cmd.text
            what = Text.assemble((label_phrase(label, self.language), "bold green"),
                                 (f"  {label}", "dim"))
        else:
            what = Text({"CHANGE": "change: a transition", "STOP": "stop: training…",
                         "UNDO": "undo: the last segment is dropped",
                         "RESUME": "continuing the session: say the next pose"}.get(
                             cmd.kind, cmd.kind.lower()), "bold green")
        extra = " (position kept from before)" if cmd.position_inferred else ""
        log.write(Text.assemble(stamp, ("→ ", "bold"), what, extra))

    def _show_cards(self) -> None:
        """The session's cards: committed and pending frames, and once trained the
        cross-validated accuracy (a card goes when all its frames were dropped)."""
        snap = self.driver.snapshot
        final = self._final_counts  # trained: the dataset's counts (the snapshot may lag)
        infos = {}
        for card in snap.cards:
            frames = final.get(card.label, card.frames) if final is not None else card.frames
            pending = card.pending if final is None else 0
            # the accuracy of the frames it was measured on: a card taught more since (a
            # continued session) shows none until the tree is trained again
            same = self._trained_counts.get(card.label) == frames and not pending
            infos[card.label] = CardInfo(card.label, frames, card.phrase,
                                         self.accuracy.get(card.label) if same else None,
                                         card.current and final is None, pending=pending)
        self.query_one(PoseCards).show(infos)

    def show_training(self, training: dict[str, Any]) -> None:
        """The cross-validated accuracy of every pose on its card: when the tree is trained,
        when a cross-validation that runs after the tree arrives, or the last training's
        when a session continues."""
        from poseapp.tui.screens.results import per_pose_accuracy

        training = training or {}
        self.accuracy = per_pose_accuracy(training)
        self._trained_counts = {str(k): int(v) for k, v in
                                (training.get("frames_per_label") or {}).items()}
        if self.is_mounted:
            self._show_cards()

    def _show_level(self) -> None:
        """The microphone's level under the "now" panel (redrawn only when it changes)."""
        level = getattr(self.driver.feed, "level", None)
        if level is None:
            return
        meter = mic_meter(float(level))
        panel = self.query_one("#segment")
        if panel.border_subtitle != meter:
            panel.border_subtitle = meter

    def _show_segment(self) -> None:
        """Two lines: the state with the clock and frames, then the pose being recorded."""
        snap = self.driver.snapshot
        state = "finished" if self._finished else snap.state
        clock = f"  {snap.now:.1f} s · {snap.frames_seen} frames"  # pending ones: on the card
        if state == "recording" and snap.segment:
            text = Text.assemble(("● recording", "bold red"), (clock, "dim"), "\n",
                                 (label_phrase(snap.segment, self.language), "bold green"))
        else:
            head = {"waiting": "waiting for a pose name", "transition": "transition "
                    "(frames not used)", "training": "training the tree…",
                    "finished": "finished"}.get(state, state)
            text = Text.assemble((head, _STATE_STYLE.get(state, "bold yellow")), "\n",
                                 (clock.strip(), "dim"))
        update_static(self.query_one("#segment", Static), text)

    # -- keys --------------------------------------------------------------------------

    def action_open_box(self) -> None:
        self._box.open()
        self.refresh_bindings()

    @on(PhraseBox.Sent)
    def _sent(self, message: PhraseBox.Sent) -> None:
        self.driver.say(message.text)
        self.refresh_bindings()

    def action_send(self) -> None:
        """Enter in the phrase box (the box sends it itself)."""

    def action_cancel(self) -> None:
        if self._box.is_open:
            self._box.close()
            self.refresh_bindings()

    def action_undo(self) -> None:
        self.driver.undo()

    def action_card(self, step: int) -> None:
        self.query_one(PoseCards).move(step)

    def action_delete_card(self) -> None:
        label = self.query_one(PoseCards).selected
        if label is not None:
            self.driver.delete_pose(label)

    def action_rerecord_card(self) -> None:
        label = self.query_one(PoseCards).selected
        if label is not None:
            self.driver.rerecord(label)
