"""The real Adelino driver against the simulated board over a pty: start, goals, keep-alive, link check,
the safe ends, the face's LEDs."""

from __future__ import annotations

import asyncio
import itertools
import math
import threading
import time
from collections.abc import Callable

import pytest

from avantsatie.clock import ManualClock, MonotonicClock
from avantsatie.config import DEFAULT_CONFIG, AdelinoTwinConfig, Config, load_config
from avantsatie.devices.servos import adelino_protocol as ap
from avantsatie.devices.servos.adelino_board import (
    EXPRESSION_COLOURS,
    FULL_TRAVEL_S,
    AdelinoBoard,
    open_board_link,
)
from avantsatie.devices.servos.adelino_calibration import calibrations
from avantsatie.devices.servos.adelino_sim import SimAdelinoBoard
from avantsatie.devices.servos.factory import open_servo_bus
from avantsatie.errors import DeviceError

CONFIG = load_config(DEFAULT_CONFIG.with_name("adelino.toml"))
PERIOD_S = 0.02


def config_with(config: Config = CONFIG, **adelino: object) -> Config:
    servos = config.servos.model_copy(update={"adelino": config.servos.adelino.model_copy(update=adelino)})
    return config.model_copy(update={"servos": servos})


# A board whose reset on open is disabled (the 10 µF trick): it holds the pose it was left in (the tests of
# that pose); every other test meets the Uno as it comes, resetting on open.
NO_RESET = config_with(sim=AdelinoTwinConfig(reset_on_open=False, stale_frame=False))


_PAIRS: list[tuple[AdelinoBoard, SimAdelinoBoard]] = []  # the boards a test opened: run_for settles them


async def open_board(
    clock: ManualClock, config: Config = CONFIG, offline: Callable[[str], None] | None = None, **kw: object
) -> tuple[AdelinoBoard, SimAdelinoBoard]:
    board = await open_servo_bus(config.servos, config.robot.joints, clock, on_offline=offline, **kw)  # type: ignore[arg-type]
    assert isinstance(board, AdelinoBoard) and isinstance(board.peer, SimAdelinoBoard)
    _PAIRS[:] = [(board, board.peer)]
    return board, board.peer


async def settled(board: AdelinoBoard, sim: SimAdelinoBoard, limit_s: float = 1.0) -> None:
    """Virtual time: every byte either side wrote has reached the other before the clock moves on (the
    pty's kernel side hands bytes over in wall time, however busy the machine; the clock must not race it)."""
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        link = board._link
        if link is None or not link.alive or not sim.pty.is_open:
            return
        if link.bytes_read >= sim.pty.bytes_sent and sim.bytes_received >= link.bytes_written:
            return
        sim.pty.read_now()
        await asyncio.sleep(0.0005)


async def run_for(clock: ManualClock, seconds: float) -> None:
    """Advance the manual clock a board period at a time, letting the pty carry the bytes each step."""
    for _ in range(round(seconds / PERIOD_S)):
        for board, sim in _PAIRS:
            await settled(board, sim)
        await clock.advance(PERIOD_S)
        await asyncio.sleep(0.001)
        for board, sim in _PAIRS:
            await settled(board, sim)


async def started(
    clock: ManualClock, config: Config = CONFIG, **kw: object
) -> tuple[AdelinoBoard, SimAdelinoBoard]:
    board, sim = await open_board(clock, config, **kw)
    task = asyncio.ensure_future(board.start())
    while not task.done():
        await run_for(clock, PERIOD_S)
    await task
    return board, sim


