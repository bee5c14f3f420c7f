"""The screens' header (poseapp.tui.widgets.header): the title shows, and a title change
while its title widget is missing (a screen being set up under load) does not stop the app."""

from __future__ import annotations

from textual.app import App, ComposeResult
from textual.widgets import Header
from textual.widgets._header import HeaderTitle

from poseapp.tui.widgets.header import ScreenHeader


class HeaderApp(App):
    def __init__(self, header: type[Header]) -> None:
        super().__init__()
        self.header = header

    def compose(self) -> ComposeResult:
        yield self.header()


def title_of(app: App) -> str:
    return str(app.query_one(HeaderTitle).render())


async def test_the_header_shows_the_title_and_follows_it():
    app = HeaderApp(ScreenHeader)
    async with app.run_test() as pilot:
        app.title, app.sub_title = "poseapp teach", "/tmp/session"
        await pilot.pause()
        assert "poseapp teach" in title_of(app) and "/tmp/session" in title_of(app)


async def test_a_title_change_without_the_title_widget_keeps_the_app_running():
    # (the same steps with Textual 8.2's own Header end the app with NoMatches)
    app = HeaderApp(ScreenHeader)
    async with app.run_test() as pilot:
        await app.query_one(HeaderTitle).remove()
        app.title = "recognize"
        await pilot.pause()
        await pilot.pause()
        assert app.is_running and app.return_code is None

