"""The review's two drawn videos, with the projector's own drawing code: the robot view (side, front and
from above: screen/robot_view.py) posed from servo_goals.csv, and the projector screen (screen/draw.py)
from the replayed screens. Both start at session time 0 and are drawn every 1/fps s, so that they keep
the webcam video's time; a picture that did not change adds no frame (the last one stays on, up to a
second). Drawn headless (SDL's dummy video driver), encoded by recording.encoder from pygame's own RGB
bytes (no copy to BGR; a picture is compared with the last one as bytes, not hashed).
"""

from __future__ import annotations

import bisect
import csv
import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from avantsatie.config import Config
from avantsatie.devices.servos.goal_log import read_goal_log
from avantsatie.messages import Expression, Vec3
from avantsatie.music.keys import KeyLayout
from avantsatie.recording.encoder import KEYFRAME_S, Codec, VideoFile
from avantsatie.review.screens import Shown

Progress = Callable[[int, int], None]
PRESSED_S = 0.4  # a key is drawn pressed this long after the note


def _surface_rgb(surface: Any) -> bytes:
    """The surface's pixels, RGB, row by row."""
    import pygame

    return bytes(pygame.image.tobytes(surface, "RGB"))


class _Held:
    """A value that changes at given times: the one at or before t (sample and hold)."""

    def __init__(self, times: Sequence[float], values: Sequence[Any], before: Any) -> None:
        self.times = list(times)
        self.values = list(values)
        self.before = before

    def at(self, t: float) -> Any:
        i = bisect.bisect_right(self.times, t) - 1
        return self.values[i] if i >= 0 else self.before


def _player_positions(folder: Path, events: Sequence[dict[str, Any]], config: Config) -> _Held:
    """Where the player stood: the simulated world's head when there is one, else the key last played."""
    start: Vec3 = (config.sim.start_position_m[0], 0.0, config.sim.start_position_m[2])
    world = folder / "sim_world.csv"
    if world.is_file():
        with open(world, encoding="utf-8", newline="") as f:
            rows = list(csv.DictReader(f))
        return _Held(
            [float(r["t_s"]) for r in rows],
            [(float(r["head_x_m"]), 0.0, float(r["head_z_m"])) for r in rows],
            start,
        )
    layout = KeyLayout(config.piano)
    times, places = [], []
    for e in events:
        note = (
            e.get("played", e.get("note")) if e.get("type") in ("guess", "start_key", "repeat_note") else None
        )
        if note is not None and int(note) in layout.notes:
            x, _, z = layout.center_m(int(note))
            times.append(float(e["t"]))
            places.append((x, 0.0, z))
    return _Held(times, places, start)


def render_robot(
    folder: Path,
    events: Sequence[dict[str, Any]],
    config: Config,
    out: Path,
    *,
    end_s: float,
    fps: float,
    size: tuple[int, int],
    codec: Codec,
    progress: Progress | None = None,
) -> int:
    """The robot view video from `folder/servo_goals.csv`; how many frames."""
    import pygame

    from avantsatie.screen.layout import FontBook
    from avantsatie.screen.projector import key_labels
    from avantsatie.screen.robot_view import RobotView, RobotViewState

    names, times, angles = read_goal_log(folder / "servo_goals.csv")
    rest = tuple(math.radians(a) for a in config.robot.rest_deg)
    if len(names) != len(rest):
        raise ValueError(
            f"{folder / 'servo_goals.csv'}: {len(names)} joints (expected the config's {len(rest)})"
        )
    pose = _Held(
        times, [tuple(rest[j] if math.isnan(a) else a for j, a in enumerate(row)) for row in angles], rest
    )
    robot = [e for e in events if e.get("type") == "robot"]
    expression = _Held(
        [float(e["t"]) for e in robot],
        [Expression(e.get("expression", "neutral")) for e in robot],
        Expression.NEUTRAL,
    )
    notes = [
        (float(e["t"]), int(e.get("played", e.get("note", 0))))
        for e in events
        if e.get("type") in ("guess", "start_key", "repeat_note")
    ]
    note_times = [t for t, _ in notes]
    player = _player_positions(folder, events, config)
    condition = next((str(e.get("condition")) for e in events if e.get("type") == "session_start"), "")
    pygame.font.init()
    view = RobotView(config, FontBook(), key_labels(config.piano.lowest_midi, config.piano.highest_midi))
    surface = pygame.Surface(size)
    return _encode_frames(
        out,
        codec,
        size,
        fps,
        end_s,
        lambda t: _draw_robot(
            view, surface, RobotViewState, pose, player, expression, notes, note_times, condition, t
        ),
        progress,
    )


def _draw_robot(
    view: Any,
    surface: Any,
    state_type: Any,
    pose: _Held,
    player: _Held,
    expression: _Held,
    notes: Sequence[tuple[float, int]],
    note_times: Sequence[float],
    condition: str,
    t: float,
) -> bytes:
    first = bisect.bisect_left(note_times, t - PRESSED_S)
    last = bisect.bisect_right(note_times, t)
    pressed = tuple(n for _, n in notes[first:last])
    state = state_type(pose.at(t), player.at(t), None, expression.at(t), pressed, f"{condition} · {t:7.1f} s")
    view.draw(surface, state)
    return _surface_rgb(surface)


def render_screens(
    shown: Sequence[Shown],
    config: Config,
    out: Path,
    *,
    end_s: float,
    fps: float,
    size: tuple[int, int],
    codec: Codec,
    language: str | None = None,
    progress: Progress | None = None,
) -> int:
    """The projector screen video from the replayed screens; how many frames."""
    import pygame

    from avantsatie.screen.draw import draw_screen
    from avantsatie.screen.layout import FontBook
    from avantsatie.screen.texts import texts_for

    texts = texts_for(config, language)
    pygame.font.init()
    fonts = FontBook()
    surface = pygame.Surface(size)
    held = _Held([s.t_s for s in shown], list(shown), shown[0])

    def draw(t: float) -> bytes:
        now: Shown = held.at(t)
        draw_screen(surface, now.state, now.status, texts, fonts, t_s=t - now.t_s)
        return _surface_rgb(surface)

    return _encode_frames(out, codec, size, fps, end_s, draw, progress)


def _encode_frames(
    out: Path,
    codec: Codec,
    size: tuple[int, int],
    fps: float,
    end_s: float,
    draw: Callable[[float], bytes],
    progress: Progress | None,
) -> int:
    count = max(1, math.floor(end_s * fps) + 1)
    video = VideoFile(out, codec, size, fps=fps, quality=32, fast=True)
    last: bytes = b""
    last_s = -math.inf
    try:
        for k in range(count):
            t = k / fps
            picture = draw(t)
            if picture != last or t - last_s >= KEYFRAME_S or k == count - 1:  # a still picture: no new frame
                rgb = np.frombuffer(picture, dtype=np.uint8).reshape(size[1], size[0], 3)
                video.frame(rgb, t, order="rgb")
                last, last_s = picture, t
            if progress is not None and (k % 50 == 0 or k == count - 1):
                progress(k + 1, count)
    finally:
        video.close()
    return count


def headless() -> None:
    """Draw without a display (the review runs anywhere)."""
    os.environ["SDL_VIDEODRIVER"] = "dummy"
