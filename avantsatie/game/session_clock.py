"""A session's own clock: game seconds since the session started, on the process's one clock, and
stopped while the operator pauses the game.

In one process that plays session after session, every session's events and measures start at 0,
and a pause neither fires the game's timers nor counts towards its measures. The robot, the camera
and the simulated world keep the process clock: the robot breathes on while the game is paused.
"""

from __future__ import annotations

import asyncio

from avantsatie.clock import Clock


class SessionClock:
    """`now()` = base time since `start`, minus the time spent paused."""

    def __init__(self, base: Clock) -> None:
        self.base = base
        self.speed = base.speed
        self._origin = base.now()
        self._paused_total = 0.0
        self._paused_at: float | None = None
        self._changed = asyncio.Event()

    @property
    def paused(self) -> bool:
        return self._paused_at is not None

    def now(self) -> float:
        base = self._paused_at if self._paused_at is not None else self.base.now()
        return base - self._origin - self._paused_total

    def at(self, base_t: float) -> float:
        """The session time of a moment on the base clock (a note's arrival stamp)."""
        base = min(base_t, self._paused_at) if self._paused_at is not None else base_t
        return base - self._origin - self._paused_total

    def pause(self) -> None:
        if self._paused_at is None:
            self._paused_at = self.base.now()
            self._wake()

    def resume(self) -> None:
        if self._paused_at is not None:
            self._paused_total += self.base.now() - self._paused_at
            self._paused_at = None
            self._wake()

    def _wake(self) -> None:
        self._changed.set()
        self._changed = asyncio.Event()

    async def sleep_until(self, t: float) -> None:
        """Until session time `t`: a pause holds the sleeper, a resume lets it go on from where it was."""
        while True:
            changed = self._changed
            if self.paused:
                await changed.wait()
                continue
            remaining = t - self.now()
            if remaining <= 0:
                await asyncio.sleep(0)
                return
            sleeper = asyncio.ensure_future(self.base.sleep(remaining))
            waiter = asyncio.ensure_future(changed.wait())
            try:
                await asyncio.wait({sleeper, waiter}, return_when=asyncio.FIRST_COMPLETED)
            finally:
                sleeper.cancel()
                waiter.cancel()
            if not self.paused and self.now() >= t:
                return

    async def sleep(self, dt: float) -> None:
        await self.sleep_until(self.now() + dt)
