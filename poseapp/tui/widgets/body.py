"""The body views: the skeletons from the front and from above, drawn in braille.

The drawing is plain: a :class:`BrailleCanvas` of 2x4 dots per terminal cell, lines between
joints, a ring for the head. The front view shows the camera frame's x/y as the sensor sees
it (x to the right), the top view its x/z with the user area and the sensor at the bottom.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from functools import lru_cache
from typing import Any

import numpy as np
from rich.segment import Segment
from rich.style import Style
from rich.text import Text
from textual.geometry import Region
from textual.strip import Strip
from textual.widget import Widget

from poseapp.defaults import USER_AREA_X, USER_AREA_Z
from poseapp.skeleton import JOINT_INDEX, Frame

#: Bones drawn between joints (pairs of joint names).
BONES: tuple[tuple[str, str], ...] = (
    ("head", "neck"),
    ("neck", "torso"),
    ("neck", "left_shoulder"),
    ("left_shoulder", "left_elbow"),
    ("left_elbow", "left_hand"),
    ("neck", "right_shoulder"),
    ("right_shoulder", "right_elbow"),
    ("right_elbow", "right_hand"),
    ("torso", "left_hip"),
    ("left_hip", "left_knee"),
    ("left_knee", "left_foot"),
    ("torso", "right_hip"),
    ("right_hip", "right_knee"),
    ("right_knee", "right_foot"),
    ("left_hip", "right_hip"),
)
_BONE_INDEX = tuple((JOINT_INDEX[a], JOINT_INDEX[b]) for a, b in BONES)
_HEAD, _TORSO = JOINT_INDEX["head"], JOINT_INDEX["torso"]
_LSH, _RSH = JOINT_INDEX["left_shoulder"], JOINT_INDEX["right_shoulder"]
_FEET = (JOINT_INDEX["left_foot"], JOINT_INDEX["right_foot"])

#: One colour per user (cycled).
USER_STYLES = ("bold bright_cyan", "bold bright_magenta", "bold bright_yellow", "bold bright_green",
               "bold bright_blue", "bold bright_red")
LOW_CONFIDENCE_STYLE = "grey50"
AREA_STYLE = "green"
#: The thesis's user area (Fig. 5.1): 180 cm wide, 240 cm deep, in front of the sensor.

_BRAILLE = 0x2800
_DOTS = ((0x01, 0x08), (0x02, 0x10), (0x04, 0x20), (0x40, 0x80))  # [y % 4][x % 2]


def user_style(user: int) -> str:
    return USER_STYLES[(user - 1) % len(USER_STYLES)]


def user_area() -> tuple[tuple[float, float], tuple[float, float]]:
    """The user area (x range, z range) in metres, as the simulator uses it."""
    return USER_AREA_X, USER_AREA_Z


class BrailleCanvas:
    """A grid of ``cols`` x ``rows`` cells, each 2 x 4 dots, plus text overlays."""

    def __init__(self, cols: int, rows: int) -> None:
        self.cols, self.rows = max(cols, 1), max(rows, 1)
        self.width, self.height = self.cols * 2, self.rows * 4
        self._bits = [[0] * self.cols for _ in range(self.rows)]
        self._styles: list[list[str | None]] = [[None] * self.cols for _ in range(self.rows)]
        self._text: dict[tuple[int, int], tuple[str, str]] = {}

    def dot(self, x: int, y: int, style: str) -> None:
        if 0 <= x < self.width and 0 <= y < self.height:
            row, col = y >> 2, x >> 1
            self._bits[row][col] |= _DOTS[y & 3][x & 1]
            self._styles[row][col] = style

    def line(self, x0: int, y0: int, x1: int, y1: int, style: str) -> None:
        """Bresenham's line, both ends included."""
        dx, dy = abs(x1 - x0), -abs(y1 - y0)
        sx, sy = (1 if x0 < x1 else -1), (1 if y0 < y1 else -1)
        err = dx + dy
        for _ in range(self.width + self.height + 2):  # bounded: off-canvas ends cannot loop
            self.dot(x0, y0, style)
            if x0 == x1 and y0 == y1:
                return
            e2 = 2 * err
            if e2 >= dy:
                err += dy
                x0 += sx
            if e2 <= dx:
                err += dx
                y0 += sy

    def ring(self, cx: int, cy: int, radius: float, style: str) -> None:
        steps = max(8, int(radius * 8))
        for i in range(steps):
            a = 2 * np.pi * i / steps
            self.dot(int(round(cx + radius * np.cos(a))), int(round(cy + radius * np.sin(a))), style)

    def rect(self, x0: int, y0: int, x1: int, y1: int, style: str) -> None:
        self.line(x0, y0, x1, y0, style)
        self.line(x1, y0, x1, y1, style)
        self.line(x1, y1, x0, y1, style)
        self.line(x0, y1, x0, y0, style)

    def text(self, col: int, row: int, text: str, style: str) -> None:
        """Write ``text`` over the cells from (col, row); clipped at the edge."""
        if not 0 <= row < self.rows:
            return
        for i, ch in enumerate(text):
            if 0 <= col + i < self.cols:
                self._text[(col + i, row)] = (ch, style)

    def row_runs(self) -> list[Row]:
        """Every row as runs of ``(text, style or None)``: what :meth:`render` shows, in a
        form a view can compare row by row (hashable) and draw without building a Text."""
        rows: list[Row] = []
        for row in range(self.rows):
            runs: list[tuple[str, str | None]] = []
            run: list[str] = []
            run_style: str | None = None
            bits_row, styles_row = self._bits[row], self._styles[row]
            for col in range(self.cols):
                cell = self._text.get((col, row)) if self._text else None
                if cell is not None:
                    ch, style = cell
                else:
                    bits = bits_row[col]
                    ch, style = (chr(_BRAILLE + bits), styles_row[col]) if bits else (" ", None)
                if style != run_style and run:
                    runs.append(("".join(run), run_style))
                    run = []
                run_style = style
                run.append(ch)
            if run:
                runs.append(("".join(run), run_style))
            rows.append(tuple(runs))
        return rows

    def render(self) -> Text:
        return rows_text(self.row_runs())


