"""servo_goals.csv: the commands as the driver commanded them, on the session's clock, torque included."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from avantsatie.devices.servos.goal_log import GoalLog, read_goal_log


class ClampingDriver:
    """A driver that clamps to ±1 rad (as the real ones clamp to the joint limits)."""

    def __init__(self) -> None:
        self.online = True
        self.sent: list[tuple[float, ...]] = []

    async def write_goals(self, angles_rad: Sequence[float]) -> tuple[float, ...]:
        commanded = tuple(max(-1.0, min(1.0, a)) for a in angles_rad)
        self.sent.append(commanded)
        return commanded


async def test_the_log_keeps_what_the_driver_commanded_at_session_times(tmp_path: Path) -> None:
    t = [100.0]
    log = GoalLog(lambda: t[0], 2)
    driver = ClampingDriver()
    sink = log.sink(driver)
    await sink.write_goals([0.5, 3.0])  # the second joint asked past its limit
    log.start(lambda: t[0] - 100.0)  # a new session: its own clock, no frames of the last one
    await sink.write_goals([0.25, -0.5])
    t[0] = 100.02
    await sink.write_goals([2.0, 0.0])
    driver.online = False
    log.torque_off([False, True])  # the second servo did not confirm torque off
    path = tmp_path / "servo_goals.csv"
    assert log.write(path, ["base", "head"]) == 3
    lines = path.read_text().splitlines()
    assert lines[0] == "t_s,base_rad,head_rad,base_torque,head_torque"
    assert lines[1:] == [
        "0.0000,0.25000,-0.50000,1,1",
        "0.0200,1.00000,0.00000,1,1",
        "0.0200,1.00000,0.00000,0,1",
    ]
    names, times, angles = read_goal_log(path)
    assert names == ["base", "head"] and times == [0.0, 0.02, 0.02] and angles[1] == (1.0, 0.0)


def test_torque_off_before_any_command_logs_unknown_angles(tmp_path: Path) -> None:
    log = GoalLog(lambda: 1.0, 2)
    log.torque_off([False, False])
    assert math.isnan(log.frames[0].goal_rad[0]) and log.frames[0].torque_on == (False, False)


def test_a_file_that_is_not_a_goal_log_is_named(tmp_path: Path) -> None:
    path = tmp_path / "servo_goals.csv"
    path.write_text("time,x\n1,2\n")
    try:
        read_goal_log(path)
    except ValueError as err:
        assert str(err).startswith(f"{path}: line 1:")
    else:
        raise AssertionError("expected a ValueError")
