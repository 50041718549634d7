"""The real servo bus against the simulated servos over a pty: start-up, goals, status, faults, exit paths."""

from __future__ import annotations

import asyncio
import json
import logging
import math
import signal
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from avantsatie.clock import Clock, ManualClock, MonotonicClock
from avantsatie.config import Backend, ServosConfig, load_config
from avantsatie.devices.servos import control_table as ct
from avantsatie.devices.servos.bus import ServoBus
from avantsatie.devices.servos.control_table import HardwareError
from avantsatie.devices.servos.dynamixel import Instruction
from avantsatie.devices.servos.factory import open_servo_bus
from avantsatie.devices.servos.sim import Fault, SimServo, SimServoBus
from avantsatie.errors import ConfigError, DeviceError

CONFIG = load_config()
JOINTS = CONFIG.robot.joints
HARNESS = Path(__file__).with_name("servo_exit_harness.py")
LOGGER = "avantsatie.devices"


def servos_config(**update: object) -> ServosConfig:
    # a generous reply timeout keeps a loaded test machine from producing spurious timeouts
    return CONFIG.servos.model_copy(update={"timeout_s": 0.1, **update})


async def until(condition: Callable[[], bool], timeout_s: float = 2.0) -> None:
    """Let the loop run until the simulated servos have served what was sent."""
    async with asyncio.timeout(timeout_s):
        while not condition():
            await asyncio.sleep(0.001)


async def started_bus(clock: Clock, **update: object) -> ServoBus:
    bus = await open_servo_bus(servos_config(**update), JOINTS, clock)
    await bus.start()
    return bus


def custom_sim(clock: ManualClock, servos: Sequence[SimServo]) -> SimServoBus:
    sim = SimServoBus(servos, clock)
    sim.start()
    return sim


def sim_servo(servo_id: int, model: str, ticks: int = 2048) -> SimServo:
    return SimServo(servo_id, ct.servo_model(model), 330.0, start_ticks=ticks)


def configured_sims(skip: int | None = None, model_of: dict[int, str] | None = None) -> list[SimServo]:
    return [
        sim_servo(s.id, (model_of or {}).get(s.id, s.model)) for s in CONFIG.servos.joints if s.id != skip
    ]


# --- start-up --------------------------------------------------------------------------------------


async def test_start_configures_every_servo_and_turns_torque_on() -> None:
    clock = ManualClock()
    start = [0.1, -0.2, 0.3, 0.0, -0.5]
    bus = await open_servo_bus(servos_config(), JOINTS, clock, sim_start_rad=start)
    async with bus:
        await bus.start()
        sim = bus.peer
        assert sim is not None and bus.online
        assert bus.present_rad == pytest.approx(start, abs=math.tau / 4096)
        assert sim.torque_on == (True,) * 5
        for servo, joint in zip(sim.servos, bus.joints, strict=True):
            assert servo.value(ct.OPERATING_MODE) == ct.OPERATING_MODE_POSITION
            assert (servo.value(ct.MIN_POSITION_LIMIT), servo.value(ct.MAX_POSITION_LIMIT)) == (
                joint.min_ticks,
                joint.max_ticks,
            )
            assert servo.value(ct.PROFILE_VELOCITY) == ct.profile_velocity_units(300.0)
        # the goal was set to the present position before torque came on: nothing jumped
        first_on = next(f for f in sim.goal_log if all(f.torque_on))
        assert first_on.goal_ticks == tuple(s.present_ticks for s in sim.servos)
        assert bus.faults[1].failures == 0
        assert await bus.ping(5) == (1200, 48)  # XL330-M288
        sim.inject_fault(5, Fault.NO_REPLY)
        with pytest.raises(
            DeviceError, match=r"servo 5 \(head_yaw\) on .*: timeout .* on ping, 3 attempt\(s\)"
        ):
            await bus.ping(5)
        sim.clear_faults()
    assert sim.torque_on == (False,) * 5


