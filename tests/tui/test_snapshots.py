"""Every screen at 80x24 and 120x40 (pytest-textual-snapshot; update with
``pytest tests/tui/test_snapshots.py --snapshot-update`` and look at the report)."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest
from tuikit import grammar_fixture, model_fixture, stick_figure  # noqa: F401 (fixtures)

SIZES = [pytest.param((80, 24), id="80x24"), pytest.param((120, 40), id="120x40")]


def fixed_teach_app(tmp_path, grammar):
    from poseapp.tui.app import teach_app, teach_driver
    from poseapp.tui.drivers import ReplaySource

    frames = ReplaySource([stick_figure(i / 30) for i in range(60 * 30)])
    driver = teach_driver(tmp_path / "s", grammar, frames, manual_clock=True)
    app = teach_app(driver, notices=["Vosk model not found: poseapp models download es"])
    return app, driver


async def settled(pilot) -> None:
    """The teach screen after its last records: the heard log at its end (it scrolls there
    after a refresh, which a loaded machine may not have had yet)."""
    from textual.widgets import RichLog

    await pilot.pause(0.2)
    for log in pilot.app.screen.query(RichLog):
        log.scroll_end(animate=False, immediate=True)
    await pilot.pause()


def result_record(model, tmp: Path | None = None) -> dict:
    from poseapp.session.teach import TeachResult

    counts = Counter(model.training_summary["frames_per_label"])
    result = TeachResult(Path("SESSION_DIR"), counts, Path("SESSION_DIR/model.json"))
    return {"event": "result", "t": 30.0, "result": result, "tree": model.describe(),
            "training": dict(model.training_summary)}


@pytest.mark.parametrize("size", SIZES)
def test_teach_screen(tmp_path, grammar, snap_compare, size):
    app, driver = fixed_teach_app(tmp_path, grammar)

    async def run_before(pilot) -> None:
        app.sub_title = "SESSION_DIR"
        driver.advance(0.5)
        driver.say("de pie girado al frente")
        driver.advance(6.0)
        await settled(pilot)

    assert snap_compare(app, terminal_size=size, run_before=run_before)


@pytest.mark.parametrize("size", SIZES)
def test_teach_screen_typing(tmp_path, grammar, snap_compare, size):
    app, driver = fixed_teach_app(tmp_path, grammar)

    async def run_before(pilot) -> None:
        app.sub_title = "SESSION_DIR"
        driver.advance(0.5)
        from poseapp.tui.widgets.phrase_box import PhraseBox

        app.screen.query_one(PhraseBox).cursor_blink = False  # a steady picture
        await pilot.press("enter", *"cambio")
        await settled(pilot)

    assert snap_compare(app, terminal_size=size, run_before=run_before)


def taught_folder(out: Path, grammar) -> Path:
    """A session folder with two poses taught and trained (the seeded simulator, a manual
    clock: the same folder every run)."""
    from tuikit import simulator

    from poseapp.tui.app import teach_driver

    sim = simulator(seed=3)
    driver = teach_driver(out, grammar, sim, manual_clock=True)
    driver.advance(0.5)
    for phrase, label in (("de pie girado al frente", "STAND_TURNED_FORWARD"),
                          ("sentado girado a la izquierda", "SIT_TURNED_LEFT")):
        sim.set_pose(label)
        driver.advance(1.5)
        driver.say(phrase)
        driver.advance(6.0)
        driver.say("cambio")
    driver.say("para")
    driver.advance(1.0)
    driver.wait()
    driver.close()
    assert (out / "model.json").exists()
    return out


@pytest.mark.parametrize("size", SIZES)
def test_teach_screen_continued(tmp_path, grammar, snap_compare, size):
    """Continuing a session: the cards of the poses taught, with their cross-validated
    accuracy, and a new pose being recorded (its frames pending)."""
    from poseapp.tui.app import teach_app, teach_driver
    from poseapp.tui.drivers import ReplaySource

    out = taught_folder(tmp_path / "s", grammar)
    frames = ReplaySource([stick_figure(i / 30) for i in range(60 * 30)])
    driver = teach_driver(out, grammar, frames, manual_clock=True, resume=True)
    app = teach_app(driver)

    async def run_before(pilot) -> None:
        app.sub_title = "SESSION_DIR"  # (teach --resume: the cards show the last accuracy)
        driver.advance(0.5)
        driver.say("de pie mirando a la derecha")
        driver.advance(4.0)
        await settled(pilot)

    assert snap_compare(app, terminal_size=size, run_before=run_before)


@pytest.mark.parametrize("tab", ["overview", "tree", "confusion", "features"])
@pytest.mark.parametrize("size", SIZES)
def test_result_screen(model, snap_compare, size, tab):
    from poseapp.tui.app import PoseApp
    from poseapp.tui.screens import ResultScreen

    app = PoseApp(lambda app: ResultScreen(result_record(model), ["SIT_LOOKING_RIGHT and "
                                                                    "STAND_TURNED_LEFT are "
                                                                    "confused 4% of the time"]))
    app.title = "poseapp teach"

    async def run_before(pilot) -> None:
        from textual.widgets import TabbedContent

        app.screen.query_one(TabbedContent).active = f"tab-{tab}"
        await pilot.pause(0.2)

    assert snap_compare(app, terminal_size=size, run_before=run_before)


@pytest.mark.parametrize("tab", ["overview", "tree"])
@pytest.mark.parametrize("size", SIZES)
def test_result_screen_while_pruning(model, snap_compare, size, tab):
    """Just after "para": the first tree is saved and being pruned and cross-validated; the
    screen shows what is known and no tree yet."""
    from poseapp.tui.app import PoseApp
    from poseapp.tui.screens import ResultScreen

    quick = dict(model.training_summary, cross_validation=None,
                 tree={"nodes": 41, "leaves": 21, "depth": 9})
    record = {**result_record(model), "training": quick, "pending": True}
    app = PoseApp(lambda app: ResultScreen(record))
    app.title = "poseapp teach"

    async def run_before(pilot) -> None:
        from textual.widgets import TabbedContent

        app.screen.query_one(TabbedContent).active = f"tab-{tab}"
        await pilot.pause(0.2)

    assert snap_compare(app, terminal_size=size, run_before=run_before)


@pytest.mark.parametrize("size", SIZES)
def test_recognize_screen(model, snap_compare, size):
    from poseapp.tui.app import recognize_app, recognize_driver
    from poseapp.tui.drivers import ReplaySource

    frames = ReplaySource(sorted([stick_figure(i / 30, 1, -0.6) for i in range(600)]
                                 + [stick_figure(i / 30 + 0.01, 2, 0.6) for i in range(600)],
                                 key=lambda f: f.t))
    driver = recognize_driver(model, frames, manual_clock=True)
    app = recognize_app(driver, model_path="SESSION_DIR/model.json")

    async def run_before(pilot) -> None:
        from tuikit import wait_for

        from poseapp.tui.widgets import PersonPanel

        driver.advance(3.0)
        await pilot.pause(0.3)
        # every panel drawn at its own width and laid out at the height that takes (the
        # bars follow the width; a panel's layout follows its text)
        def laid_out() -> bool:
            panels = list(app.screen.query(PersonPanel))
            return len(panels) == 2 and all(
                p.drawn_width and p.drawn_width == p.content_size.width
                and p.size.height == p.get_content_height(p.size, app.size, p.size.width)
                for p in panels)

        await wait_for(pilot, laid_out)
        # the people box's scroll bar drawn again for its final content (it kept the thumb of
        # an earlier, taller layout on a loaded machine)
        app.screen.query_one("#users").refresh(layout=True)
        await pilot.pause()

    assert snap_compare(app, terminal_size=size, run_before=run_before)


@pytest.mark.parametrize("size", SIZES)
def test_help_screen(tmp_path, grammar, snap_compare, size):
    app, driver = fixed_teach_app(tmp_path, grammar)

    async def run_before(pilot) -> None:
        app.sub_title = "SESSION_DIR"
        await pilot.press("f1")
        await pilot.pause(0.2)

    assert snap_compare(app, terminal_size=size, run_before=run_before)


@pytest.mark.parametrize("size", SIZES)
def test_save_as_prompt(model, snap_compare, size):
    from poseapp.tui.app import PoseApp
    from poseapp.tui.screens import ResultScreen

    app = PoseApp(lambda app: ResultScreen(result_record(model)))

    async def run_before(pilot) -> None:
        from textual.widgets import Input

        await pilot.press("a")
        await pilot.pause(0.1)
        app.screen.query_one(Input).cursor_blink = False  # a steady picture
        await pilot.pause(0.1)

    assert snap_compare(app, terminal_size=size, run_before=run_before)


@pytest.mark.parametrize("size", SIZES)
def test_demo_end_screen(snap_compare, size):
    from poseapp.tui.app import PoseApp
    from poseapp.tui.screens import DemoEndScreen

    lines = ["taught 2 poses:",
             "  sentado y mirando a la derecha   512 frames  SIT_LOOKING_RIGHT",
             "  de pie y girado a la izquierda   498 frames  STAND_TURNED_LEFT",
             "recognized 2 people never seen in training:",
             "  frame by frame: 97.1% correct", "  announced pose: 93.4% of the frames",
             "  11 announcements, e.g. “La persona 1 está de pie y girada a la izquierda”",
             "the session folder is temporary (give -o DIR to keep it)"]
    app = PoseApp(lambda app: DemoEndScreen(lines))
    assert snap_compare(app, terminal_size=size)


async def test_command_palette_offers_the_apps_commands(tmp_path, grammar):
    from textual.command import CommandPalette

    from poseapp.tui.app import teach_app, teach_driver
    from poseapp.tui.drivers import ReplaySource

    frames = ReplaySource([stick_figure(i / 30) for i in range(30)])
    app = teach_app(teach_driver(tmp_path / "s", grammar, frames, manual_clock=True))
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("ctrl+p")
        await pilot.pause(0.3)
        assert isinstance(app.screen, CommandPalette)
        await pilot.press(*"open model")
        await pilot.pause(0.5)
        shown = " ".join(str(option.prompt) for option in
                         app.screen.query_one("CommandList").options)
        assert "open model" in shown
        await pilot.press("enter")
        await pilot.pause(0.3)
        assert type(app.screen).__name__ == "PathPrompt"


@pytest.mark.parametrize("size", SIZES)
def test_help_over_results(model, snap_compare, size):
    from poseapp.tui.app import PoseApp
    from poseapp.tui.screens import ResultScreen

    app = PoseApp(lambda app: ResultScreen(result_record(model)))

    async def run_before(pilot) -> None:
        await pilot.press("f1")
        await pilot.pause(0.2)

    assert snap_compare(app, terminal_size=size, run_before=run_before)


async def test_result_tabs_switch_with_the_arrows(model):
    from textual.widgets import TabbedContent

    from poseapp.tui.app import PoseApp
    from poseapp.tui.screens import ResultScreen

    app = PoseApp(lambda app: ResultScreen(result_record(model)))
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        tabs = app.screen.query_one(TabbedContent)
        assert tabs.active == "tab-overview"
        await pilot.press("right", "right")
        assert tabs.active == "tab-confusion"
        await pilot.press("left")
        assert tabs.active == "tab-tree"


def test_every_body_feature_has_a_glossary_line():
    from poseapp.learning.features import feature_names
    from poseapp.tui.phrases import describe_feature, tree_features

    missing = [n for n in feature_names("body") if describe_feature(n) == "(no description)"]
    assert missing == []
    assert tree_features("thigh_horizontal <= 0.55: SIT (3.0)\n| torso_yaw > -12: X") == [
        "thigh_horizontal", "torso_yaw"]
