"""The app's own commands in the command palette (ctrl+p): teach, recognize, open a model,
continue a session, help, quit."""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

from textual.command import DiscoveryHit, Hit, Hits, Provider

if TYPE_CHECKING:
    from poseapp.tui.app import PoseApp


class PoseCommands(Provider):
    """Commands that start sessions from anywhere in the app."""

    def _commands(self) -> list[tuple[str, str, Callable[[], Any]]]:
        app: PoseApp = self.app  # type: ignore[assignment]
        result = app.teach_result
        commands = [
            ("teach: a new session", "teach poses in a new session folder", self._teach),
            ("open model…", "recognize with a model file", self._open_model),
            ("continue a session…", "teach more in a session folder and retrain",
             self._continue),
            ("help", "keys and words of this screen", app.action_help),
            ("quit", "leave poseapp", app.exit),
        ]
        if result is not None and result.model_path is not None:
            commands.insert(1, ("recognize: with the model just trained", str(result.model_path),
                                partial(app.recognize_model, result.model_path)))
            commands.insert(2, ("continue teaching this session", str(result.out_dir),
                                partial(app.continue_teaching, result.out_dir)))
        return commands

    async def discover(self) -> Hits:
        for name, help_text, callback in self._commands():
            yield DiscoveryHit(name, callback, help=help_text)

    async def search(self, query: str) -> Hits:
        matcher = self.matcher(query)
        for name, help_text, callback in self._commands():
            score = matcher.match(name)
            if score > 0:
                yield Hit(score, matcher.highlight(name), callback, help=help_text)

    # -- callbacks -------------------------------------------------------------------------

    def _teach(self) -> None:
        app: PoseApp = self.app  # type: ignore[assignment]
        studio = app.studio
        if studio.grammar is None or studio.live_frames is None:
            app.notify("start `poseapp teach` to teach", severity="warning")
            return
        from poseapp.tui.app import teach_driver, teach_screen

        out = Path(f"sessions/teach-{time.strftime('%Y%m%d-%H%M%S')}")
        try:
            driver = teach_driver(out, studio.grammar, studio.live_frames(), studio.speech,
                                  studio.settings, studio.source_info, studio.speed,
                                  studio.manual_clock)
        except Exception as exc:  # the folder cannot be used: say why
            app.notify(f"cannot teach in {out}: {exc}", severity="error")
            return
        app.drivers.append(driver)
        app.sub_title = str(out)
        app.open_teach_screen(teach_screen(driver))

    def _open_model(self) -> None:
        from poseapp.tui.screens import PathPrompt

        app: PoseApp = self.app  # type: ignore[assignment]
        app.push_screen(PathPrompt("open a model", placeholder="path/to/model.json"),
                        lambda path: app.recognize_model(path) if path else None)

    def _continue(self) -> None:
        from poseapp.tui.screens import PathPrompt

        app: PoseApp = self.app  # type: ignore[assignment]
        app.push_screen(PathPrompt("continue a session", placeholder="path/to/SESSION_DIR"),
                        lambda path: app.continue_teaching(Path(path)) if path else None)