async def test_missing_servo_stops_start_naming_id_port_and_baud() -> None:
    clock = ManualClock()
    sim = custom_sim(clock, configured_sims(skip=3))
    try:
        bus = await open_servo_bus(
            servos_config(backend=Backend.REAL, timeout_s=0.02), JOINTS, clock, sim.port_name
        )
        async with bus:
            with pytest.raises(DeviceError) as raised:
                await bus.start()
        message = str(raised.value)
        assert "servo id(s) 3 " in message and sim.port_name in message and "1000000 baud" in message
        assert not bus.online
        assert not any(any(f.torque_on) for f in sim.goal_log)  # nothing ever had torque on
    finally:
        sim.close()


async def test_wrong_model_stops_start() -> None:
    clock = ManualClock()
    sim = custom_sim(clock, configured_sims(model_of={3: "XM430-W350"}))
    try:
        async with await open_servo_bus(servos_config(), JOINTS, clock, sim.port_name) as bus:
            with pytest.raises(
                DeviceError, match=r"servo 3 \(elbow_pitch\) .* is a XM430-W350 .* says XL430-W250"
            ):
                await bus.start()
        assert sim.torque_on == (False,) * 5
    finally:
        sim.close()


async def test_servo_outside_its_limits_stops_start() -> None:
    clock = ManualClock()
    servos = configured_sims()
    servos[1] = sim_servo(2, "XM430-W350", ticks=3072 + 200)  # ~107°, limits ±90°
    sim = custom_sim(clock, servos)
    try:
        async with await open_servo_bus(servos_config(), JOINTS, clock, sim.port_name) as bus:
            with pytest.raises(
                DeviceError, match=r"servo 2 \(shoulder_pitch\) is at 107\.6°, outside its limits"
            ):
                await bus.start()
        assert sim.torque_on == (False,) * 5
    finally:
        sim.close()


async def test_latched_error_at_start_is_rebooted_away_or_reported() -> None:
    clock = ManualClock()
    sim = custom_sim(clock, configured_sims())
    try:
        sim.servo(4).latch_hardware_error(HardwareError.ELECTRICAL_SHOCK)
        async with await open_servo_bus(servos_config(), JOINTS, clock, sim.port_name) as bus:
            await bus.start()
            assert bus.online and sim.instruction_counts[Instruction.REBOOT] == 1
        sim.servo(2).temperature_c = 95.0  # still too hot after a reboot
        sim.servo(2).latch_hardware_error(HardwareError.OVERHEATING)
        async with await open_servo_bus(servos_config(), JOINTS, clock, sim.port_name) as bus:
            with pytest.raises(DeviceError, match=r"servo 2 .*persists after reboot: overheating"):
                await bus.start()
    finally:
        sim.close()


async def test_config_problems_are_reported_before_anything_opens() -> None:
    joints = list(CONFIG.servos.joints)
    joints[2] = joints[2].model_copy(update={"model": "XL-320"})
    joints[4] = joints[4].model_copy(update={"offset_deg": 150.0})
    with pytest.raises(ConfigError) as raised:
        await open_servo_bus(servos_config(joints=tuple(joints)), JOINTS, ManualClock())
    assert raised.value.problems[0].startswith(
        "servos.joints[2].model: servo model 'XL-320' is not supported"
    )
    assert raised.value.problems[1].startswith(
        "servos.joints[4].offset_deg: servo 5 (joint 'head_yaw'): limits"
    )


async def test_real_backend_names_the_port_it_cannot_open() -> None:
    config = servos_config(backend=Backend.REAL, port="/dev/does-not-exist")
    with pytest.raises(DeviceError, match="cannot open serial port /dev/does-not-exist at 1000000 baud"):
        await open_servo_bus(config, JOINTS, ManualClock())


async def test_servo_port_selects_the_real_bus_even_when_config_says_sim() -> None:
    clock = ManualClock()
    sim = custom_sim(clock, configured_sims())
    try:
        assert CONFIG.servos.backend == Backend.SIM
        async with await open_servo_bus(servos_config(), JOINTS, clock, port=sim.port_name) as bus:
            await bus.start()
            assert bus.peer is None and bus.port == sim.port_name and bus.online
        assert sim.torque_on == (False,) * 5
    finally:
        sim.close()


# --- running -------------------------------------------------------------------------------------


