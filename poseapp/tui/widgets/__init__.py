"""Widgets of the poseapp TUI, one module per part of the screen: body views, pose cards,
recognition panels, the notice bar."""

from poseapp.tui.widgets.body import (
    BrailleCanvas,
    SkeletonView,
    TopView,
    draw_front,
    draw_top,
    user_area,
    user_style,
)
from poseapp.tui.widgets.cards import CardInfo, PoseCard, PoseCards
from poseapp.tui.widgets.notice import NoticeBar
from poseapp.tui.widgets.people import PersonPanel, UserPanel, bar, person_name

__all__ = ["BrailleCanvas", "CardInfo", "NoticeBar", "PersonPanel", "PoseCard", "PoseCards",
           "SkeletonView", "TopView", "UserPanel", "bar", "draw_front", "draw_top",
           "person_name", "user_area", "user_style"]
