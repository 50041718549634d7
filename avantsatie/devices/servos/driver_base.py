"""What both servo drivers share (`ServoBus`, `AdelinoBoard`): online or offline, the callbacks that say so,
the fault counters, coming back within the session, and the safe end.

    offline  → the driver makes the robot safe its own way (`_make_safe`), `on_offline(reason)`
    back     → the device answers again (`_come_back` says from which pose it holds): `on_online(detail)`,
               and every goal goes through a motion filter from that pose until it has caught up with
               the controller, so a board that rebooted to 1500 µs, or servos that sagged while limp,
               rejoin the controller's motion without a jump.

A fault from outside (`take_offline`: the posture solver keeps failing) and faults the device itself must
not be woken from (a servo's hardware shutdown, a board that echoes what it was not told) stay offline
until the next start. The fault counters are changed from the loop and from a driver's own threads (the
board's keep-alive), so under one lock.
"""

from __future__ import annotations

import asyncio
import dataclasses
import logging
import math
import threading
from collections.abc import Callable, Sequence
from typing import Generic, Self, TypeVar

from avantsatie.clock import Clock
from avantsatie.config import FilterConfig
from avantsatie.devices.servos.serial_link import SerialLink, SimulatedPeer, close_port
from avantsatie.robot.motion_filter import MotionFilter

logger = logging.getLogger(__name__)

REJOIN_TOLERANCE_RAD = math.radians(0.5)  # the rejoin filter hands over once this near the controller

Faults = TypeVar("Faults")


