"""One process taking the next row of a plan, for tests/study/test_plan_race.py.

`plan_take_harness.py DIR` takes the next row, prints its participant, marks it completed.
With `--pause-after-read READY RELEASE` it stops inside the take, after reading the plan and before
writing it back (creates READY, waits for RELEASE): the moment another process must be kept out.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from avantsatie.study.plan import Row, Status, StudyPlan

folder = Path(sys.argv[1])
if len(sys.argv) > 2 and sys.argv[2] == "--pause-after-read":
    ready, release = Path(sys.argv[3]), Path(sys.argv[4])
    _rows = StudyPlan.rows

    def rows_then_pause(self: StudyPlan) -> list[Row]:
        rows = _rows(self)
        ready.touch()
        while not release.exists():
            time.sleep(0.005)
        return rows

    StudyPlan.rows = rows_then_pause  # type: ignore[method-assign]

plan = StudyPlan(folder)
row = plan.take_next()
print(row.participant, flush=True)
plan.finish(row.participant, Status.COMPLETED)
