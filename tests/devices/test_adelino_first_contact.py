"""First contact with the Adelino board, in virtual time: the Uno's reset on open, the stale frame, the boot's
silence, bytes lost while the LEDs show, a reboot and a pulled cable mid-session — the twin does each, the
driver survives each."""

from __future__ import annotations

import asyncio
import itertools
import os

import pytest

from avantsatie.clock import ManualClock
from avantsatie.config import AdelinoTwinConfig
from avantsatie.devices.servos import adelino_protocol as ap
from avantsatie.devices.servos.adelino_board import FULL_TRAVEL_S, AdelinoBoard, open_board_link
from avantsatie.devices.servos.adelino_calibration import calibrations
from avantsatie.devices.servos.adelino_sim import BYTE_S, FirmwareParser, SimAdelinoBoard
from tests.devices.test_adelino_board import CONFIG, PERIOD_S, config_with, open_board, run_for, started

BOOT_S = AdelinoTwinConfig().boot_s
LED_FRAME = ap.led_command([(10, 20, 30)] * ap.LED_MATRIX_PIXELS)


async def carried(board: AdelinoBoard, sim: SimAdelinoBoard) -> None:
    """Virtual time: every byte the driver wrote reaches the twin before the clock moves on (the pty's kernel
    side may hand it over late, and the twin times each byte by when it reads it)."""
    link = board._link
    assert link is not None
    for _ in range(2000):
        if sim.bytes_received >= link.bytes_written:
            return
        sim.pty.read_now()
        await asyncio.sleep(0.0002)
    raise AssertionError(f"the pty did not carry {link.bytes_written - sim.bytes_received} bytes")


async def run_carried(
    clock: ManualClock, board: AdelinoBoard, sim: SimAdelinoBoard, seconds: float, step_s: float = 0.001
) -> None:
    for _ in range(round(seconds / step_s)):
        await carried(board, sim)
        await clock.advance(step_s)
        await carried(board, sim)


def test_the_twins_defaults_are_the_unos_first_contact() -> None:
    twin = CONFIG.servos.adelino.sim
    assert twin.reset_on_open and twin.stale_frame and twin.boot_s == pytest.approx(1.82)
    assert twin.uart_buffer_bytes == 3


async def test_a_stale_frame_then_the_boots_silence_the_board_is_ready_only_after_the_reset() -> None:
    clock = ManualClock()
    offline: list[str] = []
    board, sim = await open_board(clock, offline=offline.append, sim_start_rad=[0.4, 0.2, 0.0, 0.0, 0.3])
    async with board:
        task = asyncio.ensure_future(board.start())
        await run_for(clock, 0.1)
        assert sim.boots == 1 and sim.stale_frames == 1  # the open reset it; a frame from before arrived
        assert board.last_state is not None and board.last_state.widths_us != (1500,) * 5  # … the stale one
        assert not task.done() and not board.ready  # … which is not "ready"
        await run_for(clock, 1.0)
        await asyncio.sleep(0.4)  # wall time passes too: the boot's silence is real
        await run_for(clock, 0.5)
        assert not task.done() and not board.online and not offline  # silent, booting: no alarm
        while not task.done():
            await run_for(clock, PERIOD_S)
        await task
        assert clock.now() >= BOOT_S  # ready on the frames after the boot
        assert board.online and board.present_rad == pytest.approx(
            [c.to_rad(1500) for c in board.joints], abs=1e-6
        )
        await board.write_goals([0.1] * 5)
        await run_for(clock, 1.0)
        await asyncio.sleep(0.1)
        await run_for(clock, 0.5)
        assert board.online and not offline and sim.watchdog_trips == 0


async def test_bytes_sent_while_the_board_boots_go_to_the_bootloader() -> None:
    clock = ManualClock()
    sim = SimAdelinoBoard(calibrations(CONFIG), clock)
    sim.start()
    frames: list[object] = []
    link = await open_board_link(sim.port_name, 115200, frames.append)
    try:
        await run_for(clock, 0.1)
        assert sim.booting
        link.send(ap.joint_command([1600] * 5))
        await run_for(clock, 0.1)
        assert sim.commands == 0 and sim.bytes_lost_to_boot == ap.COMMAND_SIZE
        await run_for(clock, BOOT_S)
        link.send(ap.joint_command([1600] * 5))
        await run_for(clock, 0.1)
        assert sim.commands == 1 and sim.target_us == [1600] * 5
    finally:
        await link.close(1.0)
        sim.close()


