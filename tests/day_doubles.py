"""The day and the operator without the devices: a robot double that counts what it is asked, and a Day
with its Operator on a ManualClock, and what the console reads of it (tests/test_app.py, tests/console/,
benchmarks/console_bench.py)."""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Coroutine
from pathlib import Path
from typing import TYPE_CHECKING, Any

from avantsatie.cli import load_all
from avantsatie.clock import ManualClock
from avantsatie.config import Condition, Config
from avantsatie.day import Day, RunOptions
from avantsatie.game.session import read_events
from avantsatie.latest import Latest
from avantsatie.messages import DeviceStatus, RobotIntent, ScreenKind, ScreenState
from avantsatie.operator import Operator
from avantsatie.study.plan import StudyPlan

if TYPE_CHECKING:
    from avantsatie.console.camera import CameraTap
    from avantsatie.console.status import FaultBook, Sources


class RobotDouble:
    """What the day and the operator ask of the robot, counted; `online` is what the next check finds."""

    def __init__(self, online: bool = True) -> None:
        self.resting = False
        self.online = online
        self.restarts = 0
        self.conditions: list[str] = []
        self.calls: list[str] = []
        self.hold: asyncio.Event | None = None  # set: resting waits for it (a park that takes a while)

    def set_condition(self, condition: Condition) -> None:
        self.conditions.append(condition.value)

    def controller_stats(self) -> dict[str, object] | None:
        return {"ticks": 1}

    async def recheck(self) -> dict[str, object]:
        return {"online": self.online, "answered": [1] if self.online else [], "missing": {}}

    async def restart(self) -> None:
        self.restarts += 1
        self.online = True

    async def rest(self) -> None:
        self.calls.append("rest")
        self.resting = True
        await asyncio.sleep(0)
        if self.hold is not None:
            await self.hold.wait()

    async def wake(self) -> None:
        self.calls.append("wake")
        await asyncio.sleep(0)
        self.resting = False


class DayUnderTest:
    """A Day and its Operator on a ManualClock, writing under `root`; the stops it asked for."""

    def __init__(
        self,
        root: Path,
        robot: RobotDouble,
        sessions: int,
        config: Config | None = None,
        plan: StudyPlan | None = None,
    ) -> None:
        loaded, pieces = load_all(None)
        config = config or loaded
        self.clock = ManualClock()
        self.stops: list[tuple[int, str]] = []
        self.screen: Latest[ScreenState] = Latest(ScreenState(ScreenKind.START))
        self.config = config.all_sim()
        self.day = Day(
            self.config,
            pieces,
            RunOptions(condition=Condition.ERIK, sessions=sessions, session_root=root),
            self.clock,
            self.screen,
            Latest(RobotIntent()),
            robot,
            play_note=lambda note, duration_s: None,
            stop=lambda code, reason: self.stops.append((code, reason)),
            plan=plan,
        )
        self.robot = robot
        self.operator = Operator(self.day, robot)
        self.operator.spawn = self.spawn
        self.tasks: list[asyncio.Task[object]] = []

    def spawn(self, coro: Coroutine[Any, Any, Any], name: str) -> asyncio.Task[Any]:
        task = asyncio.create_task(coro, name=name)
        self.tasks.append(task)
        return task

    def console_sources(
        self,
        sessions_folder: Path,
        *,
        config: Config | None = None,
        device_status: Callable[[], DeviceStatus] = DeviceStatus,
        camera: CameraTap | None = None,
        faults: FaultBook | None = None,
    ) -> Sources:
        """What the console reads of this day: no servo driver, no controller (read as `missing`)."""
        from avantsatie.console.camera import CameraTap
        from avantsatie.console.status import FaultBook, Sources

        return Sources(
            config=config or self.config,
            day=self.day,
            operator=self.operator,
            device_status=device_status,
            screen=self.screen.get,
            bus=lambda: None,
            controller=lambda: None,
            camera=CameraTap() if camera is None else camera,
            faults=FaultBook() if faults is None else faults,
            sessions_folder=sessions_folder,
        )

    def events(self, index: int) -> list[dict[str, Any]]:
        current = self.day.current
        assert current is not None and current.index == index
        return read_events(current.log.folder)
