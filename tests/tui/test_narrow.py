"""At 80x24 the pose names are whole: the pose cards (phrase and enum name) and the
recognition bars (phrase); every language's longest phrase fits a bar row at 80 columns."""

from __future__ import annotations

from pathlib import Path

import pytest
from rich.cells import cell_len
from tuikit import (  # noqa: F401 (fixtures)
    grammar_fixture,
    model_fixture,
    simulator,
    stick_figure,
    teach_poses,
    type_phrase,
    wait_for,
)

from poseapp.events import ALL_LABELS
from poseapp.tui.phrases import NONE_OF_THEM, label_phrase

LONG = ["SIT_POINTING_LEFT", "STAND_POINTING_RIGHT", "SIT_LOOKING_FORWARD"]  # 34, 33, 27 cells


async def test_pose_cards_at_80x24_show_the_whole_phrase_and_enum_name(tmp_path, grammar):
    from poseapp.tui.app import teach_app, teach_driver

    driver = teach_driver(tmp_path / "s", grammar, simulator(), manual_clock=True)
    app = teach_app(driver)
    async with app.run_test(size=(80, 24)) as pilot:
        await teach_poses(pilot, driver, grammar, LONG)
        await pilot.pause()
        cards = {label: app.screen.query_one(f"#card-{label}") for label in LONG}
        texts = {label: str(card.render()) for label, card in cards.items()}
        widths = {label: card.content_size.width for label, card in cards.items()}
    for label, text in texts.items():
        assert " ".join(label_phrase(label, "es").split()) in " ".join(text.split()), text
        assert label in text and "…" not in text, text
        assert max(len(line) for line in text.splitlines()) <= widths[label]


@pytest.mark.parametrize("language", ["es", "en", "ko"])
def test_every_languages_longest_phrase_fits_a_bar_row_at_80_columns(language):
    """The people panel's text room at 80 columns (45 side cells less the borders, the
    scroll bar, the padding and the colour bar): a row shows the whole phrase."""
    from rich.cells import cell_len

    from poseapp.tui.widgets.people import bar_layout, bar_row

    phrases = [label_phrase(label, language) for label in ALL_LABELS] + [NONE_OF_THEM]
    room = 45 - 2 - 1 - 2 - 1
    layout = bar_layout(room, phrases)
    assert layout.kind in ("beside", "behind")  # one line per pose
    for phrase in phrases:
        row = bar_row(phrase, 0.5, layout, "bold bright_cyan", True)
        assert row.plain.startswith(phrase) and cell_len(row.plain) <= room


async def test_recognize_bars_at_80x24_show_whole_phrases(model):
    from poseapp.tui.app import recognize_app, recognize_driver
    from poseapp.tui.drivers import ReplaySource
    from poseapp.tui.widgets import PersonPanel

    frames = ReplaySource([stick_figure(i / 30, 1) for i in range(300)])
    driver = recognize_driver(model, frames, manual_clock=True)
    app = recognize_app(driver, model_path="SESSION_DIR/model.json")
    async with app.run_test(size=(80, 24)) as pilot:
        driver.advance(2.0)
        await wait_for(pilot, lambda: bool(app.screen.query(PersonPanel)))
        await pilot.pause()
        panel = app.screen.query_one(PersonPanel)
        lines = str(panel.render()).splitlines()
        room = panel.content_size.width
    for label in model.classes_:
        phrase = label_phrase(str(label), "es")
        assert any(line.startswith(phrase) for line in lines), lines
    assert max(len(line) for line in lines[2:]) <= room


# -- the recognize screen whole at 80x24 (and 120x40): nothing cut with "…" -----------------

SIZES = [pytest.param((80, 24), id="80x24"), pytest.param((120, 40), id="120x40")]


def screen_lines(app) -> list[str]:
    """The screen as drawn (the compositor's lines, plain text)."""
    return [strip.text for strip in app.screen._compositor.render_strips()]


def region_text(app, widget) -> str:
    """What the screen shows in ``widget``'s content region, its lines joined by spaces."""
    region = widget.content_region
    lines = app.screen._compositor.render_strips()[region.y:region.y + region.height]
    return " ".join(" ".join(s.crop(region.x, region.x + region.width).text
                             for s in lines).split())


def squeeze(text: str) -> str:
    return " ".join(text.split())


