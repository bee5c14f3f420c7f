"""Text for the room it has (tui/widgets/fitted.py): paths elided in the middle, key hints
packed whole, wordings chosen, lines wrapped in terminal cells (Korean takes two a letter)."""

from __future__ import annotations

import pytest
from rich.cells import cell_len
from rich.text import Text

from poseapp.tui.widgets.fitted import elide_path, first_fit, pack, wrap_lines

PATH = "/tmp/tfx-demo/teach/model.json"


@pytest.mark.parametrize(("width", "shown"), [
    (40, PATH),  # fits: whole
    (24, "/tmp/…/teach/model.json"),  # the first folder and the last
    (22, "…/teach/model.json"),
    (17, "/tmp/…/model.json"),
    (12, "…/model.json"),
    (5, "…/model.json"),  # the file name is never cut
])
def test_a_path_keeps_its_file_name_and_loses_folders_from_its_middle(width, shown):
    assert elide_path(PATH, width) == shown


def test_a_relative_path_and_a_bare_name():
    assert elide_path("SESSION_DIR/model.json", 30) == "SESSION_DIR/model.json"
    long = "a-long-folder/another-long-one/model.json"
    assert elide_path(long, 30) == "…/another-long-one/model.json"  # the last folder first
    assert elide_path(long, 27) == "a-long-folder/…/model.json"
    assert elide_path("model.json", 3) == "model.json"


def test_key_hints_are_packed_whole_in_order_when_that_is_as_short():
    items = ["s/t sit/stand", "1/2/3 turned/looking/pointing", "j/k/l left/front/right",
             "←↑↓→ walk"]
    assert pack(items, 90) == [" · ".join(items)]
    assert pack(items, 62) == ["s/t sit/stand · 1/2/3 turned/looking/pointing",
                               "j/k/l left/front/right · ←↑↓→ walk"]
    narrow = pack(items, 33)  # in order would take 4 lines: first fit takes 3
    assert narrow == ["s/t sit/stand · ←↑↓→ walk", "1/2/3 turned/looking/pointing",
                      "j/k/l left/front/right"]
    for width in (33, 38, 62):
        lines = pack(items, width)
        assert sorted(part for line in lines for part in line.split(" · ")) == sorted(items)
        assert all(cell_len(line) <= width for line in lines)


def test_the_first_wording_that_fits_else_the_last_wrapped():
    long, short = Text("simulated body: STAND_POINTING_FORWARD"), Text("simulated: X")
    assert first_fit(40, [long, short]) is long
    assert first_fit(20, [long, short]) is short
    assert first_fit(11, [long, short]).plain == "simulated:\nX"


def test_wrapping_counts_cells_not_letters():
    text = Text("앉아서 왼쪽을 바라보기 그리고 오른쪽을 가리키기")  # two cells a letter
    lines = wrap_lines(text, 12)
    assert all(cell_len(line.plain) <= 12 for line in lines)
    assert " ".join(line.plain for line in lines) == text.plain


def test_a_person_in_no_taught_pose_has_no_confidence_in_the_headline():
    """The tracker gives an untaught pose no probability (0 %); its bar says how sure."""
    from poseapp.events import UNKNOWN
    from poseapp.tui.widgets.people import UserPanel

    panel = UserPanel(1, ["SIT_LOOKING_FORWARD"], "es")
    panel.label, panel.confidence = UNKNOWN, 0.0
    assert panel._headline(UNKNOWN, 0.0).plain == "person 1  none of the taught poses"
    assert panel._headline("SIT_LOOKING_FORWARD", 0.9).plain.endswith("  90%")
