"""One draw function per screen kind, and the device overlays, for the projector behind the robot.

Layout is in a 1920×1080 design grid: vertical positions scale with the screen's height, text sizes
with the smaller of the two scales, and every text goes through a text box (`layout.fit_text`) so
the tests can check that nothing overlaps or runs off, in every language. Legibility first: the
screen is read from about 4 m, so no text is smaller than 48 px at 1080p and headlines are ~100 px.
The bottom band is kept free of content for the "robot offline" banner.
"""

from __future__ import annotations

import functools
import itertools
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import pygame

from avantsatie.messages import DeviceStatus, ScreenKind, ScreenState
from avantsatie.screen.layout import (
    Align,
    Color,
    FontBook,
    Placed,
    TextBlock,
    VAlign,
    draw_block,
    fit_text,
    placed_lines,
)
from avantsatie.screen.piano_drawing import draw_marker, draw_piano, fit_keyboard

logger = logging.getLogger(__name__)

BG_TOP: Color = (12, 18, 40)
BG_BOTTOM: Color = (38, 26, 64)
CREAM: Color = (250, 243, 230)
MUTED: Color = (172, 180, 210)
DIM: Color = (84, 92, 128)
GOLD: Color = (255, 198, 62)
TEAL: Color = (86, 216, 186)
CORAL: Color = (255, 110, 94)
PANEL: Color = (24, 22, 44)

DESIGN_W, DESIGN_H = 1920, 1080
MIN_TEXT_PX = 48  # at 1080p: legible from 4 m
FOOTER_H = 130  # design px kept free for the robot-offline banner
CONTAINERS = frozenset({"panel", "banner"})  # drawn items that hold others (their texts lie inside them)
_reported_overflows: set[str] = set()


@dataclass
class Canvas:
    """One frame being drawn: surface, texts, fonts, wall time for animation, and what went where."""

    surface: pygame.Surface
    texts: Any  # ScreenTexts (kept loose so draw code can be used with any text provider in tests)
    fonts: FontBook
    t_s: float = 0.0
    placed: list[Placed] = field(default_factory=list)
    overflows: list[str] = field(default_factory=list)  # texts that did not fit their box legibly

    def __post_init__(self) -> None:
        self.w, self.h = self.surface.get_size()
        self.s = min(self.w / DESIGN_W, self.h / DESIGN_H)
        self.sy = self.h / DESIGN_H
        self.margin = self.px(90)

    def px(self, v: float) -> int:
        """A size or offset in design px (text, strokes) on this screen; positive sizes stay ≥ 1 px."""
        scaled = round(v * self.s)
        return max(1, scaled) if v > 0 else scaled

    def y(self, v: float) -> int:
        """A vertical position in design px on this screen."""
        return round(v * self.sy)

    def band(self, top: float, bottom: float, inset: float = 0.0) -> pygame.Rect:
        """A full-width band between two design heights, inside the side margins."""
        left = self.margin + self.px(inset)
        return pygame.Rect(left, self.y(top), self.w - 2 * left, self.y(bottom) - self.y(top))

    @property
    def content_bottom(self) -> int:
        return self.h - self.y(FOOTER_H)

    def text(
        self,
        text: str,
        box: pygame.Rect,
        *,
        max_px: float,
        min_px: float = MIN_TEXT_PX,
        color: Color = CREAM,
        align: Align = "center",
        valign: VAlign = "middle",
        max_lines: int | None = None,
    ) -> TextBlock:
        block = fit_text(
            self.fonts,
            text,
            box,
            max_px=self.px(max_px),
            min_px=self.px(min_px),
            align=align,
            valign=valign,
            max_lines=max_lines,
        )
        if not block.fits:
            self.overflows.append(text)
        if not block.fits and text not in _reported_overflows:
            _reported_overflows.add(text)
            logger.warning(
                "screen text does not fit its box %s at %d px: %r", tuple(box), block.size_px, text
            )
        draw_block(self.surface, self.fonts, block, color)
        self.placed.extend(placed_lines(block))
        return block

    def mark(self, role: str, rect: pygame.Rect) -> None:
        self.placed.append(Placed(role, rect.copy()))


@dataclass(frozen=True, slots=True)
class Drawn:
    """What one frame drew: the screen's items, and the overlays' (which cover the screen on purpose)."""

    screen: list[Placed]
    overlay: list[Placed]
    overflows: list[str]


