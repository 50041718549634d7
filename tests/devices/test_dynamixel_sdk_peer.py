"""Reference peer: the official dynamixel-sdk drives our simulated servos over a pty, and our packets match
the SDK's byte for byte wherever the SDK is correct (everywhere but its transmit stuffing)."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator

import dynamixel_sdk as dxl
import pytest

from avantsatie.clock import ManualClock
from avantsatie.config import load_config
from avantsatie.devices.servos import control_table as ct
from avantsatie.devices.servos.dynamixel import (
    BROADCAST_ID,
    ping_packet,
    read_packet,
    reboot_packet,
    sync_read_packet,
    sync_write_packet,
    write_packet,
)
from avantsatie.devices.servos.sim import SimServoBus

CONFIG = load_config()


class CapturePort:
    """A duck-typed PortHandler that records what the SDK writes and reads nothing back."""

    def __init__(self) -> None:
        self.is_using = False
        self.written: list[bytes] = []
        self.baudrate = 1_000_000
        self._left = 0

    def clearPort(self) -> None:
        pass

    def writePort(self, packet: list[int]) -> int:
        self.written.append(bytes(packet))
        return len(packet)

    def readPort(self, length: int) -> bytes:
        return b""

    def setPacketTimeout(self, length: int) -> None:
        self._left = 2

    def setPacketTimeoutMillis(self, msec: float) -> None:
        self._left = 2

    def isPacketTimeout(self) -> bool:
        self._left -= 1
        return self._left < 0

    def getBaudRate(self) -> int:
        return self.baudrate


HANDLER = dxl.PacketHandler(2.0)


def sdk_bytes(call: object) -> bytes:
    port = CapturePort()
    call(port)  # type: ignore[operator]
    return port.written[0]


def sdk_sync_write(address: int, length: int, values: dict[int, bytes]) -> bytes:
    port = CapturePort()
    group = dxl.GroupSyncWrite(port, HANDLER, address, length)
    for servo_id, data in values.items():
        group.addParam(servo_id, list(data))
    group.txPacket()
    return port.written[0]


def sdk_sync_read(address: int, length: int, ids: list[int]) -> bytes:
    port = CapturePort()
    group = dxl.GroupSyncRead(port, HANDLER, address, length)
    for servo_id in ids:
        group.addParam(servo_id)
    group.txPacket()
    return port.written[0]


@pytest.mark.parametrize(
    ("ours", "sdk"),
    [
        (ping_packet(1), lambda: sdk_bytes(lambda p: HANDLER.ping(p, 1))),
        (ping_packet(252), lambda: sdk_bytes(lambda p: HANDLER.ping(p, 252))),
        (ping_packet(BROADCAST_ID), lambda: sdk_bytes(lambda p: HANDLER.broadcastPing(p))),
        (read_packet(3, 132, 4), lambda: sdk_bytes(lambda p: HANDLER.read4ByteTxRx(p, 3, 132))),
        (read_packet(2, 70, 1), lambda: sdk_bytes(lambda p: HANDLER.read1ByteTxRx(p, 2, 70))),
        (
            write_packet(4, 116, (3000).to_bytes(4, "little")),
            lambda: sdk_bytes(lambda p: HANDLER.write4ByteTxOnly(p, 4, 116, 3000)),
        ),
        (write_packet(1, 64, b"\x00"), lambda: sdk_bytes(lambda p: HANDLER.write1ByteTxRx(p, 1, 64, 0))),
        (
            write_packet(5, 112, (218).to_bytes(4, "little")),
            lambda: sdk_bytes(lambda p: HANDLER.write4ByteTxOnly(p, 5, 112, 218)),
        ),
        (reboot_packet(7), lambda: sdk_bytes(lambda p: HANDLER.reboot(p, 7))),
        (
            sync_write_packet(116, 4, {i: (1000 + 400 * i).to_bytes(4, "little") for i in (1, 2, 3, 4, 5)}),
            lambda: sdk_sync_write(
                116, 4, {i: (1000 + 400 * i).to_bytes(4, "little") for i in (1, 2, 3, 4, 5)}
            ),
        ),
        (
            sync_write_packet(64, 1, {i: b"\x00" for i in (1, 2, 3, 4, 5)}),
            lambda: sdk_sync_write(64, 1, {i: b"\x00" for i in (1, 2, 3, 4, 5)}),
        ),
        (sync_read_packet(132, 15, [1, 2, 3, 4, 5]), lambda: sdk_sync_read(132, 15, [1, 2, 3, 4, 5])),
        (sync_read_packet(70, 1, [3]), lambda: sdk_sync_read(70, 1, [3])),
    ],
)
def test_our_packets_match_the_sdk_byte_for_byte(ours: bytes, sdk: object) -> None:
    assert ours.hex(" ") == sdk().hex(" ")  # type: ignore[operator]


def test_the_sdk_drops_stuffing_on_transmit_and_we_do_not() -> None:
    """The SDK's own bug (docs/dependencies.md): here the manual's rule is the reference."""
    payload = b"\xff\xff\xfd\x00"
    sdk = sdk_bytes(lambda p: HANDLER.writeTxOnly(p, 1, 116, 4, list(payload)))
    ours = write_packet(1, 116, payload)
    assert sdk[5] == 0x09 and b"\xff\xff\xfd\xfd" not in sdk  # unstuffed, LEN 9
    assert ours[5] == 0x0A and b"\xff\xff\xfd\xfd\x00" in ours  # stuffed, LEN counts the extra FD


# --- the SDK as a peer of the simulated servos, over a real pty --------------------------------------


@pytest.fixture
async def sdk_on_sim(
    monkeypatch: pytest.MonkeyPatch,
) -> AsyncIterator[tuple[dxl.PortHandler, SimServoBus, ManualClock]]:
    # The SDK waits 2 × 16 ms (its USB latency allowance) for a reply; on a loaded test machine the simulated
    # servos' event loop can be slower than that, so allow it more.
    monkeypatch.setattr(dxl.port_handler, "LATENCY_TIMER", 100)
    clock = ManualClock()
    sim = SimServoBus.from_config(CONFIG.servos, CONFIG.robot.joints, clock)
    sim.start()
    port = dxl.PortHandler(sim.port_name)
    assert await asyncio.to_thread(port.openPort)
    assert await asyncio.to_thread(port.setBaudRate, 1_000_000)
    try:
        yield port, sim, clock
    finally:
        port.closePort()
        sim.close()


async def test_sdk_pings_every_simulated_servo(
    sdk_on_sim: tuple[dxl.PortHandler, SimServoBus, ManualClock],
) -> None:
    port, _, _ = sdk_on_sim
    for servo in CONFIG.servos.joints:
        model, result, error = await asyncio.to_thread(HANDLER.ping, port, servo.id)
        assert (result, error) == (dxl.COMM_SUCCESS, 0)
        assert model == ct.servo_model(servo.model).number
    _, result, _ = await asyncio.to_thread(HANDLER.ping, port, 42)
    assert result == dxl.COMM_RX_TIMEOUT


async def test_sdk_reads_writes_and_sync_writes_the_simulated_servos(
    sdk_on_sim: tuple[dxl.PortHandler, SimServoBus, ManualClock],
) -> None:
    port, sim, clock = sdk_on_sim
    ids = [s.id for s in CONFIG.servos.joints]
    value, result, error = await asyncio.to_thread(
        HANDLER.read4ByteTxRx, port, 1, ct.PRESENT_POSITION.address
    )
    assert (value, result, error) == (2048, dxl.COMM_SUCCESS, 0)

    for servo_id in ids:
        result, error = await asyncio.to_thread(
            HANDLER.write1ByteTxRx, port, servo_id, ct.TORQUE_ENABLE.address, 1
        )
        assert (result, error) == (dxl.COMM_SUCCESS, 0)
    # EEPROM is locked with torque on: the SDK sees the simulated servo's access error
    result, error = await asyncio.to_thread(HANDLER.write1ByteTxRx, port, 1, ct.OPERATING_MODE.address, 1)
    assert result == dxl.COMM_SUCCESS and error == 7

    goals = dict(zip(ids, (1500, 1800, 2048, 2300, 2600), strict=True))
    group = dxl.GroupSyncWrite(port, HANDLER, ct.GOAL_POSITION.address, 4)
    for servo_id, goal in goals.items():
        assert group.addParam(servo_id, list(goal.to_bytes(4, "little")))
    assert await asyncio.to_thread(group.txPacket) == dxl.COMM_SUCCESS
    for _ in range(100):  # the SDK does not wait for the (reply-less) sync write to be served
        await asyncio.sleep(0.005)
        if sim.goal_log and sim.goal_log[-1].goal_ticks == tuple(goals.values()):
            break
    assert sim.goal_log[-1].goal_ticks == tuple(goals.values())

    await clock.advance(2.0)  # the servos slew to their goals in clock time
    reader = dxl.GroupSyncRead(port, HANDLER, ct.PRESENT_POSITION.address, 4)
    for servo_id in ids:
        assert reader.addParam(servo_id)
    assert await asyncio.to_thread(reader.txRxPacket) == dxl.COMM_SUCCESS
    present = {i: reader.getData(i, ct.PRESENT_POSITION.address, 4) for i in ids}
    assert present == goals

    value, result, _ = await asyncio.to_thread(HANDLER.read1ByteTxRx, port, 3, ct.PRESENT_TEMPERATURE.address)
    assert result == dxl.COMM_SUCCESS and 25 <= value < 30
