"""summary.json is replaced whole: a process killed in the middle of writing it leaves the old file, or
none if there was none — never half a file (a real subprocess, killed with SIGKILL at that moment)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.conftest import SUBPROCESS_ENV

HARNESS = str(Path(__file__).with_name("summary_kill_harness.py"))


@pytest.mark.parametrize("point", ["mid-write", "before-rename"])
@pytest.mark.parametrize("old", ["old", "none"])
def test_a_kill_mid_write_leaves_the_old_summary_or_none(tmp_path: Path, point: str, old: str) -> None:
    ready = tmp_path / "ready"
    proc = subprocess.Popen(
        [sys.executable, HARNESS, str(tmp_path / "sessions"), str(ready), point, old],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=SUBPROCESS_ENV,
    )
    try:
        deadline = time.monotonic() + 60
        while not ready.exists():
            assert proc.poll() is None, f"ended before the write it should be killed in: {proc.stderr.read()}"  # type: ignore[union-attr]
            assert time.monotonic() < deadline, "the summary's write never started"
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    summary = Path(out.strip()) / "summary.json"
    if old == "old":
        assert json.loads(summary.read_text(encoding="utf-8"))["exit_reason"] == "old"
    else:
        assert not summary.exists()
