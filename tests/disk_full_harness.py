"""Runs the real program for tests/test_disk_full.py, with two things a full disk would otherwise hide:

- `AVANTSATIE_TEST_GOALS=FILE`: what the simulated servos received goes to FILE (outside the full disk), so
  the test sees the robot parked and its torque off;
- `AVANTSATIE_TEST_FULL_AFTER=N` (where no tmpfs can be mounted): every `os.write` to a file under
  `AVANTSATIE_TEST_FULL_DIR` fails with ENOSPC once N bytes went there (the last one cut short, as a
  real disk does), through the program's real write path.
"""

from __future__ import annotations

import errno
import os
import sys
from pathlib import Path

from avantsatie.cli import main
from avantsatie.rig import RobotRig

_write_goals = RobotRig.write_goals
GOALS = Path(os.environ["AVANTSATIE_TEST_GOALS"])


def goals_outside(self: RobotRig, path: Path) -> int:
    return _write_goals(self, GOALS)


RobotRig.write_goals = goals_outside  # type: ignore[method-assign]

if "AVANTSATIE_TEST_FULL_AFTER" in os.environ:
    budget = [int(os.environ["AVANTSATIE_TEST_FULL_AFTER"])]
    full_dir = os.path.realpath(os.environ["AVANTSATIE_TEST_FULL_DIR"])
    _write = os.write

    def write_until_full(fd: int, data: bytes | memoryview) -> int:
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            target = ""
        if not target.startswith(full_dir + os.sep):
            return _write(fd, data)
        if budget[0] <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        written = _write(fd, bytes(data[: budget[0]]))
        budget[0] -= written
        return written

    os.write = write_until_full  # type: ignore[assignment]

sys.exit(main(sys.argv[1:]))
