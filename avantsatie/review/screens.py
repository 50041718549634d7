"""What the projector showed when, rebuilt from the events by playing them again through the game.

The game is a pure state machine (game/state.py): fed the same notes at the same session times, with its
timers fired when it asked for them, it shows the same screens. The screens it shows are checked against
the `screen` events the session logged (and shown at their logged times); should they differ (the
pieces or the game's settings changed since), the logged ones are used as they are (their level, part,
note and highlight, without the notes).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from avantsatie.config import Condition, Config
from avantsatie.game.state import Begin, CheckAbandoned, Command, Game, Schedule, ShowScreen, TimerFired
from avantsatie.messages import DeviceStatus, NoteEvent, ScreenKind, ScreenState
from avantsatie.music.scores import Piece

logger = logging.getLogger(__name__)

NOTE_ON = {"start_key": "note", "guess": "played", "repeat_note": "played", "note_ignored": "note"}
OUTSIDE_THE_GAME = {"paused"}  # notes the app turned away before the game saw them


@dataclass(frozen=True, slots=True)
class Shown:
    """From `t_s` on, the projector showed `state` with `status`'s overlays."""

    t_s: float
    state: ScreenState
    status: DeviceStatus


def _key(state: ScreenState) -> tuple[Any, ...]:
    return (state.kind.value, state.level, state.part, state.note_number, state.highlight)


def replay_screens(
    events: Sequence[dict[str, Any]], config: Config, pieces: tuple[Piece, ...]
) -> list[Shown]:
    """The screens in time order (the start screen from 0 s), with the device overlays of the time."""
    logged = [(float(e["t"]), e) for e in events if e.get("type") == "screen"]
    replayed = _play_again(events, config, pieces)
    if [_key(s) for _, s in replayed] == [_logged_key(e) for _, e in logged] and replayed:
        states = [(t, state) for (t, _), (_, state) in zip(logged, replayed, strict=True)]  # as it happened
    else:
        if logged:
            logger.warning("review: the game played again shows other screens than the session logged")
        states = [(t, _from_event(e, config)) for t, e in logged]
    if not states or states[0][0] > 0.0:
        states.insert(0, (0.0, ScreenState(ScreenKind.START)))
    return _with_status(states, events)


def _logged_key(e: dict[str, Any]) -> tuple[Any, ...]:
    return (e.get("kind"), e.get("level"), e.get("part"), e.get("note_number"), e.get("highlight"))


def _from_event(e: dict[str, Any], config: Config) -> ScreenState:
    return ScreenState(
        ScreenKind(e.get("kind", "start")),
        level=int(e.get("level") or 0),
        part=int(e.get("part") or 0),
        note_number=int(e.get("note_number") or 0),
        highlight=e.get("highlight"),
        piano_range=(config.piano.lowest_midi, config.piano.highest_midi),
    )


def _play_again(
    events: Sequence[dict[str, Any]], config: Config, pieces: tuple[Piece, ...]
) -> list[tuple[float, ScreenState]]:
    start = next((e for e in events if e.get("type") == "game_start"), None)
    session = next((e for e in events if e.get("type") == "session_start"), {})
    if start is None or not pieces:
        return []
    try:
        condition = Condition(str(start.get("condition", session.get("condition", "erik"))))
    except ValueError:
        return []
    game = Game(
        pieces, config.game, config.piano, condition, echo_player_notes=config.sound.echo_player_notes
    )
    shown: list[tuple[float, ScreenState]] = []
    timer: Schedule | None = None
    now = float(start["t"])

    def run(commands: list[Command]) -> None:
        nonlocal timer
        for command in commands:
            if isinstance(command, ShowScreen):
                shown.append((now, command.state))
            elif isinstance(command, Schedule):
                timer = command

    def fire_until(t: float) -> None:
        nonlocal now, timer
        while timer is not None and timer.at_s <= t and not game.is_over:
            due, timer = timer, None
            now = due.at_s
            run(game.handle(TimerFired(due.token), now))

    run(game.handle(Begin(), now))
    channel = config.piano.channel or 1
    for e in events:
        field = NOTE_ON.get(str(e.get("type")))
        if field is None or e.get("reason") in OUTSIDE_THE_GAME or float(e["t"]) < float(start["t"]):
            continue
        t = float(e["t"])
        fire_until(t)
        now = t
        note = NoteEvent(int(e[field]), 100, int(e.get("channel", channel)), True, t)
        run(game.handle(note, t))
    end_s = max(float(e.get("t", 0.0)) for e in events)
    fire_until(end_s)
    deadline = game.abandon_at
    if deadline is not None and deadline <= end_s:
        now = deadline
        run(game.handle(CheckAbandoned(), deadline))
    return shown


def _with_status(states: list[tuple[float, ScreenState]], events: Sequence[dict[str, Any]]) -> list[Shown]:
    """Interleave the device overlays (piano disconnected, robot offline) with the screens."""
    changes: list[tuple[float, str, str]] = []
    for e in events:
        kind = e.get("type")
        if kind in ("piano_connected", "piano_disconnected", "robot_offline", "robot_ready"):
            changes.append((float(e["t"]), str(kind), str(e.get("detail") or e.get("reason") or "")))
    out: list[Shown] = []
    status = DeviceStatus()
    marks = sorted(
        [(t, 0, s) for t, s in states] + [(t, 1, c) for t, *c in changes], key=lambda m: (m[0], m[1])
    )
    state = states[0][1]
    for t, what, value in marks:
        if what == 0:
            assert isinstance(value, ScreenState)
            state = value
        else:
            kind, detail = value  # type: ignore[misc]
            if kind == "piano_disconnected":
                status = DeviceStatus(False, status.robot_online, detail)
            elif kind == "piano_connected":
                status = DeviceStatus(True, status.robot_online, "")
            elif kind == "robot_offline":
                status = DeviceStatus(status.piano_connected, False, detail)
            elif kind == "robot_ready":
                status = DeviceStatus(status.piano_connected, True, status.detail)
        out.append(Shown(t, state, status))
    return out
