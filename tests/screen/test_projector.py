"""The projector task: key map, events → callbacks, headless recording, a window on SDL's dummy driver."""

from __future__ import annotations

import asyncio
import functools
import logging
import math
from pathlib import Path

import pygame
import pytest

from avantsatie.config import Config
from avantsatie.latest import Latest
from avantsatie.messages import DeviceStatus, Expression, ScreenKind, ScreenState
from avantsatie.music.keys import KeyLayout
from avantsatie.screen.projector import ROBOT_VIEW_ASPECT, Projector, key_labels, keyboard_note
from avantsatie.screen.robot_view import RobotViewState


def _fast(config: Config, **screen: object) -> Config:
    return config.model_copy(update={"screen": config.screen.model_copy(update={"fps": 200.0, **screen})})


def _view_state(config: Config) -> RobotViewState:
    angles = tuple(math.radians(a) for a in config.robot.expressions.warm_deg)
    return RobotViewState(angles, (0.0, 0.0, 2.6), (0.0, 1.6, 2.6), Expression.WARM)


def test_key_map_plays_two_octaves_from_the_lowest_c() -> None:
    assert keyboard_note(pygame.K_z, 60, 84) == 60
    assert keyboard_note(pygame.K_s, 60, 84) == 61
    assert keyboard_note(pygame.K_m, 60, 84) == 71
    assert keyboard_note(pygame.K_q, 60, 84) == 72
    assert keyboard_note(pygame.K_i, 60, 84) == 84
    assert keyboard_note(pygame.K_9, 60, 84) is None  # C#6 is off this piano
    assert keyboard_note(pygame.K_z, 62, 84) is None and keyboard_note(pygame.K_x, 62, 84) == 62
    assert keyboard_note(pygame.K_a, 60, 84) is None
    labels = key_labels(60, 84)
    assert len(labels) == 25 and labels[60] == "z" and labels[84] == "i"


def _projector(config: Config, **kw: object) -> tuple[Projector, list[tuple[str, object]]]:
    calls: list[tuple[str, object]] = []
    projector = Projector(
        config,
        lambda: ScreenState(ScreenKind.START),
        DeviceStatus,
        on_quit=lambda: calls.append(("quit", None)),
        on_key_note=lambda note, on: calls.append(("note", (note, on))),
        on_player_move=lambda x, z: calls.append(("move", (x, z))),
        **kw,  # type: ignore[arg-type]
    )
    return projector, calls


def test_keyboard_events_become_note_callbacks(config: Config) -> None:
    projector, calls = _projector(config)
    down = pygame.event.Event(pygame.KEYDOWN, key=pygame.K_z)
    projector.handle_event(down)
    projector.handle_event(down)  # held: no second note-on
    projector.handle_event(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_w))
    projector.handle_event(pygame.event.Event(pygame.KEYUP, key=pygame.K_z))
    projector.handle_event(pygame.event.Event(pygame.WINDOWFOCUSLOST))
    projector.handle_event(pygame.event.Event(pygame.KEYUP, key=pygame.K_w))  # already released
    projector.handle_event(pygame.event.Event(pygame.QUIT))
    projector.handle_event(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_ESCAPE))
    assert calls == [
        ("note", (60, True)),
        ("note", (74, True)),
        ("note", (60, False)),
        ("note", (74, False)),
        ("quit", None),
        ("quit", None),
    ]


async def test_headless_without_recording_draws_nothing_and_stops(config: Config) -> None:
    projector, _ = _projector(config, headless=True)
    task = asyncio.create_task(projector.run())
    await asyncio.sleep(0.05)
    assert not task.done() and not pygame.display.get_init()
    projector.stop()
    await asyncio.wait_for(task, 5)
    assert projector.frames_drawn == 0


async def _run_until(projector: Projector, done: object, limit_s: float = 20.0) -> None:
    task = asyncio.create_task(projector.run())
    async with asyncio.timeout(limit_s):
        while not done():  # type: ignore[operator]
            await asyncio.sleep(0.01)
    projector.stop()
    await asyncio.wait_for(task, limit_s)