#: One row of a canvas: runs of (text, style or None).
Row = tuple[tuple[str, "str | None"], ...]


def rows_text(rows: list[Row]) -> Text:
    """Rows of runs as one rich Text (lines joined by newlines, never wrapped)."""
    out = Text(no_wrap=True, overflow="crop")
    for i, runs in enumerate(rows):
        for text, style in runs:
            out.append(text, style)
        if i < len(rows) - 1:
            out.append("\n")
    return out


@lru_cache(maxsize=256)
def _rich_style(style: str | None) -> Style:
    return Style.parse(style) if style else Style()


def draw_front(canvas: BrailleCanvas, frames: Iterable[Frame], floor_y: float,
               half_width: float = 1.5, tall: float = 2.05) -> None:
    """Draw skeletons seen from the sensor (camera x/y) into ``canvas``.

    The window spans ``x`` in ``[-half_width, half_width]`` and ``y`` from ``floor_y`` up
    ``tall`` metres, scaled uniformly (braille dots are about square) and centred.
    """
    scale = min(canvas.width / (2 * half_width), canvas.height / tall)
    ox = canvas.width / 2
    oy = canvas.height - (canvas.height - tall * scale) / 2

    def to_dots(p: np.ndarray) -> tuple[int, int]:
        return int(round(ox + p[0] * scale)), int(round(oy - (p[1] - floor_y) * scale))

    for frame in frames:
        if not frame.tracked:
            continue
        style = user_style(frame.user)
        pts = [to_dots(p) for p in frame.pos]
        for a, b in _BONE_INDEX:
            weak = min(frame.conf[a], frame.conf[b]) < 0.5
            canvas.line(*pts[a], *pts[b], LOW_CONFIDENCE_STYLE if weak else style)
        hx, hy = pts[_HEAD]
        canvas.ring(hx, hy, max(1.5, 0.11 * scale), style)
        canvas.text(hx // 2 + 2, max(hy // 4 - 2, 0), f"{frame.user}", style)


def draw_top(canvas: BrailleCanvas, frames: Iterable[Frame],
             area: tuple[tuple[float, float], tuple[float, float]]) -> None:
    """Draw the user area and where each user stands, seen from above (x right, z up).

    The sensor is below the bottom edge (the ▲ mark); a short tick shows where each body faces.
    """
    (x0, x1), (z0, z1) = area
    near, far = z0 - 0.5, z1 + 0.3
    half_width = max(abs(x0), abs(x1)) + 0.6
    scale = min(canvas.width / (2 * half_width), (canvas.height - 4) / (far - near))
    ox = canvas.width / 2
    oy = canvas.height - 4

    def to_dots(x: float, z: float) -> tuple[int, int]:
        return int(round(ox + x * scale)), int(round(oy - (z - near) * scale))

    canvas.rect(*to_dots(x0, z1), *to_dots(x1, z0), AREA_STYLE)
    sx, _ = to_dots(0.0, near)
    canvas.text(sx // 2 - 3, canvas.rows - 1, "sensor▲", "dim")
    for frame in frames:
        if not frame.tracked:
            continue
        style = user_style(frame.user)
        torso = frame.pos[_TORSO]
        cx, cy = to_dots(torso[0], torso[2])
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                canvas.dot(cx + dx, cy + dy, style)
        across = frame.pos[_LSH] - frame.pos[_RSH]  # toward the person's left
        facing = np.array([across[2], -across[0]])  # (x, z): the person's front
        norm = float(np.hypot(*facing))
        if norm > 1e-6:
            fx, fz = facing / norm * 0.4
            canvas.line(cx, cy, *to_dots(torso[0] + fx, torso[2] + fz), style)
        canvas.text(cx // 2 + 1, max(cy // 4 - 1, 0), str(frame.user), style)


def _same_frames(shown: Mapping[int, Frame], new: Mapping[int, Frame]) -> bool:
    """The same bodies: the same frames, or frames whose positions and confidences are equal
    (a body that holds perfectly still, a repeated frame): nothing to draw again."""
    return shown.keys() == new.keys() and all(_same_body(shown[u], new[u]) for u in new)


def _same_body(a: Frame, b: Frame) -> bool:
    return a is b or (np.array_equal(a.pos, b.pos) and np.array_equal(a.conf, b.conf))


class _CanvasView(Widget):
    """A braille drawing through Textual's line API: each row becomes one Strip of
    segments (no Text -> Content conversion), and a new drawing repaints only the rows
    whose cells changed. A body that stands still costs a drawing of the canvas, no
    repaint; a moving one repaints the rows it moved in."""

    def __init__(self, *, id: str | None = None, classes: str | None = None) -> None:
        super().__init__(id=id, classes=classes)
        self._rows: list[Row] = []
        self._rows_size: tuple[int, int] | None = None
        self._strips: dict[int, Strip] = {}
        self._base: Style | None = None  # the widget's own style, under every run

    def _draw(self) -> list[Row]:
        raise NotImplementedError

    def _redraw(self) -> None:
        rows = self._draw()
        size = (self.size.width, self.size.height)
        old = self._rows
        self._rows = rows
        if size != self._rows_size or len(old) != len(rows):
            self._rows_size = size
            self._strips.clear()
            self.refresh()
            return
        changed = [y for y, (a, b) in enumerate(zip(old, rows, strict=True)) if a != b]
        if not changed:
            return
        for y in changed:
            self._strips.pop(y, None)
        width = self.content_region.width
        self.refresh(*(Region(0, y, width, 1) for y in changed))

    def on_resize(self) -> None:
        self._redraw()

    def render_line(self, y: int) -> Strip:
        if (self.size.width, self.size.height) != self._rows_size:
            self._rows = self._draw()
            self._rows_size = (self.size.width, self.size.height)
            self._strips.clear()
        strip = self._strips.get(y)
        if strip is None:
            runs = self._rows[y] if 0 <= y < len(self._rows) else ()
            if self._base is None:
                self._base = self.rich_style
            base = self._base
            segments = [Segment(text, base + _rich_style(style)) for text, style in runs]
            length = sum(len(text) for text, _ in runs)  # one cell per character, always
            strip = Strip(segments, length)
            if length != self.size.width:
                strip = strip.adjust_cell_length(self.size.width, base)
            self._strips[y] = strip
        return strip

    def refresh(self, *regions: Region, **kwargs: Any) -> _CanvasView:
        if not regions:  # all of it (a new theme, a resize...): the strips are made again
            self._strips.clear()
            self._base = None
        return super().refresh(*regions, **kwargs)

    def render(self) -> Text:
        """The drawing as a Text (what the rows show; tests read it)."""
        return rows_text(self._draw())


class SkeletonView(_CanvasView):
    """The latest skeleton of every user, from the front; redrawn when frames change."""

    def __init__(self, *, id: str | None = None, classes: str | None = None) -> None:
        super().__init__(id=id, classes=classes)
        self._frames: dict[int, Frame] = {}
        self._floor: float | None = None

    def show(self, frames: Mapping[int, Frame]) -> None:
        """Draw these frames (one per user); nothing happens if they are the ones shown."""
        if _same_frames(self._frames, frames):
            return
        self._frames = dict(frames)
        feet = [f.pos[list(_FEET), 1].min() for f in self._frames.values() if f.tracked]
        if feet:
            lowest = float(min(feet))
            # The floor moves slowly (feet are on it), so the view does not jitter.
            self._floor = lowest if self._floor is None else 0.9 * self._floor + 0.1 * lowest
        self._redraw()

    def _draw(self) -> list[Row]:
        canvas = BrailleCanvas(self.size.width, self.size.height)
        if not self._frames:
            canvas.text(1, 0, "no one in view", "italic grey50")
            return canvas.row_runs()
        floor = (self._floor if self._floor is not None else -1.0) - 0.05
        draw_front(canvas, self._frames.values(), floor)
        return canvas.row_runs()


class TopView(_CanvasView):
    """Where each user stands in the 180 x 240 cm user area, seen from above."""

    def __init__(self, *, id: str | None = None, classes: str | None = None) -> None:
        super().__init__(id=id, classes=classes)
        self._frames: dict[int, Frame] = {}
        self._area = user_area()

    def show(self, frames: Mapping[int, Frame]) -> None:
        if _same_frames(self._frames, frames):
            return
        self._frames = dict(frames)
        self._redraw()

    def _draw(self) -> list[Row]:
        canvas = BrailleCanvas(self.size.width, self.size.height)
        draw_top(canvas, self._frames.values(), self._area)
        return canvas.row_runs()
