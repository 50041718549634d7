"""A short soak (benchmarks/soak_bench.py's day, three visitors): the real program in virtual time on the
simulated devices, a fault in every session — the piano unplugged and back, the camera lost and back, the
servo bus dropping and corrupting a reply, and in the third session a servo silent long enough that the
bus goes offline (the robot comes back within that session). Every session is whole, every fault
injected is the one logged, and nothing piles up from session to session (tasks, threads, open files).
Then one session on the Adelino board: it browns out, then its cable is pulled and plugged back, and
each time the robot is back within the session."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from avantsatie.cli import load_all
from avantsatie.sim.player import Strategy
from benchmarks.soak_bench import Day, Schedule, back_within, day_events, soak_config
from tests.conftest import ADELINO_CONFIG, WriteConfig

SESSIONS = 3
SHORT = {
    "instruction_page_s = 7.0": "instruction_page_s = 2.0",
    "abandon_after_s = 120.0": "abandon_after_s = 30.0",
}


@pytest.mark.slow
def test_a_short_day_with_a_fault_in_every_session(tmp_path: Path, write_config: WriteConfig) -> None:
    config, pieces = load_all(write_config(SHORT))
    schedule = Schedule(piano=1, camera=1, glitches=1, offline=3, gap_s=(20.0, 40.0))
    day = Day(soak_config(config), SESSIONS, seed=3, root=tmp_path / "s", schedule=schedule,
              visitors=(Strategy.LEAVER,))  # fmt: skip
    assert day.run(pieces) == 0
    sessions = day_events(day.root)
    assert len(sessions) == SESSIONS
    for events in sessions:  # every session whole: its start, its end, nothing lost in between
        assert events[0]["type"] == "session_start" and events[-1]["type"] == "session_end"
    outcomes = [json.loads(p.read_text())["outcome"] for p in sorted(day.root.glob("*/summary.json"))]
    assert outcomes == ["abandoned"] * SESSIONS
    types = [e["type"] for events in sessions for e in events]
    injected = day.injected
    assert injected.piano_unplugs == SESSIONS == types.count("piano_disconnected")
    assert types.count("piano_connected") == SESSIONS + 1  # at start-up, then back after each unplug
    assert injected.camera_losses == SESSIONS == types.count("camera_disconnected")
    assert injected.bus_offline == 1 == types.count("robot_offline")
    checks = [e for events in sessions for e in events if e["type"] == "robot_check"]
    assert len(checks) == SESSIONS - 1  # before each session but the first
    # the robot comes back within the session its bus went offline in (through the filter), not at the next
    offline = next(i for i, events in enumerate(sessions) for e in events if e["type"] == "robot_offline")
    back = [e for e in sessions[offline] if e["type"] == "robot_online"]
    assert len(back) == 1 and back[0]["t"] > next(
        e["t"] for e in sessions[offline] if e["type"] == "robot_offline"
    )
    assert [bool(c.get("restarted")) for c in checks] == [False] * (SESSIONS - 1) and all(
        c["online"] for c in checks
    )
    stopped = next(e for e in sessions[-1] if e["type"] == "robot_stopped")
    assert stopped["parked"] is True
    stats = [e for events in sessions for e in events if e["type"] == "controller_stats"]
    assert sum(s["missed_ticks"] for s in stats) == 0  # virtual time: no tick is ever late
    during = day.probes[:-1]  # the last probe is taken after the robot stopped
    assert len({(p.threads, p.open_files) for p in during}) == 1, during
    assert max(p.tasks for p in during) <= during[0].tasks, during  # fewer while the robot is offline


@pytest.mark.slow
def test_the_adelino_board_rebooting_and_its_cable_pulled_come_back_within_the_session(
    tmp_path: Path, write_config: WriteConfig
) -> None:
    config, pieces = load_all(write_config(SHORT, base=ADELINO_CONFIG))
    schedule = Schedule(piano=99, camera=99, glitches=99, offline=99, reboot=1, cable=1)
    day = Day(soak_config(config), 1, seed=4, root=tmp_path / "s", schedule=schedule,
              visitors=(Strategy.LEAVER,))  # fmt: skip
    assert day.run(pieces) == 0
    (events,) = day_events(day.root)
    assert events[0]["type"] == "session_start" and events[-1]["type"] == "session_end"
    assert (day.injected.board_reboots, day.injected.cable_pulls) == (1, 1)
    reasons = [e["reason"] for e in events if e["type"] == "robot_offline"]
    assert len(reasons) == 2 and reasons[0].startswith("the board is silent"), reasons  # the boot's silence
    assert "is not usable" in reasons[1], reasons  # the port gone with the cable
    assert back_within([events]) == (2, 2)
    back = [e for e in events if e["type"] == "robot_online"]
    away_s = [float(e["detail"].split("after ")[1].split(" s")[0]) for e in back]
    assert all(a >= 1.5 for a in away_s), back  # the boot's 1.82 s, less the 0.3 s its silence took to notice
    stopped = next(e for e in events if e["type"] == "robot_stopped")
    assert stopped["parked"] is True
