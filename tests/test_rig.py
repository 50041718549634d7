"""The robot rig on simulated servos: a solver that keeps failing takes the robot offline like a bus fault."""

from __future__ import annotations

import asyncio
from collections.abc import Sequence

import numpy as np
import pytest

from avantsatie.clock import MonotonicClock
from avantsatie.config import Condition, Config, load_config
from avantsatie.messages import RobotIntent
from avantsatie.rig import RobotRig
from avantsatie.robot import controller as controller_module
from avantsatie.robot.synthesis import ExpressionMix

CONFIG = load_config()


class BrokenSynthesizer:
    condition = Condition.ERIK

    def __init__(self) -> None:
        self.calls = 0

    def synthesize(self, mix: ExpressionMix, direction: Sequence[float]) -> np.ndarray:
        self.calls += 1
        raise FloatingPointError("no posture")


async def test_persistent_solve_failures_take_the_robot_offline(monkeypatch: pytest.MonkeyPatch) -> None:
    broken = BrokenSynthesizer()
    monkeypatch.setattr(controller_module, "make_synthesizer", lambda condition, config: broken)
    offline: list[str] = []
    clock = MonotonicClock(speed=10.0)  # simulated servos: the world may run fast
    rig = RobotRig(CONFIG, Condition.ERIK, clock, RobotIntent, lambda: None, on_offline=offline.append)
    await rig.start()
    bus, controller = rig.bus, rig.controller
    assert bus is not None and bus.peer is not None and controller is not None
    try:
        assert all(bus.peer.torque_on)
        async with asyncio.timeout(20):
            await controller.run()  # ends by itself: the fault
        assert broken.calls == controller_module.MAX_SOLVE_FAILURES
        assert offline == [controller.fault] and "FloatingPointError: no posture" in offline[0]
        assert not bus.online and bus.offline_reason == offline[0]
        assert bus.peer.torque_on == (False,) * 5  # torque really off at the servos
    finally:
        await rig.shutdown()


ADELINO = load_config(CONFIG.source.with_name("adelino.toml"))


@pytest.mark.parametrize("config", [CONFIG, ADELINO], ids=["dynamixel", "adelino"])
async def test_the_check_between_sessions_answers_on_every_protocol(config: Config) -> None:
    """The crash at the second visitor: the rig's check called what only one driver had."""
    rig = RobotRig(config, Condition.ERIK, MonotonicClock(), RobotIntent, lambda: None)
    await rig.start()
    try:
        assert await rig.recheck() == {"online": True, "answered": [1, 2, 3, 4, 5], "missing": {}}
    finally:
        await rig.shutdown()
    assert (await rig.recheck())["online"] is False  # closed: nothing answers


async def test_persistent_solve_failures_take_the_adelino_board_offline(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    broken = BrokenSynthesizer()
    monkeypatch.setattr(controller_module, "make_synthesizer", lambda condition, config: broken)
    offline: list[str] = []
    rig = RobotRig(
        ADELINO, Condition.ERIK, MonotonicClock(), RobotIntent, lambda: None, on_offline=offline.append
    )
    await rig.start()
    bus, controller = rig.bus, rig.controller
    assert bus is not None and controller is not None
    try:
        async with asyncio.timeout(20):
            await controller.run()
        assert offline == [controller.fault] and not bus.online
        check = await rig.recheck()
        assert check["online"] is False
    finally:
        await rig.shutdown()
