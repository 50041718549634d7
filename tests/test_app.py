"""The supervisor, through real subprocesses: signals, a failing task, the session on every path."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from avantsatie.day import Outcome
from avantsatie.game.session import read_events
from avantsatie.messages import NoteEvent
from avantsatie.operator import CONSOLE, NotApplicable, UnknownAction
from tests.conftest import REPO, SUBPROCESS_ENV, WriteConfig
from tests.day_doubles import DayUnderTest, RobotDouble

RUN = ["run", "--sim", "--headless", "--autoplay", "trial-and-error", "--seed", "2"]


def final_torque(folder: Path) -> list[str]:
    """The torque state of every simulated servo in the last frame they received."""
    lines = (folder / "servo_goals.csv").read_text(encoding="utf-8").splitlines()
    header, last = lines[0].split(","), lines[-1].split(",")
    return [v for h, v in zip(header, last, strict=True) if h.endswith("_torque")]


def start(args: list[str], module: list[str] | None = None) -> subprocess.Popen[str]:
    cmd = [sys.executable, *(module or ["-m", "avantsatie"]), *args]
    return subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=SUBPROCESS_ENV
    )


def wait_for_events(root: Path, count: int, timeout_s: float = 60) -> Path:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for events in root.glob("*/events.jsonl"):
            if events.read_text(encoding="utf-8").count("\n") >= count:
                return events.parent
        time.sleep(0.05)
    raise AssertionError(f"fewer than {count} events after {timeout_s} s")


@pytest.mark.slow
@pytest.mark.parametrize(("signum", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_mid_game_stops_cleanly_with_the_session_readable(
    tmp_path: Path, signum: int, code: int
) -> None:
    proc = start([*RUN, "--speed", "5", "--session-dir", str(tmp_path)])
    try:
        folder = wait_for_events(tmp_path, 30)
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, err
    name = signal.Signals(signum).name
    assert f"stopped: {name} received" in err and "Traceback" not in err
    events = read_events(folder)
    assert events[-1]["type"] == "session_end" and events[-1]["exit_code"] == code
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["completed"] is False and summary["exit_reason"] == f"{name} received"
    assert str(folder) in out
    assert final_torque(folder) == ["0"] * 5
    assert next(e for e in events if e["type"] == "robot_stopped")["parked"] is True


@pytest.mark.slow
def test_a_second_signal_forces_the_exit(tmp_path: Path) -> None:
    proc = start([*RUN, "--speed", "1", "--session-dir", str(tmp_path)])
    try:
        wait_for_events(tmp_path, 8)
        proc.send_signal(signal.SIGTERM)
        time.sleep(0.02)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143
    assert "second SIGTERM: forced exit" in err


@pytest.mark.slow
def test_a_failing_task_stops_the_run_with_its_reason_in_one_line(tmp_path: Path) -> None:
    proc = start(
        [*RUN, "--speed", "10", "--session-dir", str(tmp_path)],
        module=[str(REPO / "tests" / "app_failure_harness.py")],
    )
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    lines = [line for line in err.splitlines() if "stopped:" in line]
    assert len(lines) == 1 and "sim-player failed: Trip: the simulated player tripped" in lines[0]
    assert "Traceback" not in err
    folder = next(p for p in tmp_path.iterdir() if p.is_dir())
    end = read_events(folder)[-1]
    assert end["type"] == "session_end" and end["exit_code"] == 1 and "tripped" in end["reason"]
    assert final_torque(folder) == ["0"] * 5  # the robot went safe


@pytest.mark.slow
def test_servo_port_selects_the_real_bus_and_missing_servos_stop_before_the_game(tmp_path: Path) -> None:
    """`--servo-port` drives the real bus even with --sim; a port where no servo answers stops start-up."""
    master, slave = os.openpty()
    try:
        port = os.ttyname(slave)
        proc = start([*RUN, "--servo-port", port, "--session-dir", str(tmp_path)])
        _, err = proc.communicate(timeout=60)
    finally:
        os.close(master)
        os.close(slave)
    assert proc.returncode == 1, err
    line = next(line for line in err.splitlines() if "stopped:" in line)
    assert f"no reply from servo id(s) 1, 2, 3, 4, 5 on {port} at 1000000 baud" in line
    folder = next(p for p in tmp_path.iterdir() if p.is_dir())
    types = [e["type"] for e in read_events(folder)]
    assert "game_start" not in types and types[-1] == "session_end"
    goals = (folder / "servo_goals.csv").read_text(encoding="utf-8").splitlines()[1:]
    assert all(",nan," in row for row in goals)  # no joint was ever commanded (torque off, at most)


@pytest.mark.slow
def test_closing_the_window_ends_the_run_safely(tmp_path: Path) -> None:
    args = [
        "run",
        "--sim",
        "--autoplay",
        "perfect",
        "--speed",
        "5",
        "--session-dir",
        str(tmp_path),
    ]  # a window
    proc = start(args, module=[str(REPO / "tests" / "app_window_close_harness.py")])
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    folder = next(p for p in tmp_path.iterdir() if p.is_dir())
    end = read_events(folder)[-1]
    assert end["type"] == "session_end" and end["reason"] == "window closed" and end["completed"] is False
    assert final_torque(folder) == ["0"] * 5


# Replies cross two processes on a shared, loaded machine: a generous reply timeout, as in test_servo_bus.py.
PATIENT = {"timeout_s = 0.02": "timeout_s = 0.1"}


class ServoProcess:
    """tests/devices/sim_servo_process.py: simulated servos that outlive the program under test."""

    def __init__(self) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, str(REPO / "tests" / "devices" / "sim_servo_process.py")],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            env=SUBPROCESS_ENV,
        )
        self.port = self.expect("PORT").split()[1]

    def expect(self, word: str) -> str:
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()
        assert line.startswith(word), f"servo process said {line!r} (expected {word})"
        return line

    def send(self, command: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def state(self) -> dict[str, object]:
        self.send("state")
        state: dict[str, object] = json.loads(self.expect("{"))
        return state

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        try:
            self.proc.wait(timeout=10)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait()
            assert self.proc.stdout is not None
            self.proc.stdout.close()


def wait_for_event(root: Path, kind: str, timeout_s: float = 60) -> Path:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for events in root.glob("*/events.jsonl"):
            if f'"type": "{kind}"' in events.read_text(encoding="utf-8"):
                return events.parent
        time.sleep(0.05)
    raise AssertionError(f"no {kind} event after {timeout_s} s")


def forced_exit_against(servos: ServoProcess, config: Path, *, resume: bool) -> tuple[int, str]:
    """The game on the servo process's port; once the robot is up, stall the bus and signal twice; with
    `resume`, the bus takes bytes again once the program has begun its forced exit (not at a time: a
    graceful stop that the resumed bus let finish before the second signal came would test nothing)."""
    sessions = config.parent / "sessions"
    proc = start([*RUN, "--config", str(config), "--servo-port", servos.port, "--session-dir", str(sessions)])
    try:
        wait_for_event(sessions, "robot_ready")
        servos.send("stall")
        servos.expect("STALLED")
        proc.send_signal(signal.SIGTERM)
        assert proc.stderr is not None
        first = proc.stderr.readline()  # the first signal handled (two at once could merge into one)
        assert "SIGTERM received: stopping" in first, first
        proc.send_signal(signal.SIGTERM)
        if resume:
            while "second SIGTERM: forced exit" not in first:  # a warning of the stalled bus may come first
                line = proc.stderr.readline()
                assert line, first  # the program ended without a forced exit
                first += line
            servos.send("resume")
            servos.expect("RESUMED")
        _, err = proc.communicate(timeout=30)  # bounded even while the servos take no byte
        err = first + err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, err


@pytest.mark.slow
def test_a_forced_exit_turns_torque_off_at_servos_that_outlive_the_program(write_config: WriteConfig) -> None:
    servos = ServoProcess()
    try:
        # the bus takes bytes again: the blocked torque-off write goes through, and is read back
        code, err = forced_exit_against(servos, write_config(PATIENT), resume=True)
        state = servos.state()
    finally:
        servos.close()
    assert code == 143 and "second SIGTERM: forced exit" in err, err
    assert "not confirmed" not in err, err  # read back from the servos before the process died
    assert state["torque_on"] == [False] * 5


@pytest.mark.slow
def test_a_forced_exit_is_bounded_when_the_servos_take_no_byte(write_config: WriteConfig) -> None:
    servos = ServoProcess()
    try:
        code, err = forced_exit_against(servos, write_config(PATIENT), resume=False)  # never reads again
    finally:
        servos.close()
    assert code == 143 and "second SIGTERM: forced exit" in err, err
    assert "torque off not confirmed by servo id(s) [1, 2, 3, 4, 5]: switch the servo power off" in err


# ---- the day and the operator, each without the rest (no devices, a clock that moves when told) ------


async def test_the_day_plays_sessions_in_turn_and_checks_the_robot_between_them(tmp_path: Path) -> None:
    robot = RobotDouble(online=False)  # went offline in the first session: the check restarts it
    under = DayUnderTest(tmp_path, robot, sessions=3)
    day, operator, clock = under.day, under.operator, under.clock
    day.open_session(0)
    run = asyncio.create_task(day.run(under.spawn))
    for index in range(3):
        await clock.advance(1.0)
        assert day.current is not None and day.current.index == index
        assert day.current.participant == f"anon-{index + 1:03d}"
        assert operator.act("abort", CONSOLE).detail == "session aborted"
        with pytest.raises(NotApplicable, match="already ending"):
            operator.act("abort", CONSOLE)
        await clock.advance(1.0)
    await run
    assert under.stops == [(0, "aborted by the operator")]  # the last session is left for the app to close
    last = day.current
    assert last is not None and last.index == 2
    day.close_session(last, Outcome(0, "aborted by the operator"))
    folders = sorted(p for p in tmp_path.iterdir() if p.is_dir())
    assert len(folders) == 3 and day.outcomes == {"aborted": 3}
    checks = [[e for e in read_events(f) if e["type"] == "robot_check"] for f in folders]
    assert checks[0] == []
    assert checks[1][0]["online"] is False and checks[1][0]["restarted"] is True
    assert checks[2][0]["online"] is True and "restarted" not in checks[2][0]
    assert robot.restarts == 1 and day.faults == 1
    assert day.summary_line() == "day: 3 sessions (3 aborted), 1 faults"
    for folder in folders:
        ops = [e for e in read_events(folder) if e["type"] == "operator"]
        assert [(e["action"], e["source"]) for e in ops] == [("abort", "console"), ("abort", "console")]
        assert json.loads((folder / "summary.json").read_text())["outcome"] == "aborted"


async def test_the_operator_checks_each_action_and_logs_it_with_its_source(tmp_path: Path) -> None:
    robot = RobotDouble()
    under = DayUnderTest(tmp_path, robot, sessions=1)
    day, operator, clock = under.day, under.operator, under.clock
    current = day.open_session(0)
    run = asyncio.create_task(day.run(under.spawn))
    await clock.advance(1.0)
    with pytest.raises(NotApplicable, match="not paused"):
        operator.act("resume", CONSOLE)
    assert operator.act("pause", CONSOLE).detail == "paused"
    assert operator.view().paused and current.clock.paused
    with pytest.raises(NotApplicable, match="already paused"):
        operator.act("pause", CONSOLE)
    day.note(NoteEvent(62, 100, 1, True, clock.now()))  # ignored while paused, and logged
    operator.key("pause")  # F2 toggles: resumes
    assert not current.clock.paused
    with pytest.raises(NotApplicable, match="awake"):
        operator.act("wake", CONSOLE)
    done = operator.act("rest", CONSOLE)
    with pytest.raises(NotApplicable, match="busy"):
        operator.act("wake", CONSOLE)
    assert done.finished is not None and await done.finished == "resting, torque off"
    assert robot.resting and operator.view().robot_resting
    operator.key("robot")  # F3 toggles: wakes
    await asyncio.gather(*under.tasks)
    assert robot.calls == ["rest", "wake"] and not robot.resting
    with pytest.raises(NotApplicable, match="already waiting for the next participant"):
        operator.act("next", CONSOLE)
    with pytest.raises(UnknownAction, match="pause, resume, rest, wake, abort, next"):
        operator.act("dance", CONSOLE)
    operator.key("help")
    assert operator.view().help
    operator.key("abort")
    await clock.advance(1.0)
    await run
    ops = [(e["action"], e["detail"], e["source"]) for e in under.events(0) if e["type"] == "operator"]
    assert ops == [
        ("resume", "not paused", "console"),
        ("pause", "paused", "console"),
        ("pause", "already paused", "console"),
        ("pause", "resumed", "keyboard"),
        ("wake", "the robot is awake", "console"),
        ("rest", "resting, torque off", "console"),
        ("wake", "busy: the robot is being rested, woken or started", "console"),
        ("rest", "resting, torque off", "console"),  # done
        ("robot", "waking", "keyboard"),
        ("robot", "awake", "keyboard"),  # done
        ("next", "already waiting for the next participant", "console"),
        ("abort", "session aborted", "keyboard"),
    ]
    ignored = [e for e in under.events(0) if e["type"] == "note_ignored"]
    assert [(e["note"], e["reason"]) for e in ignored] == [(62, "paused")]