angles = st.one_of(
    st.floats(-4.0, 4.0),
    st.floats(-1e6, 1e6),
    st.sampled_from([math.pi / 2, -math.pi / 2, math.pi, 0.0]),
)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ticks_of_goals=st.lists(st.lists(angles, min_size=5, max_size=5), min_size=1, max_size=25))
async def test_one_sync_write_per_tick_and_never_outside_the_joint_limits(
    ticks_of_goals: list[list[float]],
) -> None:
    clock = ManualClock()
    async with await started_bus(clock) as bus:
        sim = bus.peer
        assert sim is not None
        writes = sim.instruction_counts[Instruction.SYNC_WRITE]
        for goals in ticks_of_goals:
            commanded = await bus.write_goals(goals)
            writes += 1
            await until(lambda w=writes: sim.instruction_counts[Instruction.SYNC_WRITE] == w)
            for joint, goal, angle, servo in zip(bus.joints, commanded, goals, sim.servos, strict=True):
                assert joint.min_ticks <= servo.goal_ticks <= joint.max_ticks
                assert joint.min_rad - 1e-9 <= goal <= joint.max_rad + 1e-9
                if joint.min_rad <= angle <= joint.max_rad:
                    assert goal == pytest.approx(angle, abs=math.tau / 4096)
        assert sim.rejected_writes == []  # the servos' own position limits never had to refuse one


async def test_bad_goal_vectors_are_a_clear_error() -> None:
    async with await started_bus(ManualClock()) as bus:
        with pytest.raises(ValueError, match="not a finite number"):
            await bus.write_goals([0.0, math.nan, 0.0, 0.0, 0.0])
        with pytest.raises(ValueError, match="expected 5, one per joint"):
            await bus.write_goals([0.0])


async def test_status_poll_reports_position_voltage_and_temperature() -> None:
    clock = ManualClock()
    async with await started_bus(clock) as bus:
        goals = [0.4, -0.3, 0.2, -0.1, 0.6]
        commanded = await bus.write_goals(goals)
        sim = bus.peer
        assert sim is not None
        expected = tuple(j.to_ticks(g) for j, g in zip(bus.joints, commanded, strict=True))
        await until(lambda: tuple(s.goal_ticks for s in sim.servos) == expected)
        await clock.advance(0.02)
        await bus.poll_status()
        midway = bus.present_rad
        assert all(abs(m) < abs(g) for m, g in zip(midway, goals, strict=True))  # lags the goal
        await clock.advance(2.0)
        await bus.poll_status()
        assert bus.present_rad == pytest.approx(goals, abs=math.tau / 4096)
        by_id = {s.servo_id: s for s in bus.status}
        assert (by_id[1].voltage_v, by_id[3].voltage_v, by_id[5].voltage_v) == pytest.approx(
            (12.0, 11.1, 5.0), abs=0.1
        )
        assert all(25 <= s.temperature_c < 30 and s.hardware_error == 0 for s in bus.status)
        assert by_id[2].t_s == clock.now()


async def test_timeouts_and_corrupt_replies_are_retried_and_logged(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.INFO, logger=LOGGER)
    clock = ManualClock()
    async with await started_bus(clock, timeout_s=0.3) as bus:
        assert bus.peer is not None
        bus.peer.inject_fault(2, Fault.NO_REPLY, count=2)  # the sync read and the first retry
        bus.peer.inject_fault(4, Fault.BAD_CRC, count=1)
        await bus.poll_status()
        assert bus.online
        assert bus.faults[2].timeouts == 2 and bus.faults[2].failures == 0
        assert bus.faults[4].corrupt_replies == 1 and bus.faults[4].failures == 0
        assert {s.servo_id for s in bus.status} == {1, 2, 3, 4, 5}
    text = caplog.text
    assert "servo 2 (shoulder_pitch): timeout (no reply within 300 ms)" in text
    assert "servo 4 (wrist_roll): corrupt reply (CRC" in text


