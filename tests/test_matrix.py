"""The installation as people run it: every servo protocol × every condition, session after session, through
the real program in a subprocess on the simulated devices — a leaver, a whole game, a leaver — then each
protocol in real time, and a study plan run until it is done. Every session folder is checked the same way:
its measures recount from its events, the robot was checked between sessions, and parked safe at the end."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from avantsatie.game.measures import recount
from avantsatie.game.session import read_events
from tests.conftest import ADELINO_CONFIG, SHORT, SUBPROCESS_ENV, TINY, WriteConfig

# A leaver leaves sooner: 5 s in real time; 20 game seconds sped up (2.5 s of wall time at 8×, so a player
# starved of the CPU that long on a busy machine is not taken for one who left).
SHORT_DAY = {**SHORT, "abandon_after_s = 120.0": "abandon_after_s = 5.0"}
SPED_UP_DAY = {**SHORT, "abandon_after_s = 120.0": "abandon_after_s = 20.0"}
PROTOCOLS = {"dynamixel": None, "adelino": ADELINO_CONFIG}
COUNTS = ("level", "wrong_hot", "wrong_cold", "wrong_total", "correct")


def config_for(write_config: WriteConfig, protocol: str, *, sped_up: bool = True) -> Path:
    base = PROTOCOLS[protocol]
    day = SPED_UP_DAY if sped_up else SHORT_DAY
    return write_config(replace=day, scores={"tiny": TINY}, **({"base": base} if base else {}))


def run(*args: str, timeout_s: float = 240) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(
        [sys.executable, "-m", "avantsatie", *args],
        capture_output=True,
        text=True,
        timeout=timeout_s,
        env=SUBPROCESS_ENV,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def sessions_under(root: Path) -> list[Path]:
    return sorted(p.parent for p in root.glob("*/events.jsonl"))


def check_day(folders: list[Path], outcomes: list[str]) -> list[list[dict[str, Any]]]:
    """What every session of a day must show; its events, per session."""
    assert len(folders) == len(outcomes), folders
    days = []
    for index, (folder, outcome) in enumerate(zip(folders, outcomes, strict=True), start=1):
        events = read_events(folder)
        summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
        assert summary["outcome"] == outcome, (folder.name, summary["exit_reason"])
        assert summary["completed"] is (outcome == "completed")
        assert summary["session_index"] == index
        recounted = [m.as_dict() for m in recount(events)]
        assert len(recounted) == len(summary["levels"]), folder.name
        for got, written in zip(recounted, summary["levels"], strict=True):  # summary.json rounds to ms
            assert {k: got[k] for k in COUNTS} == {k: written[k] for k in COUNTS}, folder.name
            assert got["time_s"] == pytest.approx(written["time_s"], abs=5e-4)
        assert [e["t"] for e in events] == sorted(e["t"] for e in events), "one clock: the session's"
        types = [e["type"] for e in events]
        # A machine starved of the CPU can stall a twin's thread past the link's silence alarm (the real board
        # runs on its own processor; sped up, the alarm is nearer in wall time): then the robot is back within
        # the session. How rarely the link drops in real time is a benchmark's figure, not a test's.
        for i, kind in enumerate(types):
            if kind == "robot_offline":
                assert "robot_online" in types[i:], events[i]
        if index == 1:
            assert "robot_ready" in types and "robot_check" not in types
        else:  # the robot was checked before this player came, and every servo answered
            check = next(e for e in events if e["type"] == "robot_check")
            assert check["online"] is True and check["answered"] == [1, 2, 3, 4, 5], check
            assert "robot_ready" not in types
        days.append(events)
    stopped = [e for e in days[-1] if e["type"] == "robot_stopped"]
    assert len(stopped) == 1 and stopped[0]["parked"] is True and stopped[0]["torque_off_unconfirmed"] == []
    return days


@pytest.mark.slow
@pytest.mark.parametrize("condition", ["erik", "ebps", "control"])
@pytest.mark.parametrize("protocol", ["dynamixel", "adelino"])
def test_a_leaver_a_whole_game_and_a_leaver_on_every_protocol_and_condition(
    write_config: WriteConfig, tmp_path: Path, protocol: str, condition: str
) -> None:
    root = tmp_path / "sessions"
    proc = run(
        *("run", "--config", str(config_for(write_config, protocol)), "--sim", "--headless"),
        *("--speed", "8", "--seed", "3", "--condition", condition, "--sessions", "3"),
        *("--autoplay", "leaver,perfect,leaver", "--session-dir", str(root)),
    )
    folders = sessions_under(root)
    days = check_day(folders, ["abandoned", "completed", "abandoned"])
    for events in days:
        start = events[0]
        assert start["type"] == "session_start" and start["condition"] == condition
    assert proc.stdout.count("session written to") == 3
    assert "day: 3 sessions (2 abandoned, 1 completed)" in (root / "avantsatie.log").read_text()


@pytest.mark.slow
@pytest.mark.parametrize("protocol", ["dynamixel", "adelino"])
def test_two_sessions_in_real_time_on_every_protocol(
    write_config: WriteConfig, tmp_path: Path, protocol: str
) -> None:
    root = tmp_path / "sessions"
    run(
        *("run", "--config", str(config_for(write_config, protocol, sped_up=False)), "--sim", "--headless"),
        *("--seed", "5", "--sessions", "2", "--autoplay", "leaver,perfect", "--session-dir", str(root)),
    )
    check_day(sessions_under(root), ["abandoned", "completed"])


@pytest.mark.slow
def test_a_study_plan_runs_to_its_end_on_the_adelino_board(write_config: WriteConfig, tmp_path: Path) -> None:
    study, root = tmp_path / "study", tmp_path / "sessions"
    run("study", "new", str(study), "--participants", "3", "--seed", "2")
    with open(study / "assignment.csv", encoding="utf-8") as f:
        planned = [(r["participant"], r["condition"]) for r in csv.DictReader(f)]
    run(
        *("run", "--config", str(config_for(write_config, "adelino")), "--sim", "--headless"),
        *("--speed", "8", "--seed", "6", "--study", str(study), "--sessions", "0"),
        *("--autoplay", "perfect", "--session-dir", str(root)),
    )
    folders = sessions_under(root)
    check_day(folders, ["completed"] * 3)
    got = []
    for folder in folders:
        summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
        got.append((summary["participant"], summary["condition"]))
    assert got == planned
    with open(study / "assignment.csv", encoding="utf-8") as f:
        assert [r["status"] for r in csv.DictReader(f)] == ["completed"] * 3
