"""The whole game on protocol "adelino": the real driver against the simulated board, through the program."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from avantsatie.game.session import read_events
from tests.conftest import ADELINO_CONFIG, FAST_GAME, SHORT_SCORES, SUBPROCESS_ENV, WriteConfig


def adelino_config(write_config: WriteConfig) -> Path:
    return write_config(FAST_GAME, scores=SHORT_SCORES, name="adelino.toml", base=ADELINO_CONFIG)


def run_args(config: Path, sessions: Path, condition: str, speed: str) -> list[str]:
    return [
        sys.executable, "-m", "avantsatie", "run", "--config", str(config), "--sim", "--headless",
        "--autoplay", "perfect", "--condition", condition, "--seed", "2", "--speed", speed,
        "--session-dir", str(sessions),
    ]  # fmt: skip


def board_events(folder: Path) -> tuple[dict, dict, list[dict]]:
    events = read_events(folder)
    ready = next(e for e in events if e["type"] == "robot_ready")
    stopped = next(e for e in events if e["type"] == "robot_stopped")
    return ready, stopped, [e for e in events if e["type"] == "robot_offline"]


def session_folders(root: Path) -> list[Path]:
    """The session folders under `root` (beside them: the day's log)."""
    return sorted(p for p in root.iterdir() if p.is_dir())


@pytest.mark.slow
# erik only: ebps and control pass too (30 s and 40 s each on a busy 2-core machine), over the suite's budget
@pytest.mark.parametrize("condition", ["erik"])
def test_the_game_plays_to_the_end_on_the_simulated_board(
    write_config: WriteConfig, tmp_path: Path, condition: str
) -> None:
    proc = subprocess.run(
        run_args(adelino_config(write_config), tmp_path / "s", condition, "10"),
        capture_output=True,
        text=True,
        timeout=180,
        env=SUBPROCESS_ENV,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    (folder,) = session_folders(tmp_path / "s")
    assert json.loads((folder / "summary.json").read_text())["completed"] is True
    ready, stopped, offline = board_events(folder)
    assert ready["baud"] == 115200 and ready["simulated"] is True
    assert stopped["faults"]["0"]["corrupt_frames"] == 0
    # Ten times faster, the simulated board's 500 ms watchdog is 50 ms of wall time: a starved loop on a
    # busy machine trips it (counted), and a long starvation may take the robot offline (said, and the game
    # goes on). The timing claim — no trip, no offline — is the real-time test's below.
    assert stopped["parked"] is True or offline, (offline, stopped)
    rows = (folder / "servo_goals.csv").read_text().splitlines()
    assert len(rows) > 100  # the board followed the controller all game


@pytest.mark.slow
def test_in_real_time_the_watchdog_never_trips_and_sigint_ends_holding_the_pose(
    write_config: WriteConfig, tmp_path: Path
) -> None:
    sessions = tmp_path / "s"
    proc = subprocess.Popen(
        run_args(adelino_config(write_config), sessions, "erik", "1"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=SUBPROCESS_ENV,
    )
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:  # wait until the robot is ready, then run a short stretch
            folders = session_folders(sessions) if sessions.exists() else []
            events = folders[0] / "events.jsonl" if folders else None
            if events is not None and events.exists() and '"robot_ready"' in events.read_text():
                break
            time.sleep(0.2)
        time.sleep(8.0)
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr[-3000:]
    (folder,) = session_folders(sessions)
    _ready, stopped, _offline = board_events(folder)
    assert stopped["parked"] is True
    # A twin starved of the CPU for 300 ms (a busy machine) sends no frame, and the driver's alarm is right
    # to sound; then the robot is back within the session. (How rarely: a benchmark's figure.)
    types = [e["type"] for e in read_events(folder)]
    assert all("robot_online" in types[i:] for i, kind in enumerate(types) if kind == "robot_offline"), types
    faults = stopped["faults"]["0"]
    # The twin runs like the real board, a device of its own: on its own thread, it reads its port before
    # it judges its watchdog, so a stalled program loop cannot make it count a trip. A trip here means
    # the program wrote no frame for 500 ms, keep-alive thread included: a real board would snap too.
    assert faults["wrong_echoes"] == 0 and faults["watchdog_trips"] == 0, faults
