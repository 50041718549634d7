"""The Adelino keep-alive thread alone holds the pose while the event loop is blocked: no task runs, so
no frame can come from the loop's own keep-alive, and the board's 500 ms watchdog must still never trip."""

from __future__ import annotations

import asyncio
import threading
import time

import pytest

from avantsatie.clock import MonotonicClock
from avantsatie.devices.servos.adelino_board import AdelinoBoard
from avantsatie.devices.servos.adelino_sim import SimAdelinoBoard
from avantsatie.devices.servos.factory import open_servo_bus
from tests.devices.test_adelino_board import CONFIG

WATCHDOG_S = 0.5  # the firmware's: no frame for this long snaps every joint to 1500 µs
BLOCKED_COMMANDS = 15  # keep-alives to wait for with the loop blocked: 1.5 s, three watchdog periods


async def test_the_keepalive_thread_alone_holds_the_pose_while_the_loop_is_blocked() -> None:
    board = await open_servo_bus(CONFIG.servos, CONFIG.robot.joints, MonotonicClock())
    sim = board.peer
    assert isinstance(board, AdelinoBoard) and isinstance(sim, SimAdelinoBoard)
    senders: list[str] = []
    async with board:
        await board.start()
        link = board._link
        assert link is not None
        real_send = link.send

        def send(data: bytes) -> bool:
            senders.append(threading.current_thread().name)
            return real_send(data)

        link.send = send  # type: ignore[method-assign]
        await board.write_goals([0.2, -0.1, 0.3, 0.0, 0.1])
        await asyncio.sleep(0.3)  # the goal reaches the twin
        held = list(sim.target_us)
        commands, trips = sim.commands, sim.watchdog_trips
        senders.clear()
        blocked_at = time.monotonic()
        while sim.commands - commands < BLOCKED_COMMANDS and time.monotonic() - blocked_at < 20.0:
            time.sleep(0.01)  # the loop is blocked: no task runs until this returns
        blocked_s = time.monotonic() - blocked_at
        assert sim.commands - commands >= BLOCKED_COMMANDS, f"{sim.commands - commands} in {blocked_s:.1f} s"
        assert blocked_s > 2 * WATCHDOG_S  # long enough that a loop-only keep-alive would have let it trip
        assert senders and set(senders) == {"adelino-keepalive"}
        assert sim.watchdog_trips == trips == 0
        assert sim.target_us == pytest.approx(held)
