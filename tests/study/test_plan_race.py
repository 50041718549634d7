"""Two processes taking the next row of one plan at once: only the plan's lock keeps them apart.

Process A stops inside its take, after reading the plan and before writing it back; B then starts its
own take. With the lock, B waits in `flock` (the kernel's lock table shows it waiting) and gets the next
row once A is done; without it, B would read the same unused row as A and both would run P001."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from avantsatie.config import Condition
from avantsatie.study.plan import LOCK_FILE, Status, StudyPlan
from tests.conftest import SUBPROCESS_ENV

HARNESS = str(Path(__file__).with_name("plan_take_harness.py"))


def waiting_on(path: Path) -> bool:
    """Whether some process waits for an flock on `path` (a `->` line of /proc/locks for its inode)."""
    inode = os.stat(path).st_ino
    for line in Path("/proc/locks").read_text().splitlines():
        fields = line.split()
        if "->" in fields and "FLOCK" in fields and any(f.endswith(f":{inode}") for f in fields):
            return True
    return False


def until(condition: object, what: str, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():  # type: ignore[operator]
        if time.monotonic() > deadline:
            raise AssertionError(f"{what} did not happen within {timeout_s:.0f} s")
        time.sleep(0.01)


def test_two_processes_taking_a_row_at_once_get_two_rows(tmp_path: Path) -> None:
    plan = StudyPlan.create(tmp_path / "study", 4, list(Condition), seed=5)
    ready, release = tmp_path / "a-read", tmp_path / "a-release"
    run = [sys.executable, HARNESS, str(plan.folder)]
    pipes = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE, "text": True, "env": SUBPROCESS_ENV}
    a = subprocess.Popen([*run, "--pause-after-read", str(ready), str(release)], **pipes)  # type: ignore[call-overload]
    b = None
    try:
        until(ready.exists, "A reading the plan")
        b = subprocess.Popen(run, **pipes)  # type: ignore[call-overload]
        until(lambda: b.poll() is not None or waiting_on(plan.folder / LOCK_FILE), "B waiting or done")
        b_waited = b.poll() is None
        release.touch()
        out_a, err_a = a.communicate(timeout=60)
        out_b, err_b = b.communicate(timeout=60)
    finally:
        for proc in (a, b):
            if proc is not None and proc.poll() is None:
                proc.kill()
    assert a.returncode == 0 and b.returncode == 0, err_a + err_b
    assert b_waited  # B was held at the lock while A was between reading and writing the plan
    assert (out_a.strip(), out_b.strip()) == ("P001", "P002")
    statuses = [r.status for r in plan.rows()]
    assert statuses == [Status.COMPLETED, Status.COMPLETED, Status.UNUSED, Status.UNUSED]
