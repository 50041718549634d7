"""Writes a session's summary.json and is killed in the middle of it, for tests/game/test_summary_atomic.py.

`summary_kill_harness.py ROOT READY (mid-write|before-rename) (old|none)`: a session folder under ROOT, a
first summary (`old`) or none, then a second summary that stops — half of its bytes written to whatever
file holds summary.json's new text (`mid-write`), or after writing it, at the rename (`before-rename`) —
creates READY and waits for the kill.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from avantsatie.game.session import SessionLog

root, ready, point, old = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3], sys.argv[4]
log = SessionLog.create(root, "P01", "erik", 1, "digest")
log.write("session_start", 0.0)
if old == "old":
    log.write_summary([], completed=False, exit_reason="old")
print(log.folder, flush=True)


def wait_for_the_kill() -> None:
    ready.touch()
    while True:
        time.sleep(1)


_write, _replace = os.write, os.replace


def half_then_wait(fd: int, data: bytes | memoryview) -> int:
    if "summary.json" in os.readlink(f"/proc/self/fd/{fd}"):
        _write(fd, bytes(data[: len(data) // 2]))
        wait_for_the_kill()
    return _write(fd, data)


def wait_at_rename(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> None:
    if str(dst).endswith("summary.json"):
        wait_for_the_kill()
    _replace(src, dst)


if point == "mid-write":
    os.write = half_then_wait  # type: ignore[assignment]
else:
    os.replace = wait_at_rename  # type: ignore[assignment]
log.write_summary([], completed=True, exit_reason="new " + "x" * 4000)