async def test_a_servo_that_keeps_failing_takes_the_robot_offline(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.INFO, logger=LOGGER)
    clock = ManualClock()
    reasons: list[str] = []
    servos = servos_config(timeout_s=0.02, retries=1, max_consecutive_failures=3)
    bus = await open_servo_bus(servos, JOINTS, clock, on_offline=reasons.append)
    async with bus:
        await bus.start()
        sim = bus.peer
        assert sim is not None
        sim.inject_fault(4, Fault.NO_REPLY)  # unplugged
        for _ in range(2):
            await bus.poll_status()
        assert bus.online and bus.faults[4].consecutive_failures == 2
        await bus.poll_status()
        assert not bus.online and bus.offline_event.is_set()
        assert reasons == [bus.offline_reason]
        assert "servo 4 (wrist_roll) failed 3 requests in a row" in reasons[0]
        assert [s.torque_on for s in sim.servos] == [False, False, False, True, False]  # 4 cannot hear
        assert bus.torque_off_unconfirmed == (4,)
        writes = sim.instruction_counts[Instruction.SYNC_WRITE]
        await bus.write_goals([0.3] * 5)  # offline: nothing is sent, nothing raises
        await bus.poll_status()
        await asyncio.sleep(0.01)
        assert sim.instruction_counts[Instruction.SYNC_WRITE] == writes
    assert "robot offline: servo 4 (wrist_roll)" in caplog.text


async def test_overload_shutdown_is_logged_in_words_and_takes_the_robot_offline(
    caplog: pytest.LogCaptureFixture,
) -> None:
    caplog.set_level(logging.INFO, logger=LOGGER)
    clock = ManualClock()
    async with await started_bus(clock) as bus:
        sim = bus.peer
        assert sim is not None
        sim.servo(3).external_load = 1.1  # something blocks the elbow
        await clock.advance(2.0)
        await bus.poll_status()
        assert not bus.online
        assert bus.offline_reason == "servo 3 (elbow_pitch) shut down: overload"
        assert bus.faults[3].hardware_errors == 1
        assert sim.torque_on == (False,) * 5
    assert "servo 3 (elbow_pitch): hardware error: overload" in caplog.text


async def test_input_voltage_error_is_reported_and_the_robot_stays_online(
    caplog: pytest.LogCaptureFixture,
) -> None:
    caplog.set_level(logging.INFO, logger=LOGGER)
    clock = ManualClock()
    async with await started_bus(clock) as bus:
        assert bus.peer is not None
        bus.peer.servo(3).supply_v = 5.5  # below the XL430-W250's 6.0 V minimum; not in its Shutdown mask
        await clock.advance(0.1)
        await bus.poll_status()
        assert bus.online
        status = {s.servo_id: s for s in bus.status}[3]
        assert status.hardware_error_words == ("input voltage out of range",) and status.voltage_v < 6.0
        bus.peer.servo(3).supply_v = 11.1
        await clock.advance(0.1)
        await bus.poll_status()
        assert {s.servo_id: s for s in bus.status}[3].hardware_error == 0
    assert "servo 3 (elbow_pitch): hardware error: input voltage out of range" in caplog.text
    assert "servo 3 (elbow_pitch): hardware error cleared" in caplog.text


async def test_lost_port_takes_the_robot_offline_without_raising() -> None:
    clock = ManualClock()
    bus = await started_bus(clock)
    assert bus.peer is not None
    bus.peer.close()  # the adapter is unplugged
    await asyncio.sleep(0.05)
    await bus.write_goals([0.1] * 5)
    await bus.poll_status()
    assert not bus.online and bus.offline_reason is not None and bus.port in bus.offline_reason
    await bus.close()


async def test_close_torques_off_every_servo_closes_the_port_and_is_idempotent() -> None:
    clock = ManualClock()
    bus = await started_bus(clock)
    sim = bus.peer
    assert sim is not None
    await bus.close()
    await bus.close()
    assert sim.torque_on == (False,) * 5 and bus.torque_off_unconfirmed == ()
    assert not bus.online and not sim.serving  # the bus owned the simulated servos: closed with it
    with pytest.raises(DeviceError, match="is not usable"):
        bus._link.send(b"\x00")


class WatchedClock(ManualClock):
    """A ManualClock that remembers the deadlines its sleepers wait for."""

    def __init__(self) -> None:
        super().__init__()
        self.deadlines: list[float] = []

    async def sleep_until(self, t: float) -> None:
        if t > self.now():
            self.deadlines.append(t)
        await super().sleep_until(t)


