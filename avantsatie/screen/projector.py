"""The projector task: the one owner of pygame's display, run as one asyncio task by the app.

`await Projector(...).run()` draws the latest ScreenState and DeviceStatus at `config.screen.fps`
in wall time (a sped-up simulation does not speed up the screen), pumps pygame's events and turns
them into callbacks: window close or Esc → `on_quit()`; the computer keyboard → `on_key_note(note,
on)` (the floor piano's key map, `KEY_MAP`); the mouse in the robot view's plan → `on_player_move(
x_m, z_m)`.

pygame 2 opens one window per process through pygame.display, so with a robot view (`--sim`) the
projector screen and the robot view are drawn side by side in that one window (Tab shows the
projector alone and back). Frames are drawn at the window's own size, since the screens' layout
is resolution independent. Headless (`headless=True`) opens no window at all: it draws only when
recording (`record_dir`: PNG frames of what the window would show, at `record_fps` wall-clock
frames per second), otherwise it just waits to be stopped. PNGs are saved in a worker thread; a
save that fails (a full disk) is counted in `frames_failed` and logged with its reason, never lost
silently, and recording goes on with the next frame.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import logging
import os
from collections.abc import Callable
from pathlib import Path

from avantsatie.clock import MonotonicClock, ticks
from avantsatie.config import Config
from avantsatie.errors import DeviceError
from avantsatie.messages import DeviceStatus, ScreenState
from avantsatie.screen.texts import texts_for

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
import pygame

from avantsatie.screen.draw import Canvas, draw_operator, draw_screen
from avantsatie.screen.layout import FontBook
from avantsatie.screen.operator import OPERATOR_KEYS, OperatorView
from avantsatie.screen.robot_view import RobotView, RobotViewState

logger = logging.getLogger(__name__)

# The computer keyboard as a piano, like a tracker or a DAW: the bottom letter row is the first
# octave from the C at or below the floor piano's lowest note (Z = C, S = C#, X = D, … M = B), the
# top row the next (Q = C, 2 = C#, W = D, … I = C two octaves up), then 9 O 0 P. Keys are matched
# by the letter they type (pygame key codes), so AZERTY users find them under other letters.
KEY_MAP: dict[int, int] = {
    key: offset
    for offset, key in enumerate(
        [
            *(pygame.K_z, pygame.K_s, pygame.K_x, pygame.K_d, pygame.K_c, pygame.K_v),
            *(pygame.K_g, pygame.K_b, pygame.K_h, pygame.K_n, pygame.K_j, pygame.K_m),
            *(pygame.K_q, pygame.K_2, pygame.K_w, pygame.K_3, pygame.K_e, pygame.K_r),
            *(pygame.K_5, pygame.K_t, pygame.K_6, pygame.K_y, pygame.K_7, pygame.K_u),
            *(pygame.K_i, pygame.K_9, pygame.K_o, pygame.K_0, pygame.K_p),
        ]
    )
}
SAVE_WAIT_S = 2.0  # at the end, the frame being written may finish this long (wall seconds)
ROBOT_VIEW_ASPECT = 4 / 3  # width / height of the robot view beside the projector screen


def keyboard_note(key: int, lowest_note: int, highest_note: int) -> int | None:
    """The floor-piano note a computer key plays, or None if the key is not mapped or off the piano."""
    offset = KEY_MAP.get(key)
    if offset is None:
        return None
    note = lowest_note - lowest_note % 12 + offset
    return note if lowest_note <= note <= highest_note else None


def key_labels(lowest_note: int, highest_note: int) -> dict[int, str]:
    """Note → the computer key that plays it (for the robot view's plan of the piano)."""
    labels = {}
    for key in KEY_MAP:
        note = keyboard_note(key, lowest_note, highest_note)
        if note is not None:
            labels[note] = pygame.key.name(key)
    return labels


class Projector:
    """Draws the projector screen (and the simulated robot view) and owns pygame's display and events."""

    def __init__(
        self,
        config: Config,
        screen_state: Callable[[], ScreenState],
        device_status: Callable[[], DeviceStatus],
        *,
        robot_view: Callable[[], RobotViewState] | None = None,
        headless: bool = False,
        record_dir: Path | None = None,
        record_fps: float = 10.0,
        language: str | None = None,
        on_quit: Callable[[], None] | None = None,
        on_key_note: Callable[[int, bool], None] | None = None,
        on_player_move: Callable[[float, float], None] | None = None,
        on_operator: Callable[[str], None] | None = None,
        operator_view: Callable[[], OperatorView] | None = None,
    ) -> None:
        """Load the texts now, so a bad texts file stops the start-up, before anything moves.

        Raises:
            ConfigError: the screen texts are invalid.
        """
        if not record_fps > 0:
            raise ValueError(f"record_fps must be > 0, got {record_fps}")
        self.config = config
        self.texts = texts_for(config, language)
        self.screen_state = screen_state
        self.device_status = device_status
        self.robot_view_state = robot_view
        self.headless = headless
        self.record_dir = record_dir
        self.record_fps = record_fps
        self.on_quit = on_quit or (lambda: None)
        self.on_key_note = on_key_note
        self.on_player_move = on_player_move
        self.on_operator = on_operator  # operator keys (OPERATOR_KEYS); None: the keys do nothing
        self.operator_view = operator_view
        self.show_robot_view = robot_view is not None
        self.frames_drawn = 0
        self.frames_recorded = 0  # PNGs saved
        self.frames_failed = 0  # PNGs whose save failed (each logged, see _saved)
        self.last_record_error: str | None = None
        self.frames_not_recorded = 0  # a recording slot came while the previous PNG was still being written
        self._frame_index = 0
        self._stop = asyncio.Event()
        self._window: pygame.Surface | None = None
        self._fonts: FontBook | None = None
        self._robot_view: RobotView | None = None
        self._held: dict[int, int] = {}  # computer key → note sounding
        self._saving: asyncio.Task[None] | None = None

    # ---- life cycle -------------------------------------------------------------------------
    def stop(self) -> None:
        """Ask `run()` to return at its next frame."""
        self._stop.set()

    async def run(self) -> None:
        """Draw at config.screen.fps (wall time) until `stop()` or cancellation; closes the display after.

        Raises:
            DeviceError: a window was asked for but no display could be opened.
        """
        if self.headless and self.record_dir is None:
            await self._stop.wait()
            return
        try:
            self._open()
            await self._loop()
        finally:
            try:
                await self._last_save()
            finally:
                self._close()

    async def _last_save(self) -> None:
        """The frame being written is counted before the tally (bounded: a stuck disk is not awaited)."""
        saving = self._saving
        if saving is None:
            return
        if not saving.done():
            with contextlib.suppress(Exception):  # its failure is counted by _saved; a timeout leaves it
                await asyncio.wait_for(asyncio.shield(saving), SAVE_WAIT_S)
        # A save that has just finished is counted by its done callback, already queued on the loop: let it
        # run before the tally (on a busy machine the save often ends in the same loop pass as the task).
        await asyncio.sleep(0)

    def _open(self) -> None:
        pygame.font.init()
        self._fonts = FontBook()
        lowest, highest = self.config.piano.lowest_midi, self.config.piano.highest_midi
        if self.robot_view_state is not None:
            self._robot_view = RobotView(self.config, self._fonts, key_labels(lowest, highest))
        if self.record_dir is not None:
            self.record_dir.mkdir(parents=True, exist_ok=True)
        if self.headless:
            return
        try:
            pygame.display.init()
            pygame.display.set_caption("AvantSatie")
            self._window = self._set_mode()
        except pygame.error as err:
            raise DeviceError(
                "screen", f"cannot open a window: {err} (use --headless without a display)"
            ) from None
        logger.info(
            "projector window %dx%d (driver %s)", *self._window.get_size(), pygame.display.get_driver()
        )

    def _close(self) -> None:
        if self._held and self.on_key_note is not None:
            for note in self._held.values():
                self.on_key_note(note, False)
        self._held.clear()
        if self._window is not None:
            pygame.display.quit()
            self._window = None
        logger.info(
            "projector stopped: %d frames drawn, %d recorded, %d recording slots skipped",
            self.frames_drawn,
            self.frames_recorded,
            self.frames_not_recorded,
        )
        if self.frames_failed:
            logger.error(
                "screen recording: %d of %d frames could not be saved in %s (last: %s)",
                self.frames_failed,
                self.frames_failed + self.frames_recorded,
                self.record_dir,
                self.last_record_error,
            )

    def _frame_size(self) -> tuple[int, int]:
        """Pixel size of one frame: the projector (and the robot view beside it when shown)."""
        screen = self.config.screen
        if self._window is not None and screen.fullscreen:
            return self._window.get_size()
        height = round(screen.height * screen.window_scale)
        width = round(screen.width * screen.window_scale)
        if self.show_robot_view and self._robot_view is not None:
            width += round(height * ROBOT_VIEW_ASPECT)
        return (width, height)

    def _set_mode(self) -> pygame.Surface:
        if self.config.screen.fullscreen:
            return pygame.display.set_mode((0, 0), pygame.FULLSCREEN)
        return pygame.display.set_mode(self._frame_size())

    # ---- the frame loop -----------------------------------------------------------------------
    async def _loop(self) -> None:
        wall = MonotonicClock()
        record_period = 1.0 / self.record_fps
        next_record = 0.0
        try:
            async for _tick in ticks(wall, 1.0 / self.config.screen.fps):
                if self._stop.is_set():
                    return
                if self._window is not None:
                    self._pump_events()
                now = wall.now()
                due = self.record_dir is not None and now >= next_record
                if self._window is None and not due:
                    continue  # headless: draw only the frames that are recorded
                frame = self._draw(now)
                if self._window is not None:
                    pygame.display.flip()
                if due:
                    next_record = max(next_record + record_period, now)
                    self._record(frame)
        finally:
            if self._saving is not None:
                with contextlib.suppress(Exception):
                    await self._saving
            if self.record_dir is not None:  # the recording ends at what the screen showed last
                self._record_last(self._draw(wall.now()))

    def _draw(self, t_s: float) -> pygame.Surface:
        assert self._fonts is not None
        frame = self._window if self._window is not None else pygame.Surface(self._frame_size())
        width, height = frame.get_size()
        view = self._robot_view if self.show_robot_view else None
        if view is not None and self.robot_view_state is not None:
            view_w = min(width // 2, round(height * ROBOT_VIEW_ASPECT))
            screen_rect = pygame.Rect(0, 0, width - view_w, height)
            view_rect = pygame.Rect(screen_rect.right, 0, view_w, height)
            view.draw(frame, self.robot_view_state(), view_rect)
        else:
            screen_rect = frame.get_rect()
        projector = frame.subsurface(screen_rect)
        draw_screen(projector, self.screen_state(), self.device_status(), self.texts, self._fonts, t_s)
        if self.operator_view is not None:
            draw_operator(Canvas(projector, self.texts, self._fonts, t_s), self.operator_view())
        self.frames_drawn += 1
        return frame

    def _record(self, frame: pygame.Surface) -> None:
        if self._saving is not None and not self._saving.done():
            self.frames_not_recorded += 1
            return
        assert self.record_dir is not None
        path = self.record_dir / f"frame_{self._frame_index:06d}.png"
        self._frame_index += 1
        self._saving = asyncio.ensure_future(asyncio.to_thread(pygame.image.save, frame.copy(), str(path)))
        self._saving.add_done_callback(functools.partial(self._saved, path))

    def _record_last(self, frame: pygame.Surface) -> None:
        """The last frame, saved on the way out (no worker thread: the task is ending)."""
        assert self.record_dir is not None
        path = self.record_dir / f"frame_{self._frame_index:06d}.png"
        self._frame_index += 1
        saving: asyncio.Future[None] = asyncio.get_running_loop().create_future()
        try:
            pygame.image.save(frame, str(path))
            saving.set_result(None)
        except Exception as err:  # counted and logged as every frame is
            saving.set_exception(err)
        self._saved(path, saving)

    def _saved(self, path: Path, saving: asyncio.Future[None]) -> None:
        """Count the save; a failure is logged with its reason (once per new reason, not per frame)."""
        error = "cancelled" if saving.cancelled() else saving.exception()
        if error is None:
            self.frames_recorded += 1
            return
        self.frames_failed += 1
        reason = error if isinstance(error, str) else f"{type(error).__name__}: {error}"
        if reason != self.last_record_error:
            logger.error("screen recording: %s not saved: %s", path, reason)
        self.last_record_error = reason

    # ---- events -------------------------------------------------------------------------------
    def _pump_events(self) -> None:
        for event in pygame.event.get():
            self.handle_event(event)

    def handle_event(self, event: pygame.event.Event) -> None:
        """Turn one pygame event into the callbacks (public so tests can post events without a window)."""
        if event.type == pygame.QUIT:
            self.on_quit()
        elif event.type == pygame.KEYDOWN:
            self._key_down(event.key)
        elif event.type == pygame.KEYUP:
            note = self._held.pop(event.key, None)
            if note is not None and self.on_key_note is not None:
                self.on_key_note(note, False)
        elif event.type == pygame.WINDOWFOCUSLOST:
            for note in self._held.values():
                if self.on_key_note is not None:
                    self.on_key_note(note, False)
            self._held.clear()
        elif (event.type == pygame.MOUSEBUTTONDOWN and event.button == 1) or (
            event.type == pygame.MOUSEMOTION and event.buttons[0]
        ):
            self._move_player(event.pos)

    def _key_down(self, key: int) -> None:
        if key == pygame.K_ESCAPE:
            self.on_quit()
            return
        if self.on_operator is not None and key in OPERATOR_KEYS:
            self.on_operator(OPERATOR_KEYS[key])
            return
        if key == pygame.K_TAB and self.robot_view_state is not None:
            self.show_robot_view = not self.show_robot_view
            if self._window is not None and not self.config.screen.fullscreen:
                self._window = self._set_mode()
            return
        note = keyboard_note(key, self.config.piano.lowest_midi, self.config.piano.highest_midi)
        if note is None or key in self._held or self.on_key_note is None:
            return
        self._held[key] = note
        self.on_key_note(note, True)

    def _move_player(self, pixel: tuple[int, int]) -> None:
        if self.on_player_move is None or self._robot_view is None or not self.show_robot_view:
            return
        point = self._robot_view.floor_point(pixel)
        if point is not None:
            self.on_player_move(*point)