async def test_headless_recording_writes_frames_of_projector_and_robot_view(
    config: Config, tmp_path: Path
) -> None:
    cfg = _fast(config, window_scale=0.25)
    state = Latest(ScreenState(ScreenKind.START))
    projector = Projector(
        cfg,
        state.get,
        DeviceStatus,
        robot_view=lambda: _view_state(cfg),
        headless=True,
        record_dir=tmp_path,
        record_fps=50.0,
    )
    await _run_until(projector, lambda: projector.frames_recorded >= 3)
    frames = sorted(tmp_path.glob("frame_*.png"))
    assert len(frames) == projector.frames_recorded >= 3
    height = round(1080 * 0.25)
    size = pygame.image.load(str(frames[0])).get_size()
    assert size == (round(1920 * 0.25) + round(height * ROBOT_VIEW_ASPECT), height)
    assert not pygame.display.get_init()  # headless never opens a window


async def test_window_on_the_dummy_driver_draws_and_maps_the_mouse(config: Config) -> None:
    cfg = _fast(config, window_scale=0.3)
    projector, calls = _projector(cfg, robot_view=lambda: _view_state(cfg))
    await _run_until(projector, lambda: projector.frames_drawn >= 2)
    assert not pygame.display.get_init()  # closed on the way out
    # The plan view's projection is known after a frame: a click on a key moves the player there.
    assert projector._robot_view is not None and projector._robot_view.plan is not None
    plan = projector._robot_view.plan
    key = KeyLayout(cfg.piano).center_m(67)
    projector.handle_event(pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1, pos=plan.to_px(key)))
    ((kind, (x, z)),) = calls
    assert kind == "move" and abs(x - key[0]) < 0.05 and abs(z - key[2]) < 0.05
    projector.handle_event(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_TAB))  # projector alone
    assert not projector.show_robot_view
    projector.handle_event(pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1, pos=plan.to_px(key)))
    assert len(calls) == 1  # no robot view, no player moves


async def test_a_frame_that_cannot_be_saved_is_counted_and_logged_and_recording_goes_on(
    config: Config, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    real_save = pygame.image.save
    attempts: list[str] = []

    def every_other_fails(surface: pygame.Surface, path: str) -> None:
        attempts.append(path)
        if len(attempts) % 2 == 0:
            raise pygame.error("No space left on device")
        real_save(surface, path)

    monkeypatch.setattr(pygame.image, "save", every_other_fails)
    cfg = _fast(config, window_scale=0.1)
    projector = Projector(
        cfg,
        lambda: ScreenState(ScreenKind.START),
        DeviceStatus,
        headless=True,
        record_dir=tmp_path,
        record_fps=50.0,
    )
    with caplog.at_level(logging.INFO, logger="avantsatie.screen.projector"):
        await _run_until(projector, lambda: projector.frames_failed >= 2 and projector.frames_recorded >= 2)
    saved = sorted(p.name for p in tmp_path.glob("frame_*.png"))
    assert len(saved) == projector.frames_recorded
    assert projector.frames_recorded + projector.frames_failed == len(attempts)
    assert projector.last_record_error == "error: No space left on device"
    errors = [r.getMessage() for r in caplog.records if r.levelno == logging.ERROR]
    assert "frame_000001.png not saved: error: No space left on device" in errors[0]
    assert len(errors) == 2  # one line per new reason, and the tally at the end
    assert f"{projector.frames_failed} of {len(attempts)} frames could not be saved" in errors[-1]


def test_bad_record_rate_is_rejected(config: Config) -> None:
    with pytest.raises(ValueError, match="record_fps must be > 0"):
        Projector(config, lambda: ScreenState(ScreenKind.START), DeviceStatus, record_fps=0)


async def test_a_save_that_finished_in_the_stopping_pass_is_in_the_tally(
    config: Config, tmp_path: Path
) -> None:
    # The race a busy machine hits: the worker's save is done, its counting callback still queued, when the
    # projector stops. The tally must include it.
    projector = Projector(
        config, lambda: ScreenState(ScreenKind.START), DeviceStatus, headless=True, record_dir=tmp_path
    )
    saving: asyncio.Future[None] = asyncio.get_running_loop().create_future()
    saving.add_done_callback(functools.partial(projector._saved, tmp_path / "frame_000000.png"))
    saving.set_exception(OSError(28, "No space left on device"))
    projector._saving = saving
    await projector._last_save()
    assert projector.frames_failed == 1
