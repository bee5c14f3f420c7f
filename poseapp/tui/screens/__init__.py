"""Screens of the poseapp TUI, one module each: teach, results, recognize, help, dialogs.

Screens only show things and turn keys into calls or messages: the drivers
(:mod:`poseapp.tui.drivers`) feed the session objects, which do the work; the app
(:mod:`poseapp.tui.app`) moves between screens.
"""

from poseapp.tui.screens.common import REFRESH_HZ, LiveScreen, PoseScreen
from poseapp.tui.screens.dialogs import DemoEndScreen, PathPrompt
from poseapp.tui.screens.help import HelpScreen
from poseapp.tui.screens.recognize import RecognizeScreen
from poseapp.tui.screens.results import ResultScreen, per_pose_accuracy, summary_text
from poseapp.tui.screens.teach import TeachScreen

__all__ = ["REFRESH_HZ", "DemoEndScreen", "HelpScreen", "LiveScreen", "PathPrompt",
           "PoseScreen", "RecognizeScreen", "ResultScreen", "TeachScreen", "per_pose_accuracy",
           "summary_text"]
