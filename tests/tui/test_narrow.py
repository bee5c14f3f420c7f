"""At 80x24 the pose names are whole: the pose cards (phrase and enum name) and the
recognition bars (phrase); every language's longest phrase fits a bar row at 80 columns."""

from __future__ import annotations

import pytest
from tuikit import (  # noqa: F401 (fixtures)
    grammar_fixture,
    model_fixture,
    simulator,
    stick_figure,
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
        await pilot.pause()
        control = app.screen.control
        for label in LONG:
            control.sim.set_pose(label)
            driver.advance(1.0)
            await type_phrase(pilot, grammar.phrase(label))
            driver.advance(3.0)
            await pilot.pause()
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