def test_the_firmware_parser_swallows_the_frame_after_a_damaged_one() -> None:
    parser = FirmwareParser()
    good = [ap.joint_command([1500 + i] * 5) for i in range(3)]
    damaged = good[0][:6] + good[0][9:]  # three bytes lost mid-frame
    out = [parser.feed(b) for b in damaged + good[1] + good[2] + good[0]]
    obeyed = [f for f in out if f is not None]
    # the damaged frame is completed with the next frame's first bytes: both are lost; then in sync again
    assert [f.widths_us[0] for f in obeyed] == [1502, 1500]
    assert parser.corrupt_frames == 1


async def test_while_the_leds_show_the_twin_loses_what_arrives_after_its_uart_buffer() -> None:
    clock = ManualClock()
    sim = SimAdelinoBoard(calibrations(CONFIG), clock, twin=AdelinoTwinConfig(reset_on_open=False))
    sim.start()
    try:
        sim.receive(ap.joint_command([1600] * 5))
        assert sim.commands == 1
        # an LED frame and two joint frames back to back: the show starts after the LED frame's last byte
        sim.receive(LED_FRAME + ap.joint_command([1700] * 5) + ap.joint_command([1800] * 5))
        show_bytes = 32 * 30e-6 / BYTE_S
        assert sim.led_shows == 1 and sim.bytes_lost_to_leds == pytest.approx(show_bytes - 3, abs=1)
        assert sim.commands == 1 and sim.target_us == [1600] * 5  # both joint frames lost
        await clock.advance(0.05)
        sim.receive(ap.joint_command([1900] * 5))  # later on the wire: obeyed
        assert sim.commands == 2 and sim.target_us == [1900] * 5
    finally:
        sim.close()