async def test_start_takes_the_boards_pose_and_goals_reach_the_servos_as_calibrated_pulses() -> None:
    clock = ManualClock()
    start = [0.2, -0.3, 0.1, 0.0, 0.4]
    board, sim = await started(clock, NO_RESET, sim_start_rad=start)
    async with board:
        assert board.online and board.baud == 115200
        assert board.present_rad == pytest.approx(start, abs=0.003)  # the echo, not a measurement
        goals = [0.5, -0.5, 1.0, -0.2, 0.0]
        commanded = await board.write_goals(goals)
        await run_for(clock, 0.1)
        assert commanded == pytest.approx(goals, abs=0.002)
        assert sim.target_us == [c.to_pulse_us(g) for c, g in zip(board.joints, goals, strict=True)]
        assert (
            sim.target_us[1] > CONFIG.servos.joints[1].center_pwm
        )  # J2 is inverted: -0.5 rad → above centre
        assert board.present_rad == pytest.approx(goals, abs=0.002)
        await run_for(clock, 1.0)  # the servos slew at their HK speeds
        assert sim.present_rad() == pytest.approx(goals, abs=0.002)
        outside = await board.write_goals([3.0, -3.0, 0.0, 0.0, 0.0])
        assert outside[:2] == pytest.approx([math.pi / 2, -math.pi / 2], abs=0.002)  # the calibrated range


async def test_the_keepalive_holds_the_pose_so_the_watchdog_never_trips_while_running() -> None:
    clock = ManualClock()
    board, sim = await started(clock, NO_RESET, sim_start_rad=[0.3, 0.0, 0.0, 0.0, 0.0])
    async with board:
        await run_for(clock, 2.0)  # no controller frame at all since start
        assert sim.watchdog_trips == 0 and sim.commands >= 2.0 / 0.1 - 2
        assert sim.present_rad()[0] == pytest.approx(0.3, abs=0.003)
        await board.write_goals([0.1] * 5)
        await run_for(clock, 1.5)
        assert sim.watchdog_trips == 0 and board.faults[0].keepalives > 20


async def test_a_silent_board_takes_the_robot_offline_and_is_sent_nothing_more() -> None:
    clock = ManualClock()
    reasons: list[str] = []
    board, sim = await started(clock, config_with(silence_s=0.05), offline=reasons.append)
    async with board:
        await board.write_goals([0.8, 0.6, -0.7, 0.3, 0.5])
        await run_for(clock, 1.0)
        sim.silent = True
        await run_for(clock, 0.1)
        await asyncio.sleep(0.08)  # wall time too: a silence must be real, not a stalled loop
        await run_for(clock, 0.1)
        assert not board.online and reasons and "silent" in reasons[0]
        frames = sim.commands  # it may be in its bootloader: frames from the last pose would drag it back
        await run_for(clock, 1.0)
        assert sim.commands == frames
        assert await board.write_goals([0.0] * 5) and sim.commands == frames


async def test_a_wrong_echo_takes_the_robot_offline_parked_at_the_watchdog_pose() -> None:
    clock = ManualClock()
    reasons: list[str] = []
    board, sim = await started(clock, config_with(echo_timeout_s=0.05), offline=reasons.append)
    async with board:
        await board.write_goals([0.8, 0.6, -0.7, 0.3, 0.5])
        await run_for(clock, 1.0)
        assert board.online
        before = len(sim.goal_log) - 1  # the controller's pose (its own jump here is the test's, not a park)
        sim.wrong_echo = True
        await run_for(clock, 0.1)
        await asyncio.sleep(0.08)
        await run_for(clock, 0.1)
        assert not board.online and "echo is wrong" in reasons[0] and board.faults[0].wrong_echoes > 0
        await run_for(clock, 4.0)  # the park towards 1500 µs runs on the clock
        widths = [f.widths_us for f in list(sim.goal_log)[before:]]
        assert len(widths) > 10 and widths[-1] == (1500,) * 5  # parked where the watchdog will hold it…
        steps = [max(abs(a - b) for a, b in zip(w, v, strict=True)) for w, v in itertools.pairwise(widths)]
        assert max(steps) < 40  # …through the motion filter, never a jump (≈ 3.6° per frame at most)
        frames = sim.commands
        await run_for(clock, 1.0)
        assert sim.commands == frames and not board.online  # then no more frames; it is not woken
        assert len(reasons) == 1


