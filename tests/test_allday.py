"""All day in one process, through the real program in subprocesses: sessions one after another, a
leaver recorded as abandoned, a study plan surviving SIGKILL, the operator's keys in the window."""

from __future__ import annotations

import csv
import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from avantsatie.game.session import read_events
from tests.conftest import REPO, SHORT, SUBPROCESS_ENV, TINY, WriteConfig


@pytest.fixture
def short_config(write_config: WriteConfig) -> WriteConfig:
    def write(**extra: str) -> Path:
        return write_config(replace={**SHORT, **extra}, scores={"tiny": TINY})

    return write


def avantsatie(*args: str, module: list[str] | None = None) -> list[str]:
    return [sys.executable, *(module or ["-m", "avantsatie"]), *args]


def sessions_under(root: Path) -> list[Path]:
    return sorted(p.parent for p in root.glob("*/events.jsonl"))


def summary(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text(encoding="utf-8"))


def plan_rows(study: Path) -> list[dict[str, str]]:
    with open(study / "assignment.csv", encoding="utf-8") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
def test_a_leaver_is_abandoned_and_the_next_session_in_the_same_process_completes(
    tmp_path: Path, short_config: WriteConfig
) -> None:
    config = short_config()
    root = tmp_path / "sessions"
    proc = subprocess.run(
        avantsatie(
            *("run", "--config", str(config), "--sim", "--headless", "--speed", "20", "--seed", "1"),
            *("--autoplay", "leaver,perfect", "--sessions", "2", "--session-dir", str(root)),
        ),
        capture_output=True,
        text=True,
        timeout=240,
        env=SUBPROCESS_ENV,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    first, second = sessions_under(root)
    left, done = summary(first), summary(second)
    assert (
        left["completed"] is False and "abandoned" in left["exit_reason"] and left["outcome"] == "abandoned"
    )
    assert 2 <= sum(lv["wrong_total"] + lv["correct"] for lv in left["levels"]) <= 4  # a few guesses
    assert done["completed"] is True and done["outcome"] == "completed" and done["levels"][0]["correct"] == 2
    assert (left["participant"], done["participant"]) == ("anon-001", "anon-002")
    first_events, second_events = read_events(first), read_events(second)
    abandoned = next(e for e in first_events if e["type"] == "abandoned")
    assert abandoned["idle_s"] >= 60 and abandoned["phase"] == "guessing"
    assert [e["type"] for e in first_events].count("guess") == abandoned["levels"][0]["wrong_total"]
    # One process: the robot was started once, and re-checked (every servo answered) before session 2.
    assert "robot_ready" in {e["type"] for e in first_events}
    assert "robot_ready" not in {e["type"] for e in second_events}
    check = next(e for e in second_events if e["type"] == "robot_check")
    assert check["online"] is True and check["answered"] == [1, 2, 3, 4, 5]
    assert second_events[0]["t"] == 0.0 and second_events[0]["session_index"] == 2  # its own clock
    assert proc.stdout.count("session written to") == 2
    # The table of the day, and the day's log file in the sessions folder.
    table = subprocess.run(
        avantsatie("sessions", str(root), "--csv"),
        capture_output=True,
        text=True,
        env=SUBPROCESS_ENV,
        check=True,
    ).stdout
    rows = list(csv.DictReader(table.splitlines()))
    assert [(r["participant"], r["outcome"]) for r in rows] == [
        ("anon-001", "abandoned"),
        ("anon-002", "completed"),
    ]
    # The day's line counts the faults the sessions recorded: a servo reply that came too late on a
    # starved machine is one (so their number is the machine's, not the test's), and every one is in
    # the events — the last session's robot_stopped, and any robot_offline or failed robot_check.
    log = (root / "avantsatie.log").read_text(encoding="utf-8")
    day = re.search(r"day: 2 sessions \(1 abandoned, 1 completed\), (\d+) faults", log)
    assert day is not None, log[-2000:]
    events = first_events + second_events
    stopped = next(e for e in second_events if e["type"] == "robot_stopped")
    recorded = sum(f["failures"] + f["hardware_errors"] for f in stopped["faults"].values())
    recorded += sum(e["type"] == "robot_offline" for e in events)
    failed_checks = [e for e in events if e["type"] == "robot_check" and e["online"] is False]
    recorded += sum("resting" not in e.get("detail", "") for e in failed_checks)
    assert int(day.group(1)) == recorded, (day.group(0), stopped["faults"])


@pytest.mark.slow
def test_a_sigkill_leaves_the_row_interrupted_and_a_restart_takes_the_next(
    tmp_path: Path, short_config: WriteConfig
) -> None:
    config, study, root = short_config(), tmp_path / "study", tmp_path / "sessions"
    subprocess.run(
        avantsatie("study", "new", str(study), "--participants", "3", "--seed", "4"),
        env=SUBPROCESS_ENV,
        check=True,
    )
    planned = plan_rows(study)
    run = [
        *("run", "--config", str(config), "--sim", "--headless", "--speed", "20", "--seed", "2"),
        *("--autoplay", "perfect", "--study", str(study), "--session-dir", str(root)),
    ]
    proc = subprocess.Popen(
        avantsatie(*run, "--sessions", "0"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=SUBPROCESS_ENV,
    )
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            if any("start_key" in p.read_text(encoding="utf-8") for p in root.glob("*/events.jsonl")):
                break
            time.sleep(0.05)
        else:
            pytest.fail("the first session never started")
        assert [r["status"] for r in plan_rows(study)] == ["running", "unused", "unused"]
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate()
    status = subprocess.run(
        avantsatie("study", "status", str(study)), capture_output=True, text=True, env=SUBPROCESS_ENV
    )
    assert "0 done, 0 running, 1 interrupted, 2 left" in status.stdout
    again = subprocess.run(avantsatie(*run), capture_output=True, text=True, timeout=240, env=SUBPROCESS_ENV)
    assert again.returncode == 0, again.stderr[-3000:]
    assert [r["status"] for r in plan_rows(study)] == ["interrupted", "completed", "unused"]
    killed, second = sessions_under(root)
    assert not (killed / "summary.json").exists()
    got = summary(second)
    assert (got["participant"], got["condition"]) == (planned[1]["participant"], planned[1]["condition"])
    assert got["study"] == str(study.resolve()) and got["completed"] is True
    start = read_events(second)[0]
    assert start["type"] == "session_start" and start["study"] == str(study.resolve())
    assert start["participant"] == "P002" and start["condition"] == planned[1]["condition"]


@pytest.mark.slow
def test_operator_keys_in_the_window_pause_rest_the_robot_and_abort(
    tmp_path: Path, short_config: WriteConfig
) -> None:
    config = short_config()
    head, _, tail = config.read_text().rpartition("enabled = false")  # the [operator] table is last
    config.write_text(head + "enabled = true" + tail)
    root = tmp_path / "sessions"
    proc = subprocess.run(
        avantsatie(
            *(
                "run",
                "--config",
                str(config),
                "--sim",
                "--speed",
                "10",
                "--seed",
                "1",
                "--autoplay",
                "perfect",
            ),
            *("--session-dir", str(root)),
            module=[str(REPO / "tests" / "allday_operator_harness.py")],
        ),
        capture_output=True,
        text=True,
        timeout=240,
        env=SUBPROCESS_ENV,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    (folder,) = sessions_under(root)
    events = read_events(folder)
    ops = [(e["action"], e["detail"]) for e in events if e["type"] == "operator"]
    assert ops == [
        ("pause", "paused"),
        ("robot", "resting, torque off"),  # asked
        ("robot", "resting, torque off"),  # done: parked, torque off, bus closed
        ("robot", "waking"),
        ("robot", "awake"),  # the bus started again, servos pinged, torque on
        ("pause", "resumed"),
        ("abort", "session aborted"),
    ], ops
    paused_notes = [e for e in events if e["type"] == "note_ignored" and e["reason"] == "paused"]
    assert paused_notes, "a note played while paused must be logged as ignored"
    pause_t = [e["t"] for e in events if e["type"] == "operator" and e["action"] == "pause"]
    assert not [e for e in events if e["type"] == "guess" and pause_t[0] < e["t"] < pause_t[1]]
    got = summary(folder)
    assert got["completed"] is False and got["outcome"] == "aborted"
    assert got["exit_reason"] == "aborted by the operator"