async def test_the_driver_sends_nothing_while_the_board_shows_and_one_led_frame_per_face() -> None:
    clock = ManualClock()
    board, sim = await started(clock, config_with(led_matrix=True))
    async with board:
        faces = itertools.cycle(["warm", "warm", "warm", "cold", "neutral"])
        for tick in range(120):
            await board.write_goals([0.3 * ((tick // 25) % 2)] * 5)
            if tick % 3 == 0:
                board.show_expression(next(faces))  # right after a joint frame, before the next
                await board.write_goals([0.3 * ((tick // 25) % 2)] * 5)  # a frame due at once: it waits
            await run_carried(clock, board, sim, PERIOD_S)
        await run_carried(clock, board, sim, 0.1)
        assert sim.led_shows == board.led_frames_sent > 10
        assert board.led_frames_sent < 120 // 3  # only when the face changes
        assert sim.bytes_lost_to_leds == 0 and sim.parse_stats == (0, 0)  # nothing lost, nothing damaged
        assert board.deferred_frames > 10  # the frames due meanwhile went out after the show
        assert sim.watchdog_trips == 0 and board.online


async def test_a_brown_out_reboot_mid_session_comes_back_within_it_through_the_filter() -> None:
    clock = ManualClock()
    events: list[str] = []
    config = config_with(silence_s=0.1)
    board, sim = await started(
        clock, config, offline=lambda r: events.append(f"off: {r}"), on_online=lambda d: events.append("on")
    )
    async with board:
        polls = asyncio.ensure_future(board.run_status_polls())
        goal = [0.9, -0.6, 0.8, 0.4, -0.7]
        for _ in range(100):
            await board.write_goals(goal)
            await run_for(clock, PERIOD_S)
        assert board.online and sim.target_us == list(board.widths_for(goal))
        sim.reboot()
        before = len(sim.goal_log) - 1  # from the reboot's 1500 µs on
        for step in range(300):  # the controller goes on commanding the same goal
            await board.write_goals(goal)
            await run_for(clock, PERIOD_S)
            if step % 10 == 0:
                await asyncio.sleep(0.03)  # the silence is real in wall time too
        assert events[0].startswith("off: the board is silent") and events[1:] == ["on"]
        assert board.online and board.comebacks == 1 and not board.rejoining
        widths = [f.widths_us for f in list(sim.goal_log)[before:]]
        assert widths[0] == (1500,) * 5 and widths[-1] == board.widths_for(goal)  # from 1500 µs to the goal…
        steps = [max(abs(a - b) for a, b in zip(w, v, strict=True)) for w, v in itertools.pairwise(widths)]
        assert max(steps) < 40  # … through the motion filter, never a jump
        polls.cancel()


async def test_a_pulled_cable_mid_session_comes_back_within_it() -> None:
    clock = ManualClock()
    events: list[str] = []
    config = CONFIG.model_copy(
        update={"servos": config_with(silence_s=0.1).servos.model_copy(update={"reconnect_s": 0.1})}
    )
    board, sim = await started(
        clock, config, offline=lambda r: events.append(f"off: {r}"), on_online=lambda d: events.append("on")
    )
    async with board:
        polls = asyncio.ensure_future(board.run_status_polls())
        goal = [0.5, 0.3, -0.4, 0.2, 0.6]
        for _ in range(50):
            await board.write_goals(goal)
            await run_for(clock, PERIOD_S)
        port = board.port
        sim.unplug()
        for _ in range(30):
            await board.write_goals(goal)
            await run_for(clock, PERIOD_S)
            await asyncio.sleep(0.01)
        assert not board.online and events and events[0].startswith("off:") and not os.path.exists(port)
        boots = sim.boots
        sim.plug()
        for step in range(400):
            await board.write_goals(goal)
            await run_for(clock, PERIOD_S)
            if step % 10 == 0:
                await asyncio.sleep(0.01)
            if board.online and not board.rejoining:
                break
        assert board.online and events[-1] == "on" and board.port == port
        await board.write_goals(goal)
        await run_for(clock, 0.1)
        assert sim.boots >= boots + 2  # powered up, then reset again by the driver's open
        assert sim.target_us == list(board.widths_for(goal))
        polls.cancel()


async def test_the_shows_detach_stretches_a_pulse_that_was_high_and_that_servo_jumps() -> None:
    """Shows at many instants of the servo library's 20 ms frame: the ones that land in a joint's pulse
    stretch it (2.7–30 ms) and that joint jumps towards 2500 µs at its full speed, then slews back."""
    for detach in (True, False):
        clock = ManualClock()
        twin = AdelinoTwinConfig(reset_on_open=False, detach_on_show=detach)
        sim = SimAdelinoBoard(calibrations(CONFIG), clock, twin=twin)
        sim.start()
        try:
            sim.receive(ap.joint_command([1500] * 5))
            for _ in range(60):
                await clock.advance(0.0137)  # against the 20 ms frame: every phase in turn
                sim.receive(ap.joint_command([1500] * 5) + LED_FRAME)
                sim.advance()
            share = len(sim.stretches) / sim.led_shows
            if not detach:
                assert not sim.stretches and sim.led_shows == 60
                continue
            assert 0.2 < share < 0.6  # five 1.5 ms pulses in each 20 ms: 37 % of the instants
            for stretch in sim.stretches:
                assert 0.0027 <= stretch.pulse_s <= 0.030 and not stretch.mid_motion
                speed = sim.speed_us_s[stretch.joint]
                assert stretch.jump_us == pytest.approx(speed * stretch.pulse_s)  # towards 2500 µs
            await clock.advance(0.2)
            sim.advance()
            assert sim.position_us == pytest.approx([1500.0] * 5)  # … and back
        finally:
            sim.close()


async def test_the_driver_changes_the_face_only_while_the_arm_holds_still() -> None:
    """The arm steps between two poses (each step takes the slowest servo ~0.1 s) while the face changes
    every few ticks: no show lands while a servo moves, so no moving servo's pulse is stretched; the faces
    due meanwhile are shown once it holds still."""
    clock = ManualClock()
    board, sim = await started(clock, config_with(led_matrix=True))
    async with board:
        await run_carried(clock, board, sim, FULL_TRAVEL_S)  # the servos reach the board's pose first
        faces = itertools.cycle(["warm", "cold", "neutral"])
        for tick in range(200):
            await board.write_goals([0.5 * ((tick // 12) % 2)] * 5)
            if tick % 2 == 0:
                board.show_expression(next(faces))
            await run_carried(clock, board, sim, PERIOD_S)
        await run_carried(clock, board, sim, 0.1)
        assert sim.led_shows == board.led_frames_sent >= 10  # faces still change, at the rests
        assert sim.shows_mid_motion == 0 and not [s for s in sim.stretches if s.mid_motion]
        assert board.faces_held_for_motion > 0 and sim.bytes_lost_to_leds == 0 and board.online