async def test_start_fails_clearly_when_the_board_says_nothing() -> None:
    clock = ManualClock()
    config = config_with(start_timeout_s=0.05)
    sim = SimAdelinoBoard(calibrations(config), clock)
    sim.silent = True  # from power-up: no firmware answering (a blank Uno, the wrong port)
    sim.start()
    board = AdelinoBoard(config.servos, config.robot.joints, clock, sim.port_name, peer=sim)
    board.attach(await open_board_link(sim.port_name, config.servos.baud, board.receive))
    async with board:
        task = asyncio.ensure_future(board.start())
        while not task.done():
            await run_for(clock, PERIOD_S)
            await asyncio.sleep(0.005)  # wall time too: the timeout is the shorter of clock and wall
        with pytest.raises(DeviceError, match="no state frame from the board") as err:
            await task
        assert "115200 baud" in str(err.value) and sim.commands == 0  # nothing was sent, nothing moved


async def test_a_normal_end_holds_the_last_pose_with_the_watchdog_off() -> None:
    clock = ManualClock()
    board, sim = await started(clock)
    goals = [0.4, 0.2, -0.3, 0.1, 0.0]
    await board.write_goals(goals)
    await run_for(clock, 0.2)
    held = list(sim.target_us)
    await board.close()
    assert sim.watchdog_disabled and sim.target_us == held
    # the twin outlives the port here only for the check: the watchdog would not move the joints
    sim_clock_trips = sim.watchdog_trips
    sim.advance()
    assert sim.watchdog_trips == sim_clock_trips == 0


async def test_a_forced_exit_writes_the_hold_frame_synchronously() -> None:
    clock = ManualClock()
    board, sim = await started(clock)
    async with board:
        await board.write_goals([0.2] * 5)
        await run_for(clock, 0.1)
        board.torque_off_now()
        await asyncio.sleep(0.01)
        sim.receive(b"")  # what the pty already carried has been read by now
        await run_for(clock, 0.04)
        assert sim.watchdog_disabled


async def test_the_face_shows_a_calm_light_per_expression_only_when_enabled() -> None:
    clock = ManualClock()
    board, sim = await started(clock)
    async with board:
        board.show_expression("warm")
        await run_for(clock, 0.1)
        assert sim.led_shows == 0  # off by default
    clock = ManualClock()
    board, sim = await started(clock, config_with(led_matrix=True))
    async with board:
        board.show_expression("warm")  # just up: the servos may still be on their way to the board's pose
        await run_for(clock, 0.1)
        assert sim.led_shows == 0
        await run_for(clock, FULL_TRAVEL_S)
        board.show_expression("warm")
        board.show_expression("warm")
        await run_for(clock, 0.1)
        assert sim.led_shows == 1 and set(sim.pixels) == {EXPRESSION_COLOURS["warm"]}
        board.show_expression("cold")
        await run_for(clock, 0.1)
        assert sim.led_shows == 2 and sim.pixels[0] == EXPRESSION_COLOURS["cold"]
        assert sim.watchdog_trips == 0 and len(sim.pixels) == ap.LED_MATRIX_PIXELS


async def test_in_real_time_the_twin_is_a_device_of_its_own_a_blocked_loop_stalls_only_the_driver() -> None:
    board = await open_servo_bus(CONFIG.servos, CONFIG.robot.joints, MonotonicClock())
    sim = board.peer
    assert isinstance(board, AdelinoBoard) and isinstance(sim, SimAdelinoBoard)
    async with board:
        await board.start()
        await board.write_goals([0.1] * 5)
        await asyncio.sleep(0.05)
        commands, frames = sim.commands, sim.state_frames
        time.sleep(
            0.8
        )  # this loop blocked: the keep-alive thread still writes, the twin's thread still reads
        assert sim.commands - commands >= 3 and sim.state_frames - frames >= 10
        assert sim.watchdog_trips == 0
        assert any(t.name == "sim-adelino-board" for t in threading.enumerate())
    assert not any(t.name == "sim-adelino-board" for t in threading.enumerate())  # closed with the board
