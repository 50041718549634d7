"""The game task: the thin asyncio shell around the pure `Game`.

Notes are queued and never dropped, and each is judged at its arrival stamp (re-stamped on the session's
clock), not when the loop drains it: a busy loop must not move a note out of a feedback lock or a key's
debounce, nor into one. The session's events are written when handled, so they stay in time order.
Commands become latest-value signals (screen, robot intent), sounds, session events and one pending timer
on the shared clock.
"""

from __future__ import annotations

import asyncio
import dataclasses
import logging
from collections.abc import Callable

from avantsatie.clock import Clock
from avantsatie.game.measures import LevelMeasures
from avantsatie.game.session import SessionLog
from avantsatie.game.session_clock import SessionClock
from avantsatie.game.state import (
    Begin,
    CheckAbandoned,
    Event,
    Game,
    GameOver,
    Log,
    PlayNote,
    Schedule,
    SetRobot,
    ShowScreen,
    TimerFired,
)
from avantsatie.latest import Latest
from avantsatie.messages import NoteEvent, RobotIntent, ScreenState
from avantsatie.notes import note_name

logger = logging.getLogger(__name__)

_STOP = object()  # `stop()`: end the run where the game stands


class GameRunner:
    """Runs a Game on a clock until it is over; `run()` returns the final measures."""

    def __init__(
        self,
        game: Game,
        clock: Clock,
        session: SessionLog,
        screen: Latest[ScreenState],
        intent: Latest[RobotIntent],
        play_note: Callable[[int, float], None],
        on_log: Callable[[Log], None] | None = None,
    ) -> None:
        self.game = game
        self.clock = clock
        self.session = session
        self.screen = screen
        self.intent = intent
        self.play_note = play_note
        self.on_log = on_log
        self._events: asyncio.Queue[Event] = asyncio.Queue()
        self._timer: asyncio.Task[None] | None = None
        self._watchdog: asyncio.Task[None] | None = None
        self._watch_at: float | None = None
        self.measures: tuple[LevelMeasures, ...] = ()
        self.abandoned = False

    def note(self, event: NoteEvent) -> None:
        """Queue a piano event (called from the piano task; never blocks, never drops)."""
        self._events.put_nowait(event)

    def stop(self) -> None:
        """End `run()` where the game stands (the operator aborts); events queued before are handled."""
        self._events.put_nowait(_STOP)  # type: ignore[arg-type]

    def _arrival(self, event: NoteEvent) -> float:
        """When a note arrived, in game time (its stamp is on the process clock); never later than now."""
        stamp = self.clock.at(event.t) if isinstance(self.clock, SessionClock) else event.t
        return min(stamp, self.clock.now())

    async def _fire_at(self, schedule: Schedule) -> None:
        await self.clock.sleep_until(schedule.at_s)
        self._events.put_nowait(TimerFired(schedule.token))

    async def _check_at(self, at_s: float) -> None:
        await self.clock.sleep_until(at_s)
        self._events.put_nowait(CheckAbandoned())

    def _watch(self) -> None:
        """Keep one watchdog armed at the game's abandon deadline (the rule itself is the Game's)."""
        at = self.game.abandon_at
        if at == self._watch_at:
            return
        if self._watchdog is not None:
            self._watchdog.cancel()
            self._watchdog = None
        self._watch_at = at
        if at is not None:
            self._watchdog = asyncio.create_task(self._check_at(at), name="game-abandon-watchdog")

    def _execute(self, commands: list) -> bool:
        over = False
        for command in commands:
            if isinstance(command, Log):
                self.session.write(command.type, command.t, **command.fields)
                if self.on_log is not None:
                    self.on_log(command)
            elif isinstance(command, ShowScreen):
                self.screen.set(command.state)
            elif isinstance(command, SetRobot):
                self.intent.set(command.intent)
            elif isinstance(command, PlayNote):
                self.play_note(command.note, command.duration_s)
            elif isinstance(command, Schedule):
                if self._timer is not None:
                    self._timer.cancel()
                self._timer = asyncio.create_task(self._fire_at(command), name="game-timer")
            elif isinstance(command, GameOver):
                self.measures = command.measures
                self.abandoned = command.abandoned
                over = True
        return over

    async def run(self) -> tuple[LevelMeasures, ...]:
        try:
            self._execute(self.game.handle(Begin(), self.clock.now()))
            self._watch()
            while True:
                event = await self._events.get()
                if event is _STOP:
                    return self.measures
                if isinstance(event, NoteEvent) and event.on:
                    logger.debug("piano: %s on channel %d", note_name(event.note), event.channel)
                if isinstance(event, NoteEvent):  # judged at its arrival, logged now (the log stays in order)
                    event = dataclasses.replace(event, t=self._arrival(event))
                if self._execute(self.game.handle(event, self.clock.now())):
                    return self.measures
                self._watch()
        finally:
            pending = [t for t in (self._timer, self._watchdog) if t is not None]
            for task in pending:
                task.cancel()
            await asyncio.gather(*pending, return_exceptions=True)
