"""One full game per condition through the real supervisor, every device simulated: servo bus on a
pty, the simulated piano as a mido backend, the simulated camera through the real face detector."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from avantsatie.config import load_config
from avantsatie.game.session import read_events
from avantsatie.messages import Expression
from avantsatie.robot.expressions import Expressions
from tests.conftest import FAST_GAME, SHORT_SCORES, SUBPROCESS_ENV, WriteConfig

SETTLE_S = (0.9, 1.8)  # after a guess: the expression has blended in (before the next guess, ≥ 1.9 s on)


def goal_frames(folder: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    with open(folder / "servo_goals.csv", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    n = sum(1 for h in header if h.endswith("_rad"))
    return data[:, 0], data[:, 1 : 1 + n], data[:, 1 + n :]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("condition", "speed"),
    [
        ("erik", "4"),
        ("ebps", "4"),
        ("control", "4"),
    ],  # sped up (the suite's time budget); the real-time figures: benchmarks/e2e_ticks_bench.py
)
def test_a_whole_game_per_condition_drives_the_simulated_robot(
    write_config: WriteConfig, tmp_path: Path, condition: str, speed: str
) -> None:
    path = write_config(FAST_GAME, scores=SHORT_SCORES)
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "avantsatie",
            "run",
            "--config",
            str(path),
            "--sim",
            "--headless",
            "--autoplay",
            "trial-and-error",
            "--condition",
            condition,
            "--seed",
            "4",
            "--speed",
            speed,
            "--session-dir",
            str(tmp_path / "sessions"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env=SUBPROCESS_ENV,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    (folder,) = (p for p in (tmp_path / "sessions").iterdir() if p.is_dir())  # beside it: the day's log
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["completed"] and summary["condition"] == condition
    events = read_events(folder)
    stats = next(e for e in events if e["type"] == "controller_stats")
    assert stats["ticks"] > 1000, stats
    # How many ticks a busy machine misses is a real-time figure (benchmarks/e2e_ticks_bench.py);
    # skipping and counting them is tested on a virtual clock (tests/robot/test_controller.py). What
    # holds however busy the machine: ticks and misses never add up to more periods than went by.
    period_s = 1.0 / load_config(path).robot.control_rate_hz
    ready = next(e for e in events if e["type"] == "robot_ready")
    periods = (stats["t"] - ready["t"]) / period_s
    assert stats["ticks"] + stats["missed_ticks"] <= periods + 1, (stats, periods)
    assert next(e for e in events if e["type"] == "robot_stopped")["parked"] is True

    t, goals, torque = goal_frames(folder)
    assert torque[-1].tolist() == [0] * goals.shape[1], "every servo must end with torque off"
    references = Expressions.from_config(load_config(path).robot)
    expected = {"hot": Expression.WARM, "cold": Expression.COLD}
    checked = {"hot": 0, "cold": 0}
    guesses = [e for e in events if e["type"] == "guess"]
    for guess, following in zip(guesses, [*guesses[1:], None], strict=True):
        if guess["assessment"] == "correct":
            continue
        end_s = (
            guess["t"] + SETTLE_S[1] if following is None else min(guess["t"] + SETTLE_S[1], following["t"])
        )
        window = (t >= guess["t"] + SETTLE_S[0]) & (t < end_s)
        if not window.any():
            continue
        seen = [references.classify(angles) for angles in goals[window]]
        want = Expression.NEUTRAL if condition == "control" else expected[guess["assessment"]]
        # How late the blend starts depends on how busy the machine is (a sped-up real-time run), so
        # the window may open on its last frames; but once the posture reads as the hint it stays so,
        # and it has arrived by the window's end. Control never leaves neutral.
        arrived = seen.index(want) if want in seen else len(seen)
        assert arrived < len(seen) and set(seen[arrived:]) == {want}, (guess, seen)
        if condition == "control":
            assert set(seen) == {want}, (guess, seen)
        checked[guess["assessment"]] += 1
    assert checked["hot"] >= 1 and checked["cold"] >= 1, checked
