"""What the robot was told, as `servo_goals.csv`: one row per joint command (session time, the commanded
angle of every joint, its torque), for every session, real or simulated, whichever driver and program
(`run`, `simulate`) — so that a session's postures can be analysed and drawn without the robot.

`GoalLog` sits between the controller and the driver (`LoggingSink`): it keeps each command as the driver
commanded it (clamped to the joint limits), timed on the session's clock. The torque columns are what the
driver knows: on while it is online, off once it turned torque off (a servo that did not confirm it stays
1). The simulated servos keep their own log of what they received (`SimServoBus.goal_log`), for tests.
"""

from __future__ import annotations

import collections
import csv
import functools
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

SERVO_GOALS_FILE = "servo_goals.csv"
# A session's commands kept in memory: 4 hours at 50 Hz (a session is never that long: it is abandoned
# after a few idle minutes); about 150 bytes each.
MAX_FRAMES = 720_000


class GoalRow(Protocol):
    """A goal frame, as the CSV needs it (`GoalFrame`, and the twins' `sim.GoalFrame`, `BoardGoalFrame`)."""

    @property
    def t_s(self) -> float: ...
    @property
    def goal_rad(self) -> tuple[float, ...]: ...
    @property
    def torque_on(self) -> tuple[bool, ...]: ...


@dataclass(frozen=True, slots=True)
class GoalFrame:
    """One joint command: when (session seconds), every joint's commanded angle, every joint's torque."""

    t_s: float
    goal_rad: tuple[float, ...]
    torque_on: tuple[bool, ...]


class Driver(Protocol):
    """What the log needs of a servo driver (`ServoBus`, `AdelinoBoard`)."""

    online: bool

    async def write_goals(self, angles_rad: Sequence[float]) -> tuple[float, ...]: ...


class GoalLog:
    """The joint commands of one session, in memory until `write`; `start` begins the next session's."""

    def __init__(self, now: Callable[[], float], joints: int) -> None:
        self._now = now
        self.joints = joints
        self.frames: collections.deque[GoalFrame] = collections.deque(maxlen=MAX_FRAMES)

    def start(self, now: Callable[[], float]) -> None:
        """A new session: its clock, and no frames yet."""
        self._now = now
        self.frames.clear()

    def record(self, goal_rad: Sequence[float], torque_on: Sequence[bool]) -> None:
        self.frames.append(GoalFrame(self._now(), tuple(goal_rad), tuple(torque_on)))

    def torque_off(self, unconfirmed: Sequence[bool]) -> None:
        """The driver turned torque off (`unconfirmed`: per joint, whether that servo did not confirm it)."""
        last = self.frames[-1].goal_rad if self.frames else (float("nan"),) * self.joints
        self.record(last, unconfirmed)

    def write(self, path: Path, names: Sequence[str]) -> int:
        """`servo_goals.csv` of the frames so far; how many rows."""
        return write_goal_log(path, names, list(self.frames))

    def sink(self, driver: Driver) -> LoggingSink:
        """The controller's sink: `driver`, with every command it sends logged here."""
        return LoggingSink(driver, self)


class LoggingSink:
    """A `JointSink` (the controller's) that writes to the driver and logs what the driver commanded."""

    def __init__(self, driver: Driver, log: GoalLog) -> None:
        self.driver = driver
        self.log = log

    async def write_goals(self, angles_rad: Sequence[float]) -> None:
        commanded = await self.driver.write_goals(angles_rad)
        self.log.record(commanded, (self.driver.online,) * len(commanded))


def write_goal_log(path: Path, names: Sequence[str], frames: Iterable[GoalRow]) -> int:
    """Write the frames (joint `names` for the header); how many rows.

    The rows are formatted with one format string each, as `csv.writer` would write them (numbers need
    no quoting; its `\r\n` line ends): a session has a hundred thousand frames.
    """
    count = 0
    with open(path, "w", newline="", encoding="utf-8") as f:
        csv.writer(f).writerow(["t_s", *(f"{n}_rad" for n in names), *(f"{n}_torque" for n in names)])
        for frame in frames:
            row = _goal_row(len(frame.goal_rad), len(frame.torque_on))
            f.write(row.format(frame.t_s, *frame.goal_rad, *map(int, frame.torque_on)))
            count += 1
    return count


def read_goal_log(path: Path) -> tuple[list[str], list[float], list[tuple[float, ...]]]:
    """A `servo_goals.csv` back: joint names, times (s) and the commanded angles (rad) per row.

    Raises:
        ValueError: the file is not a goal log (`FILE: line N: what (expected …)`).
    """
    with open(path, encoding="utf-8", newline="") as f:
        rows = list(csv.reader(f))
    if not rows or rows[0][:1] != ["t_s"]:
        raise ValueError(
            f"{path}: line 1: header {rows[0] if rows else 'missing'} (expected t_s,<joint>_rad…)"
        )
    names = [h.removesuffix("_rad") for h in rows[0][1:] if h.endswith("_rad")]
    times: list[float] = []
    angles: list[tuple[float, ...]] = []
    for number, row in enumerate(rows[1:], start=2):
        try:
            times.append(float(row[0]))
            angles.append(tuple(float(v) for v in row[1 : 1 + len(names)]))
        except (ValueError, IndexError):
            raise ValueError(f"{path}: line {number}: {row!r} (expected numbers)") from None
    return names, times, angles


@functools.lru_cache(maxsize=4)
def _goal_row(goals: int, torques: int) -> str:
    """The format of one row: time, goal angles, torque flags."""
    return ",".join(["{:.4f}", *["{:.5f}"] * goals, *["{:d}"] * torques]) + "\r\n"