@functools.lru_cache(maxsize=4)
def _background(size: tuple[int, int]) -> pygame.Surface:
    w, h = size
    surface = pygame.Surface(size)
    for row in range(h):
        f = row / max(1, h - 1)
        color = tuple(round(a + (b - a) * f) for a, b in zip(BG_TOP, BG_BOTTOM, strict=True))
        pygame.draw.line(surface, color, (0, row), (w, row))
    # Five faint staff lines across the middle: a quiet musical backdrop.
    gap = max(4, h // 36)
    top = h // 2 - 2 * gap
    for i in range(5):
        pygame.draw.line(surface, (46, 44, 82), (0, top + i * gap), (w, top + i * gap), max(1, h // 540))
    return surface


@functools.lru_cache(maxsize=4)
def _veil(size: tuple[int, int]) -> pygame.Surface:
    """A dark sheet at 85 % opacity (surface alpha: the fastest blend pygame has)."""
    veil = pygame.Surface(size)
    veil.fill((6, 8, 18))
    veil.set_alpha(215)
    return veil


def _values(state: ScreenState, texts: Any) -> dict[str, Any]:
    """Everything a template may ask for, from the state."""
    return {
        "level": state.level,
        "level_count": state.level_count,
        "part": state.part,
        "part_count": state.part_count,
        "next_level": state.level + 1,
        "ordinal": texts.ordinal(max(1, state.note_number)),
        "found": len(state.found),
        "part_length": state.part_length,
        "key": texts.note(state.start_note),
        "composer": state.composer,
        "page": state.page,
        "page_count": state.page_count,
    }


def _say(c: Canvas, state: ScreenState, name: str) -> str:
    return c.texts.text(name, **_values(state, c.texts))


# ---- shared pieces -----------------------------------------------------------------------------
def _header(c: Canvas, state: ScreenState) -> None:
    """Level on the left, part on the right, above a thin rule."""
    if state.level <= 0:
        return
    band = c.band(34, 118)
    half = band.width // 2 - c.px(20)
    left = pygame.Rect(band.left, band.top, half, band.height)
    right = pygame.Rect(band.right - half, band.top, half, band.height)
    c.text(_say(c, state, "common.level"), left, max_px=58, color=MUTED, align="left")
    if state.part > 0 and state.kind not in (ScreenKind.FULL_REPLAY, ScreenKind.LEVEL_COMPLETE):
        c.text(_say(c, state, "common.part"), right, max_px=58, color=MUTED, align="right")
    rule_y = c.y(132)
    pygame.draw.line(c.surface, DIM, (band.left, rule_y), (band.right, rule_y), c.px(3))


def _check(surface: pygame.Surface, center: tuple[int, int], r: int, color: Color, width: int) -> None:
    cx, cy = center
    points = [(cx - r * 0.5, cy + r * 0.02), (cx - r * 0.12, cy + r * 0.4), (cx + r * 0.55, cy - r * 0.38)]
    pygame.draw.lines(surface, color, False, points, width)


def _dots(
    c: Canvas, area: pygame.Rect, count: int, done: int, current: int | None, max_r: float = 44
) -> None:
    """A row of `count` circles: the first `done` ticked, `current` glowing gold, the rest waiting."""
    if count <= 0:
        return
    r = min(c.px(max_r), area.height // 2, round(area.width / (count * 2.5)))
    gap = round(r * 2.5) if count > 1 else 0
    left = area.centerx - gap * (count - 1) // 2
    pulse = 0.5 + 0.5 * math.sin(c.t_s * 2 * math.pi * 1.1)
    stroke = max(2, r // 6)
    for i in range(count):
        center = (left + i * gap, area.centery)
        if i < done:
            pygame.draw.circle(c.surface, TEAL, center, r)
            _check(c.surface, center, r, PANEL, max(3, r // 4))
        elif i == current:
            glow = round(r * (1.18 + 0.12 * pulse))
            pygame.draw.circle(c.surface, (92, 74, 40), center, glow)
            pygame.draw.circle(c.surface, GOLD, center, r)
            pygame.draw.circle(c.surface, CREAM, center, max(2, r // 3))
        else:
            pygame.draw.circle(c.surface, DIM, center, r, stroke)
    span = gap * (count - 1) + 2 * round(r * 1.3)
    c.mark(
        "dots", pygame.Rect(area.centerx - span // 2, area.centery - round(r * 1.3), span, 2 * round(r * 1.3))
    )


def _keyboard(
    c: Canvas, state: ScreenState, top: float, bottom: float, lit_note: int | None, color: Color = GOLD
) -> None:
    """The big keyboard with the highlighted key lit and an arrow above it."""
    marker_h = 70
    area = c.band(top + marker_h, bottom)
    low, high = state.piano_range
    rect = fit_keyboard(area, low, high)
    lit: dict[int, tuple[int, int, int]] = {}
    if lit_note is not None:
        pulse = 0.5 + 0.5 * math.sin(c.t_s * 2 * math.pi * 1.2)
        r, g, b = (min(255, round(v * (0.9 + 0.1 * pulse))) for v in color)
        lit[lit_note] = (r, g, b)
    keys = draw_piano(c.surface, rect, low, high, lit=lit)
    c.mark("piano", keys.bounds)
    if lit_note is not None and (lit_note in keys.white or lit_note in keys.black):
        band = pygame.Rect(rect.left, rect.top - c.y(marker_h), rect.width, c.y(marker_h) - c.px(8))
        c.mark("marker", draw_marker(c.surface, keys.rect(lit_note), band, color, c.t_s))


def _highlighted(state: ScreenState) -> int | None:
    if state.highlight is None or not 0 <= state.highlight < len(state.notes):
        return None
    return state.notes[state.highlight]


# ---- one draw function per screen ----------------------------------------------------------------
def draw_start(c: Canvas, state: ScreenState) -> None:
    """The title, a piano icon with the start key lit and named, and "Step on a D to start!"."""
    c.text(_say(c, state, "start.title"), c.band(60, 230), max_px=150, color=GOLD)
    octave_c = state.start_note - state.start_note % 12
    low, high = octave_c, octave_c + 16  # C to the E above the next C: reads as "a piano"
    area = c.band(330, 680, inset=260)
    rect = fit_keyboard(area, low, high, max_aspect=0.3)
    keys = draw_piano(
        c.surface,
        rect,
        low,
        high,
        lit={state.start_note: GOLD},
        labels={state.start_note: c.texts.note(state.start_note)},
        book=c.fonts,
        label_px=c.px(64),
    )
    c.mark("piano", keys.bounds)
    band = pygame.Rect(rect.left, rect.top - c.y(90), rect.width, c.y(90) - c.px(10))
    c.mark("marker", draw_marker(c.surface, keys.rect(state.start_note), band, GOLD, c.t_s))
    c.text(_say(c, state, "start.prompt"), c.band(715, 840), max_px=100)
    c.text(_say(c, state, "start.hint"), c.band(850, 930), max_px=56, color=MUTED)


def _eighth_note(surface: pygame.Surface, x: int, y: int, size: int, color: Color) -> None:
    """A quaver: tilted head, stem and flag (drawn, as the font has no music glyphs)."""
    head = pygame.Rect(0, 0, round(size * 0.62), round(size * 0.44))
    head.center = (x, y)
    pygame.draw.ellipse(surface, color, head)
    stem_x = head.right - max(2, size // 16)
    top = y - round(size * 1.35)
    pygame.draw.line(surface, color, (stem_x, y - size // 8), (stem_x, top), max(3, size // 9))
    flag = [
        (stem_x, top),
        (stem_x + size * 0.45, top + size * 0.45),
        (stem_x + size * 0.3, top + size * 0.85),
    ]
    pygame.draw.lines(surface, color, False, flag, max(3, size // 9))


def _adelino_icon(c: Canvas, area: pygame.Rect) -> None:
    """A friendly drawing of Adelino: base, three links, the head with its eyes, and a few notes."""
    s = min(area.width, area.height) / 560
    bx, by = area.centerx - round(60 * s), area.bottom - round(40 * s)

    def at(dx: float, dy: float) -> tuple[int, int]:
        return (round(bx + dx * s), round(by - dy * s))

    base = pygame.Rect(0, 0, round(200 * s), round(60 * s))
    base.midbottom = at(0, 0)
    pygame.draw.rect(c.surface, MUTED, base, border_radius=round(18 * s))
    joints = [at(0, 60), at(25, 190), at(95, 300), at(150, 380)]
    for a, b in itertools.pairwise(joints):
        pygame.draw.line(c.surface, CREAM, a, b, round(34 * s))
    for p in joints:
        pygame.draw.circle(c.surface, GOLD, p, round(24 * s))
    head = pygame.Rect(0, 0, round(150 * s), round(104 * s))
    head.center = at(200, 420)
    pygame.draw.rect(c.surface, CREAM, head, border_radius=round(30 * s))
    for ex in (-32, 32):
        pygame.draw.circle(
            c.surface, PANEL, (head.centerx + round((ex + 18) * s), head.centery), round(14 * s)
        )
    for i, (dx, dy) in enumerate(((-180, 330), (-120, 460), (250, 520))):
        _eighth_note(c.surface, *at(dx, dy), round((70 - 10 * i) * s), (TEAL, GOLD, MUTED)[i])
    c.mark("illustration", area)


def _piano_icon(c: Canvas, area: pygame.Rect, lit: dict[int, Color], labels: dict[int, str] | None) -> None:
    rect = fit_keyboard(area.inflate(0, -area.height // 3).move(0, area.height // 8), 60, 67, max_aspect=0.32)
    keys = draw_piano(c.surface, rect, 60, 67, lit=lit, labels=labels, book=c.fonts, label_px=c.px(60))
    if len(lit) == 1:
        band = pygame.Rect(rect.left, rect.top - c.y(80), rect.width, c.y(70))
        draw_marker(c.surface, keys.rect(next(iter(lit))), band, GOLD, c.t_s)
    c.mark("illustration", area)


def draw_instructions(c: Canvas, state: ScreenState) -> None:
    """A page of the story and how to play, with a drawing beside it."""
    pages = c.texts.pages
    index = min(max(state.page, 1), len(pages)) - 1
    page = pages[index]
    c.text(page.title, c.band(70, 230), max_px=112, color=GOLD)
    content = c.band(280, 860)
    art_w = round(content.width * 0.3)
    art = pygame.Rect(content.left, content.top, art_w, content.height)
    body = pygame.Rect(
        art.right + c.px(70), content.top, content.right - art.right - c.px(70), content.height
    )
    kind = index % 3
    if kind == 0:
        _adelino_icon(c, art)
    elif kind == 1:
        _piano_icon(c, art, {64: GOLD}, None)
    else:
        _piano_icon(c, art, {62: TEAL, 64: TEAL, 65: TEAL}, {62: "1", 64: "2", 65: "3"})
    c.text(page.body, body, max_px=66, align="left")
    if state.page_count > 0:
        c.text(_say(c, state, "instructions.page"), c.band(880, 945), max_px=48, color=MUTED)


def draw_guessing(c: Canvas, state: ScreenState) -> None:
    """ "Discover the 3rd note!", the notes of the part as circles, and how many are found."""
    _header(c, state)
    c.text(_say(c, state, "guessing.prompt"), c.band(260, 560), max_px=136, max_lines=2)
    _dots(c, c.band(610, 730), state.part_length, len(state.found), len(state.found))
    c.text(_say(c, state, "guessing.found"), c.band(770, 850), max_px=58, color=MUTED)


def draw_replay(c: Canvas, state: ScreenState) -> None:
    """The robot plays the part back: the key of the note now sounding is lit, in time with its pointing."""
    _header(c, state)
    c.text(_say(c, state, "replay.heading"), c.band(150, 285), max_px=116, color=GOLD)
    c.text(_say(c, state, "replay.body"), c.band(290, 375), max_px=64)
    _keyboard(c, state, 385, 860, _highlighted(state))
    _dots(c, c.band(880, 945), len(state.notes), state.highlight or 0, state.highlight, max_r=26)


def draw_repeat(c: Canvas, state: ScreenState) -> None:
    """The player repeats the part: the next key to step on is lit."""
    _header(c, state)
    c.text(_say(c, state, "repeat.heading"), c.band(150, 285), max_px=116, color=TEAL)
    c.text(_say(c, state, "repeat.body"), c.band(290, 375), max_px=64)
    _keyboard(c, state, 385, 860, _highlighted(state), TEAL)
    _dots(c, c.band(880, 945), len(state.notes), state.highlight or 0, state.highlight, max_r=26)


def draw_full_replay(c: Canvas, state: ScreenState) -> None:
    """The level's reward: the piece's title and composer revealed, and the whole melody to play."""
    _header(c, state)
    c.text(_say(c, state, "full_replay.heading"), c.band(140, 215), max_px=60, color=MUTED)
    c.text(state.title, c.band(215, 345), max_px=120, color=GOLD, max_lines=1)
    c.text(_say(c, state, "full_replay.composer"), c.band(345, 420), max_px=62, max_lines=1)
    c.text(_say(c, state, "full_replay.body"), c.band(425, 500), max_px=58, color=TEAL)
    _keyboard(c, state, 505, 875, _highlighted(state), TEAL)
    _dots(c, c.band(895, 945), len(state.notes), state.highlight or 0, state.highlight, max_r=22)


def _star(surface: pygame.Surface, center: tuple[int, int], r: int, color: Color) -> None:
    cx, cy = center
    points = []
    for i in range(10):
        a = -math.pi / 2 + i * math.pi / 5
        rr = r if i % 2 == 0 else r * 0.45
        points.append((cx + rr * math.cos(a), cy + rr * math.sin(a)))
    pygame.draw.polygon(surface, color, points)


def draw_level_complete(c: Canvas, state: ScreenState) -> None:
    """Stars, "Level 1 complete!", the piece, and what comes next."""
    _header(c, state)
    stars = c.band(190, 330)
    for i, (dx, r) in enumerate(((-260, 46), (0, 66), (260, 46))):
        _star(c.surface, (stars.centerx + c.px(dx), stars.centery), c.px(r), (GOLD, CREAM, GOLD)[i])
    c.mark("stars", pygame.Rect(stars.centerx - c.px(320), stars.top, c.px(640), stars.height))
    c.text(_say(c, state, "level_complete.heading"), c.band(360, 520), max_px=124, color=GOLD)
    piece = f"{state.title}  ·  {state.composer}" if state.composer else state.title
    c.text(piece, c.band(545, 630), max_px=64, max_lines=1)
    last = state.level >= state.level_count
    c.text(
        _say(c, state, "level_complete.last" if last else "level_complete.next"),
        c.band(690, 800),
        max_px=80,
        color=TEAL,
    )


def draw_closing(c: Canvas, state: ScreenState) -> None:
    """Thanks, and goodbye from Adelino."""
    c.text(_say(c, state, "closing.heading"), c.band(170, 350), max_px=128, color=GOLD)
    c.text(_say(c, state, "closing.body"), c.band(390, 600, inset=120), max_px=72)
    notes = c.band(640, 800)
    for i, dx in enumerate((-300, -100, 100, 300)):
        _eighth_note(
            c.surface,
            notes.centerx + c.px(dx),
            notes.centery + c.px(40 if i % 2 else 10),
            c.px(70),
            (TEAL, GOLD, CREAM, TEAL)[i],
        )
    c.mark("notes", pygame.Rect(notes.centerx - c.px(360), notes.top, c.px(760), notes.height))
    c.text(_say(c, state, "start.title"), c.band(830, 920), max_px=64, color=MUTED)


DRAWERS: dict[ScreenKind, Callable[[Canvas, ScreenState], None]] = {
    ScreenKind.START: draw_start,
    ScreenKind.INSTRUCTIONS: draw_instructions,
    ScreenKind.GUESSING: draw_guessing,
    ScreenKind.REPLAY: draw_replay,
    ScreenKind.REPEAT: draw_repeat,
    ScreenKind.FULL_REPLAY: draw_full_replay,
    ScreenKind.LEVEL_COMPLETE: draw_level_complete,
    ScreenKind.CLOSING: draw_closing,
}


# ---- overlays ------------------------------------------------------------------------------------
def _overlay_panel(
    c: Canvas, top: float, bottom: float, inset: float, accent: Color, radius: float = 36, border: float = 6
) -> pygame.Rect:
    """Dim the screen and draw a panel edged in `accent` over it; the panel's column for text."""
    c.surface.blit(_veil((c.w, c.h)), (0, 0))
    panel = c.band(top, bottom, inset=inset)
    pygame.draw.rect(c.surface, PANEL, panel, border_radius=c.px(radius))
    pygame.draw.rect(c.surface, accent, panel, width=c.px(border), border_radius=c.px(radius))
    c.mark("panel", panel)
    return panel.inflate(-2 * c.px(60), 0)


def _row(c: Canvas, column: pygame.Rect, top: float, height: float) -> pygame.Rect:
    """A row of a panel's column, from `top` for `height` (design pixels)."""
    return pygame.Rect(column.left, c.y(top), column.width, c.y(height))


def draw_piano_disconnected(c: Canvas, detail: str) -> None:
    """The game waits for the piano: the screen dims and a panel says so."""
    inner = _overlay_panel(c, 250, 790, 110, CORAL)
    c.text(c.texts.text("overlays.piano_disconnected"), _row(c, inner, 300, 140), max_px=96, color=CORAL)
    c.text(c.texts.text("overlays.piano_disconnected_body"), _row(c, inner, 460, 180), max_px=62)
    if detail:
        c.text(detail, _row(c, inner, 660, 90), max_px=48, color=MUTED, max_lines=1)


def _device_banner(c: Canvas, text_key: str, fill: Color, edge: Color) -> None:
    """A device is down but the game goes on: a banner in the band every screen keeps free."""
    banner = pygame.Rect(0, c.content_bottom + c.px(8), c.w, c.h - c.content_bottom - c.px(8))
    pygame.draw.rect(c.surface, fill, banner)
    pygame.draw.line(c.surface, edge, banner.topleft, banner.topright, c.px(5))
    c.mark("banner", banner)
    c.text(c.texts.text(text_key), banner.inflate(-2 * c.margin, -c.px(16)), max_px=54)


def draw_robot_offline(c: Canvas) -> None:
    """The robot is down: the game goes on without it."""
    _device_banner(c, "overlays.robot_offline", (96, 30, 36), CORAL)


def draw_camera_down(c: Canvas) -> None:
    """The camera gives no picture: the game goes on (the robot follows the piano); what went wrong is for
    the staff (the session's events and the log say it)."""
    _device_banner(c, "overlays.camera_down", (70, 52, 30), GOLD)


def draw_out_of_order(c: Canvas) -> None:
    """The installation has stopped (its sessions folder is full): nothing of the game shows through."""
    c.surface.blit(_background((c.w, c.h)), (0, 0))
    c.text(c.texts.text("overlays.out_of_order"), c.band(300, 480), max_px=128, color=CORAL)
    c.text(c.texts.text("overlays.out_of_order_body"), c.band(520, 700, inset=120), max_px=72)


def draw_screen(
    surface: pygame.Surface,
    state: ScreenState,
    status: DeviceStatus,
    texts: Any,
    fonts: FontBook,
    t_s: float = 0.0,
) -> Drawn:
    """Draw one frame of the projector: the state's screen, then any device overlay."""
    surface.blit(_background(surface.get_size()), (0, 0))
    canvas = Canvas(surface, texts, fonts, t_s)
    if status.out_of_order:
        draw_out_of_order(canvas)
        return Drawn([], canvas.placed, canvas.overflows)
    DRAWERS[state.kind](canvas, state)
    screen_items = canvas.placed
    canvas.placed = []
    if not status.piano_connected:
        draw_piano_disconnected(canvas, status.detail)
    if not status.robot_online:
        draw_robot_offline(canvas)
    elif not status.camera_connected:  # the same band: the robot's state first
        draw_camera_down(canvas)
    return Drawn(screen_items, canvas.placed, canvas.overflows)


# ---- operator overlays ([operator] enabled) ------------------------------------------------------
def draw_operator(c: Canvas, view: Any) -> None:
    """The pause panel and the help overlay (`view` is a screen.operator.OperatorView)."""
    from avantsatie.screen.operator import KEY_NAMES

    if view.paused:
        inner = _overlay_panel(c, 300, 740, 260, GOLD)
        c.text(c.texts.text("operator.paused"), _row(c, inner, 340, 150), max_px=110, color=GOLD)
        c.text(
            c.texts.text("operator.paused_body", key=KEY_NAMES["pause"]), _row(c, inner, 520, 180), max_px=60
        )
    if view.help:
        inner = _overlay_panel(c, 60, 1020, 160, TEAL, radius=30, border=5)
        c.text(c.texts.text("operator.help_title"), _row(c, inner, 90, 110), max_px=80, color=TEAL)
        names = {**KEY_NAMES, "quit": "Esc"}
        for row, action in enumerate(("help", "pause", "robot", "abort", "next", "quit")):
            c.text(
                c.texts.text(f"operator.help_{action}", key=names[action]),
                _row(c, inner, 220 + row * 100, 90),
                max_px=54,
                align="left",
                max_lines=1,
            )
        if view.session:
            c.text(
                c.texts.text(
                    "operator.session",
                    session=view.session,
                    participant=view.participant,
                    condition=view.condition,
                ),
                _row(c, inner, 860, 90),
                max_px=50,
                color=MUTED,
                max_lines=1,
            )