class ServoDriverBase(Generic[Faults]):
    """Online state, callbacks, fault counters by key, the rejoin filter and the recovery loop."""

    DEVICE = "servo driver"

    def __init__(
        self,
        clock: Clock,
        port: str,
        fault_keys: Sequence[int],
        empty_faults: Callable[[], Faults],
        *,
        min_rad: Sequence[float],
        max_rad: Sequence[float],
        motion_filter: FilterConfig | None,
        control_rate_hz: float,
        reconnect_s: float,
        on_offline: Callable[[str], None] | None,
        on_online: Callable[[str], None] | None,
    ) -> None:
        self.port = port
        self.online = False
        self.offline_reason: str | None = None
        self.offline_event = asyncio.Event()
        self.comebacks = 0  # times the device came back within the session
        self._clock = clock
        self._on_offline = on_offline
        self._on_online = on_online
        self._faults: dict[int, Faults] = {key: empty_faults() for key in fault_keys}
        self._faults_lock = threading.Lock()
        self._min_rad = tuple(min_rad)
        self._max_rad = tuple(max_rad)
        self._filter_config = motion_filter or FilterConfig()
        self._control_rate_hz = control_rate_hz
        self._reconnect_s = reconnect_s
        self._rejoin: MotionFilter | None = None
        self._recoverable = True
        self._offline_since_s = -math.inf  # on the clock: the session's seconds, as its events
        self._closed = False

    # --- fault counters (any thread) -------------------------------------------------------------

    @property
    def faults(self) -> dict[int, Faults]:
        """Fault counters by key (a snapshot)."""
        with self._faults_lock:
            return dict(self._faults)

    def _count(self, key: int, **increments: int) -> None:
        """Add to one key's counters (from the loop or a driver's thread)."""
        with self._faults_lock:
            current = self._faults.get(key)
            if current is not None:
                changes = {name: getattr(current, name) + n for name, n in increments.items()}
                self._faults[key] = dataclasses.replace(current, **changes)  # type: ignore[type-var]

    def _set_faults(self, key: int, faults: Faults) -> None:
        with self._faults_lock:
            self._faults[key] = faults

    # --- offline, and back -----------------------------------------------------------------------

    async def take_offline(self, reason: str) -> None:
        """A fault outside the device (the posture solver keeps failing): offline as a device fault is, and
        not back before the next start (nothing would drive it)."""
        await self._go_offline(reason, recoverable=False)

    async def _go_offline(self, reason: str, *, recoverable: bool = True) -> None:
        """Make the robot safe the driver's way, then say so; the game goes on."""
        if not self.online:
            return
        self.online = False
        self._recoverable = recoverable and not self._closed
        self.offline_reason = reason
        self._offline_since_s = self._clock.now()
        self._rejoin = None
        logger.error("robot offline: %s", reason)
        await self._make_safe(reason)
        self.offline_event.set()
        if self._on_offline is not None:
            try:
                self._on_offline(reason)
            except Exception:
                logger.exception("on_offline callback failed")

    async def _make_safe(self, reason: str) -> None:
        """The driver's safe state after a fault (torque off; the board's park)."""
        raise NotImplementedError

    async def _watch(self) -> None:
        """While online: the driver's link check; returns once offline or closed."""
        raise NotImplementedError

    async def _come_back(self) -> tuple[float, ...] | None:
        """While offline: retry until the device answers again and holds a pose (returned, joint radians),
        with the driver's own checks done; None once closed."""
        raise NotImplementedError

    def _back_online(self, held_rad: Sequence[float]) -> None:
        """The device answers again: online, and the goals rejoin the controller from `held_rad`."""
        away_s = self._clock.now() - self._offline_since_s
        self._rejoin = MotionFilter.from_config(
            self._filter_config, self._min_rad, self._max_rad, self._control_rate_hz, list(held_rad)
        )
        self.online = True
        self.offline_event.clear()
        self.comebacks += 1
        detail = (
            f"back online after {away_s:.1f} s (was: {self.offline_reason}); rejoining the controller"
            f" from {[round(math.degrees(a), 1) for a in held_rad]}°"
        )
        self.offline_reason = None
        logger.warning("%s on %s: %s", self.DEVICE, self.port, detail)
        if self._on_online is not None:
            try:
                self._on_online(detail)
            except Exception:
                logger.exception("on_online callback failed")

    def _through_rejoin(self, angles_rad: Sequence[float]) -> Sequence[float]:
        """The goals to send: the controller's, or, after a come-back, one filter step towards them until the
        filter has caught up (then it steps aside)."""
        rejoin = self._rejoin
        if rejoin is None:
            return angles_rad
        clamped = [
            min(hi, max(lo, a)) for a, lo, hi in zip(angles_rad, self._min_rad, self._max_rad, strict=True)
        ]
        stepped = [float(a) for a in rejoin.step(clamped)]
        if all(abs(a - b) <= REJOIN_TOLERANCE_RAD for a, b in zip(stepped, clamped, strict=True)):
            self._rejoin = None
            logger.info("%s on %s: rejoined the controller", self.DEVICE, self.port)
        return stepped

    @property
    def rejoining(self) -> bool:
        """Whether goals still go through the come-back's filter."""
        return self._rejoin is not None

    async def run_status_polls(self) -> None:
        """The driver's link check while online; while offline, its recovery, back to the check once the
        device answers (a task for the session, both protocols alike); returns when closed or offline for
        good."""
        while not self._closed:
            if self.online:
                await self._watch()
                continue
            if not self._recoverable:
                return
            held = await self._come_back()
            if held is None or self._closed:
                return
            self._back_online(held)

    # --- the end ---------------------------------------------------------------------------------

    @property
    def peer(self) -> SimulatedPeer | None:
        """The simulated device at the other end, when the driver owns it (closed after the port)."""
        raise NotImplementedError

    def _serial_link(self) -> SerialLink | None:
        raise NotImplementedError

    async def _end_safely(self, was_online: bool) -> None:
        """The driver's safe end before its port closes (torque off; the board's hold frame)."""
        raise NotImplementedError

    async def close(self) -> None:
        """End safely (bounded time), then close the port and the device the driver owns; idempotent."""
        if self._closed:
            return
        self._closed = True
        was_online, self.online = self.online, False
        try:
            await self._end_safely(was_online)
        finally:
            await close_port(self._serial_link(), self.peer, self.DEVICE, self.port)

    async def __aenter__(self) -> Self:
        return self

    async def __aexit__(self, *exc_info: object) -> None:
        await self.close()