@pytest.mark.parametrize("size", SIZES)
async def test_recognize_screen_shows_every_line_whole(model, size):
    """The model line (a long path: whole at 120 columns, at 80 elided in its middle, the
    file name whole), a person's headline and sentence, the simulated body's pose and the
    steering keys: all whole, no "…" but the path's."""
    from poseapp.tui.app import recognize_app, recognize_driver
    from poseapp.tui.widgets import PersonPanel

    path = Path("sessions-of-a-long-afternoon/teaching-the-living-room-on-tuesday/model.json")
    sim = simulator(seed=5, height=1.64)
    driver = recognize_driver(model, sim, manual_clock=True)
    app = recognize_app(driver, model_path=path)
    phrases = [label_phrase(str(c), "es") for c in model.classes_]
    async with app.run_test(size=size) as pilot:
        await pilot.pause()
        screen = app.screen
        line = region_text(app, screen.query_one("#model-line"))
        assert line.startswith("model ") and "model.json" in line and "3 poses" in line, line
        if size[0] >= 120:
            assert f"model {path} · 3 poses" in line, line
        else:
            assert "model sessions-of-a-long-afternoon/…/model.json · 3 poses" in line, line

        driver.advance(2.0)
        await wait_for(pilot, lambda: bool(screen.query(PersonPanel)))
        await pilot.press("j")  # the simulated body turns to its left
        driver.advance(3.0)
        panel = screen.query_one(PersonPanel)
        await wait_for(pilot, lambda: panel.label == "STAND_TURNED_LEFT" and panel.sentence)
        await wait_for(pilot, lambda: not screen.query_one("#nobody").display)
        await pilot.pause()
        shown = region_text(app, panel)
        headline = f"person 1 de pie y girado a la izquierda {panel.confidence:.0%}"
        assert shown.startswith(headline), shown
        assert f"“{panel.sentence}”" in shown, shown
        for phrase in phrases:
            assert phrase in shown

        await pilot.press("3", "k")  # pointing forward: the longest pose name
        await wait_for(pilot, lambda: "STAND_POINTING_FORWARD" in region_text(
            app, screen.query_one("#body-pose")))
        await pilot.pause()
        body = region_text(app, screen.query_one("#body-pose"))
        assert body in ("simulated body: STAND_POINTING_FORWARD",
                        "simulated: STAND_POINTING_FORWARD"), body
        legend = region_text(app, screen.query_one("#legend"))
        for keys in ("s/t sit/stand", "1/2/3 turned/looking/pointing",
                     "j/k/l left/front/right", "←↑↓→ walk"):
            assert keys in legend, legend
        lines = screen_lines(app)
        model_row = screen.query_one("#model-line").region.y
        cut = [row for y, row in enumerate(lines) if "…" in row and y != model_row]
        assert not cut, "\n".join(lines)


async def test_two_people_at_80x24_have_their_headline_and_sentence_whole(model):
    """Two people: the sentences name the person ("La persona 1 está…"), longer than a
    panel's line at 80 columns: wrapped, whole."""
    from poseapp.tui.app import recognize_app, recognize_driver
    from poseapp.tui.drivers import ReplaySource
    from poseapp.tui.widgets import PersonPanel

    frames = ReplaySource(sorted([stick_figure(i / 30, 1, -0.6) for i in range(600)]
                                 + [stick_figure(i / 30 + 0.01, 2, 0.6) for i in range(600)],
                                 key=lambda f: f.t))
    driver = recognize_driver(model, frames, manual_clock=True)
    app = recognize_app(driver, model_path="SESSION_DIR/model.json")
    async with app.run_test(size=(80, 24)) as pilot:
        driver.advance(3.0)
        screen = app.screen
        await wait_for(pilot, lambda: len(screen.query(PersonPanel)) == 2 and all(
            p.sentence and p.drawn_width == p.content_size.width
            for p in screen.query(PersonPanel)))
        await pilot.pause()
        for panel in screen.query(PersonPanel):
            text = panel.describe()
            lines = text.plain.splitlines()
            assert all(cell_len(line) <= panel.content_size.width for line in lines), lines
            assert "…" not in text.plain
            said = f"“{panel.sentence}”"
            assert cell_len(said) > panel.content_size.width  # (it has to wrap)
            joined = squeeze(text.plain)
            assert joined.startswith(f"person {panel.user} "
                                     f"{label_phrase(panel.label, 'es')} "), joined
            assert said in joined
        first = screen.query(PersonPanel).first()
        shown = region_text(app, first)  # the first panel is on screen whole
        assert squeeze(first.describe().plain) == shown


@pytest.mark.parametrize("size", SIZES)
async def test_while_nobody_is_in_view_the_people_box_lists_the_poses(model, size):
    from poseapp.tui.app import recognize_app, recognize_driver
    from poseapp.tui.drivers import ReplaySource
    from poseapp.tui.widgets import PersonPanel

    frames = ReplaySource([stick_figure(5.0 + i / 30, 1) for i in range(60)])  # from 5 s on
    driver = recognize_driver(model, frames, manual_clock=True)
    app = recognize_app(driver, model_path="SESSION_DIR/model.json")
    async with app.run_test(size=size) as pilot:
        driver.advance(1.0)
        await pilot.pause()
        screen = app.screen
        nobody = region_text(app, screen.query_one("#nobody"))
        assert nobody.startswith("nobody in view yet the model knows 3 poses:"), nobody
        for label in model.classes_:
            assert f"· {label_phrase(str(label), 'es')}" in nobody, nobody
        driver.advance(5.0)  # someone comes: their panel, with a bar for each pose instead
        await wait_for(pilot, lambda: bool(screen.query(PersonPanel))
                       and not screen.query_one("#nobody").display)