async def test_status_polls_run_at_the_configured_rate_in_clock_time() -> None:
    """4 Hz of clock time: exactly one poll per 0.25 s, and between polls the poller sleeps on the clock."""
    clock = WatchedClock()
    async with await started_bus(clock, status_rate_hz=4.0) as bus:
        assert bus.peer is not None
        reads = bus.peer.instruction_counts[Instruction.SYNC_READ]

        def polls() -> int:
            assert bus.peer is not None
            return bus.peer.instruction_counts[Instruction.SYNC_READ] - reads

        poller = asyncio.create_task(bus.run_status_polls())
        for k in range(5):  # polls at 0, 0.25, … 1.0 s
            await until(
                lambda k=k: polls() >= k + 1 and any(abs(d - 0.25 * (k + 1)) < 1e-9 for d in clock.deadlines)
            )
            assert polls() == k + 1
            await clock.advance(0.125)
            assert polls() == k + 1  # half a period later: nothing more
            await clock.advance(0.125)
        poller.cancel()
        with pytest.raises(asyncio.CancelledError):
            await poller


# --- every exit path, in a real subprocess -----------------------------------------------------------


def run_harness(
    tmp_path: Path, *args: str, send: signal.Signals | None = None
) -> tuple[int, dict[str, object], str]:
    state = tmp_path / "state.json"
    process = subprocess.Popen(
        [sys.executable, "-X", "dev", "-W", "error", str(HARNESS), str(state), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert process.stdout is not None
        if process.stdout.readline().strip() != "READY":
            _, stderr = process.communicate(timeout=30)
            pytest.fail(f"the harness did not start (exit {process.returncode}):\n{stderr}")
        if send is not None:
            subprocess.run(
                [sys.executable, "-c", "import time; time.sleep(0.4)"], check=True
            )  # goals flowing
            process.send_signal(send)
        _, stderr = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    return process.returncode, json.loads(state.read_text()), stderr


def assert_safe_exit(state: dict[str, object], stderr: str) -> None:
    assert state["torque_on"] == [False] * 5, stderr
    assert state["torque_off_unconfirmed"] == []
    assert state["rejected_writes"] == 0
    rest = state["rest_rad"]
    assert state["last_goal_rad_with_torque"] == pytest.approx(
        rest, abs=math.tau / 4096
    )  # moved to rest first
    assert "ResourceWarning" not in stderr and "Traceback" not in stderr.replace("RuntimeError: harness", "")


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_signal_exit_moves_to_rest_and_torques_off(tmp_path: Path, signum: signal.Signals) -> None:
    code, state, stderr = run_harness(tmp_path, send=signum)
    assert code == 128 + signum, stderr
    assert state["path"] == f"signal {int(signum)}" and int(state["goal_frames"]) > 10  # type: ignore[arg-type]
    assert_safe_exit(state, stderr)


@pytest.mark.slow
def test_exception_exit_moves_to_rest_and_torques_off(tmp_path: Path) -> None:
    code, state, stderr = run_harness(tmp_path, "--fail-after", "0.3")
    assert code == 1 and state["path"] == "exception"
    assert "RuntimeError: harness: simulated failure in the controller" in stderr
    assert state["torque_on"] == [False] * 5 and state["torque_off_unconfirmed"] == []


@pytest.mark.slow
def test_normal_exit_moves_to_rest_and_torques_off(tmp_path: Path) -> None:
    code, state, stderr = run_harness(tmp_path, "--duration", "0.3")
    assert code == 0 and state["path"] == "normal end", stderr
    assert_safe_exit(state, stderr)


async def test_emergency_torque_off_reaches_the_servos_without_awaiting_replies() -> None:
    bus = await started_bus(MonotonicClock())
    try:
        assert bus.peer is not None and all(bus.peer.torque_on)
        bus.torque_off_now()  # synchronous: what a forced exit does just before the process dies
        await until(lambda: not any(bus.peer.torque_on))  # type: ignore[union-attr]
    finally:
        await bus.close()
    bus.torque_off_now()  # after close: nothing to do, no error
