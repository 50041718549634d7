"""The servo bus: Dynamixel Protocol 2.0 servos over one serial port (pyserial-asyncio); it owns the port.

    bus = await open_servo_bus(config.servos, config.robot.joints, clock, port=None)
    await bus.start()                  # ping, models, mode, limits, profile, present, torque on
    await bus.write_goals(angles_rad)  # one sync write per controller tick, clamped to the joint limits
    await bus.poll_status()            # a few Hz: position, voltage, temperature (+ hardware errors on alert)
    await bus.close()                  # torque off every servo (bounded time), close the port

With `servos.backend = "sim"` and no `port`, `open_servo_bus` (factory.py) starts simulated X-series
servos on a pty (`bus.peer`) and connects this same bus to them, so the simulated path runs the real one.
Every request that expects a reply is retried on a timeout or a damaged reply (`servos.retries`), each
failure logged with the servo id and the reason; a servo that fails `max_consecutive_failures` requests
in a row, or shuts itself down on a hardware error, takes the robot offline: torque off for every servo,
`online = False`, `offline_event` set, `on_offline(reason)` called; the game goes on.

Half duplex: one request is on the wire at a time (`_lock`); the lock is held per request, never across
a whole poll, so a controller tick waits at most one reply timeout.
"""

from __future__ import annotations

import asyncio
import collections
import dataclasses
import logging
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import serial

from avantsatie.clock import Clock, ticks
from avantsatie.config import JointConfig, ServosConfig
from avantsatie.devices.servos import control_table as ct
from avantsatie.devices.servos.control_table import JointTicks, ServoModel
from avantsatie.devices.servos.dynamixel import (
    PING_REPLY_LEN,
    CorruptPacket,
    InstructionPacket,
    StatusPacket,
    StreamParser,
    decode_ping,
    describe_status_error,
    ping_packet,
    read_packet,
    reboot_packet,
    sync_read_packet,
    sync_write_packet,
    write_packet,
)
from avantsatie.devices.servos.serial_link import SerialLink, SimulatedPeer, close_port, connect
from avantsatie.errors import ConfigError, DeviceError, ProtocolError

logger = logging.getLogger(__name__)

DEVICE = "servo bus"
START_TOLERANCE_RAD = math.radians(
    2.0
)  # a servo found this far outside its joint limits is pulled in at start
TEMPERATURE_WARNING_MARGIN_C = 5  # warn this close to a servo's Temperature Limit
REBOOT_PINGS = 10  # after a REBOOT, ping this many times (50 ms apart) for the servo to come back
_REBOOT_PING_GAP_S = 0.05
_GRACE_TURNS = 4  # loop turns after a reply timeout: write request → peer reads → peer replies → we read
EMERGENCY_BUDGET_S = 1.0  # wall seconds a forced exit may spend turning torque off before it exits anyway


@dataclass(frozen=True, slots=True)
class ServoStatus:
    """The latest status read of one servo (`t_s` in clock seconds)."""

    servo_id: int
    joint: str
    t_s: float
    present_ticks: int
    present_rad: float
    voltage_v: float
    temperature_c: int
    hardware_error: int = 0

    @property
    def hardware_error_words(self) -> tuple[str, ...]:
        return ct.describe_hardware_error(self.hardware_error)


@dataclass(frozen=True, slots=True)
class ServoFaults:
    """Fault counters of one servo: each timeout and corrupt reply (retries included), requests that failed
    after every retry, status errors the servo answered, new hardware errors, and the current failure run."""

    timeouts: int = 0
    corrupt_replies: int = 0
    failures: int = 0
    status_errors: int = 0
    hardware_errors: int = 0
    consecutive_failures: int = 0

    @property
    def serious(self) -> int:
        """The faults a technician should hear of at the end of the day (a retried timeout is routine)."""
        return self.failures + self.hardware_errors


class _BlockRead(NamedTuple):
    """What a block read got: data by id, failure reasons by id, ids whose reply carried the alert bit."""

    data: dict[int, bytes]
    failed: dict[int, str]
    alerted: frozenset[int]


class _NoReply(Exception):
    """A request failed after every retry (internal: start-up turns it into a DeviceError)."""

    def __init__(self, servo_id: int, reason: str) -> None:
        super().__init__(f"servo {servo_id}: {reason}")
        self.servo_id = servo_id
        self.reason = reason


class _SerialLink(SerialLink):
    """The port's protocol: bytes in → stream parser → whole status packets, in arrival order."""

    def __init__(self, port: str) -> None:
        super().__init__(port)
        self._parser = StreamParser()
        self._inbox: collections.deque[StatusPacket | CorruptPacket] = collections.deque()
        self._arrived = asyncio.Event()
        self.longest_sent = 0  # bytes of the longest packet sent: what a half-sent one can still be missing

    def data_received(self, data: bytes) -> None:
        for item in self._parser.feed(data):
            if not isinstance(item, InstructionPacket):  # an adapter echoing our own packets: ignore those
                self._inbox.append(item)
        if self._inbox:
            self._arrived.set()

    def connection_lost(self, exc: Exception | None) -> None:
        super().connection_lost(exc)
        self._arrived.set()  # a reply awaited now never comes: the wait ends and says why

    def _check_alive(self) -> None:
        if not self.alive:
            raise DeviceError(
                DEVICE, f"serial port {self.port} is not usable ({self.lost_reason or 'closed'})"
            )

    def send(self, data: bytes) -> None:
        self._check_alive()
        assert self.transport is not None
        self.longest_sent = max(self.longest_sent, len(data))
        self.transport.write(data)

    def discard_pending(self) -> int:
        """Drop replies that arrived after their request gave up; how many."""
        count = len(self._inbox)
        self._inbox.clear()
        self._arrived.clear()
        return count

    async def receive(self, timeout_s: float) -> StatusPacket | CorruptPacket | None:
        """The next reply, or None if nothing arrives within `timeout_s` (wall time: it is the wire's)."""
        if not self._inbox:
            self._check_alive()
            self._arrived.clear()
            try:
                async with asyncio.timeout(timeout_s):
                    await self._arrived.wait()
            except TimeoutError:
                # A stalled event loop (not the bus) can run this timer before the port's reader: give the
                # loop a few turns to read what is already waiting before calling it a timeout.
                for _ in range(_GRACE_TURNS):
                    if self._inbox:
                        break
                    await asyncio.sleep(0)
            if not self._inbox:
                self._check_alive()
                return None
        return self._inbox.popleft()


def _usb_latency_timer_ms(port: str) -> int | None:
    """An FTDI adapter's latency timer (ms), if `port` is one; the default 16 ms delays every reply."""
    name = os.path.basename(os.path.realpath(port))
    try:
        return int(Path(f"/sys/bus/usb-serial/devices/{name}/latency_timer").read_text().strip())
    except (OSError, ValueError):
        return None


async def open_link(port: str, baud: int) -> _SerialLink:
    """Open the bus's serial port (warning when its USB adapter delays every reply).

    Raises:
        DeviceError: the port cannot be opened (named, with the baud rate).
    """
    link = await connect(_SerialLink(port), baud, DEVICE)
    latency_ms = await asyncio.get_running_loop().run_in_executor(None, _usb_latency_timer_ms, port)
    if latency_ms is not None and latency_ms > 1:
        logger.warning(
            "%s: USB latency timer is %d ms, so every reply waits that long; set it to 1 ms"
            " (/sys/bus/usb-serial/devices/*/latency_timer or a udev rule)",
            port,
            latency_ms,
        )
    return link


def servo_plan(
    servos: ServosConfig, joints: Sequence[JointConfig]
) -> tuple[tuple[JointTicks, ...], tuple[ServoModel, ...]]:
    """Each servo's angle mapping and model from config (`check` runs the same `ct.servo_problems`).

    Raises:
        ConfigError: one line per servo whose model is unsupported or whose limits do not fit its range.
    """
    problems = ct.servo_problems(servos, joints)
    if problems:
        raise ConfigError([f"{where}: {what}" for where, what in problems])
    mappings = tuple(
        JointTicks.from_config(s, j) for s, j in zip(servos.dynamixel_joints, joints, strict=True)
    )
    return mappings, tuple(ct.servo_model(s.model) for s in servos.dynamixel_joints)


def _blocking_torque_off(
    port: serial.Serial,
    ids: Sequence[int],
    *,
    padding: int,
    reply_timeout_s: float,
    deadline: float,
    confirm: bool,
) -> tuple[int, ...]:
    """Torque Enable = 0 to every id on a port no transport uses any more, blocking until `deadline`
    (time.monotonic); the ids not confirmed off (all of them when `confirm` is False)."""
    off = sync_write_packet(ct.TORQUE_ENABLE.address, 1, dict.fromkeys(ids, b"\x00"))
    check = sync_read_packet(ct.TORQUE_ENABLE.address, 1, ids)
    _wait_for_quiet(port, reply_timeout_s, deadline)  # half duplex: a reply still on the wire ends first
    unconfirmed = tuple(ids)
    for attempt in range(2):
        if time.monotonic() >= deadline:
            break
        port.write_timeout = max(1e-3, deadline - time.monotonic())
        port.write(bytes(padding if attempt == 0 else 0) + off + (check if confirm else b""))
        if not confirm:
            break
        reply_deadline = min(deadline, time.monotonic() + reply_timeout_s * (1 + len(ids)))
        torque = _read_torque(port, ids, reply_deadline)
        unconfirmed = tuple(i for i in ids if torque.get(i) != 0)
        if not unconfirmed:
            break
    return unconfirmed


def _wait_for_quiet(port: serial.Serial, quiet_s: float, deadline: float) -> None:
    """Read and drop input until none arrives for `quiet_s` (or the deadline passes)."""
    while (left := deadline - time.monotonic()) > 0:
        port.timeout = min(quiet_s, left)
        if not port.read(4096):
            return


def _read_torque(port: serial.Serial, ids: Sequence[int], deadline: float) -> dict[int, int]:
    """Torque Enable by id from the replies to a sync read, until each id answered or the deadline."""
    parser = StreamParser()
    torque: dict[int, int] = {}
    while len(torque) < len(ids) and (left := deadline - time.monotonic()) > 0:
        port.timeout = left
        data = port.read(max(1, port.in_waiting))
        for item in parser.feed(data):
            if isinstance(item, StatusPacket) and item.servo_id in ids and len(item.params) == 1:
                torque[item.servo_id] = item.params[0]
    return torque


class ServoBus:
    """The robot's servos on one serial port. Build it with `open_servo_bus`."""

    def __init__(
        self,
        servos: ServosConfig,
        joints: Sequence[JointConfig],
        clock: Clock,
        port: str,
        link: _SerialLink,
        *,
        peer: SimulatedPeer | None = None,
        on_offline: Callable[[str], None] | None = None,
    ) -> None:
        self.joints, self.models = servo_plan(servos, joints)
        self.port = port
        self.baud = servos.baud
        self.servo_ids = tuple(s.id for s in servos.dynamixel_joints)
        self.peer = peer  # what sits at the other end, when the bus owns it (the factory's simulated servos)
        self.online = False
        self.offline_reason: str | None = None
        self.offline_event = asyncio.Event()
        self.torque_off_unconfirmed: tuple[int, ...] = ()
        self.goal_rad: tuple[float, ...] = ()
        self._config = servos
        self._clock = clock
        self._link = link
        self._on_offline = on_offline
        self._lock = asyncio.Lock()
        self._started = False
        self._closed = False
        self._stopped_now = False  # torque_off_now() took the port from the transport
        self._status: dict[int, ServoStatus] = {}
        self._faults = {i: ServoFaults() for i in self.servo_ids}
        # factory defaults until start-up reads the servos' own values
        self._shutdown_mask = {i: m.shutdown for i, m in zip(self.servo_ids, self.models, strict=True)}
        self._temperature_limit_c = {
            i: m.temperature_limit_c for i, m in zip(self.servo_ids, self.models, strict=True)
        }
        self._warm: set[int] = set()
        self._joint_of = {i: j for i, j in zip(self.servo_ids, self.joints, strict=True)}
        n = len(self.servo_ids)
        self._close_budget_s = (2 + n * (1 + servos.retries)) * servos.timeout_s + 0.25

    # --- public state ----------------------------------------------------------------------------

    @property
    def status(self) -> tuple[ServoStatus, ...]:
        """Latest status of every servo read so far, in joint order."""
        return tuple(self._status[i] for i in self.servo_ids if i in self._status)

    @property
    def present_rad(self) -> tuple[float, ...]:
        """Latest present positions (joint radians, joint order): where the controller starts its filter."""
        if len(self._status) != len(self.servo_ids):
            raise RuntimeError("present positions are not known yet (call start() first)")
        return tuple(self._status[i].present_rad for i in self.servo_ids)

    @property
    def faults(self) -> dict[int, ServoFaults]:
        """Fault counters per servo id (a snapshot)."""
        return dict(self._faults)

    def _name(self, servo_id: int) -> str:
        joint = self._joint_of.get(servo_id)
        return f"servo {servo_id} ({joint.joint})" if joint is not None else f"servo {servo_id}"

    def _count(self, servo_id: int, **increments: int) -> None:
        current = self._faults.get(servo_id)
        if current is not None:
            changes = {key: getattr(current, key) + value for key, value in increments.items()}
            self._faults[servo_id] = dataclasses.replace(current, **changes)

    # --- requests --------------------------------------------------------------------------------

    async def _exchange(
        self, packet: bytes, reply_ids: Sequence[int], params_len: int
    ) -> tuple[dict[int, StatusPacket], dict[int, str]]:
        """Send one instruction, collect one reply per id; the failures come back as reasons by id.

        A status packet carries no instruction: what tells a reply to this request from a late one to the
        request before (a retry after a timeout that was only slow) is its length. A reply without an
        error whose parameters are not `params_len` bytes is such a late reply: dropped, and the wait goes on.
        """
        got: dict[int, StatusPacket] = {}
        failed: dict[int, str] = {}
        async with self._lock:
            stale = self._link.discard_pending()
            if stale:
                logger.debug("%s: dropped %d late reply packet(s)", self.port, stale)
            self._link.send(packet)
            waiting = set(reply_ids)
            while waiting:
                item = await self._link.receive(self._config.timeout_s)
                if item is None:
                    break
                if item.servo_id not in waiting:
                    logger.debug("%s: reply from servo %d that was not asked", self.port, item.servo_id)
                    continue
                if (
                    not isinstance(item, CorruptPacket)
                    and not item.error_number
                    and len(item.params) != params_len
                ):
                    logger.debug("%s: late reply from servo %d dropped", self.port, item.servo_id)
                    continue
                waiting.discard(item.servo_id)
                if isinstance(item, CorruptPacket):
                    failed[item.servo_id] = f"corrupt reply ({item.reason})"
                    self._count(item.servo_id, corrupt_replies=1)
                else:
                    got[item.servo_id] = item
        for servo_id in waiting:
            failed[servo_id] = f"timeout (no reply within {self._config.timeout_s * 1000:.0f} ms)"
            self._count(servo_id, timeouts=1)
        return got, failed

    async def _send_only(self, packet: bytes) -> None:
        async with self._lock:
            self._link.send(packet)

    def _note_reply(self, status: StatusPacket, what: str) -> None:
        if status.error_number:
            self._count(status.servo_id, status_errors=1)
            logger.warning(
                "%s refused %s: %s", self._name(status.servo_id), what, describe_status_error(status.error)
            )

    async def _request(self, servo_id: int, packet: bytes, what: str, params_len: int = 0) -> StatusPacket:
        """One instruction to one servo, retried on a timeout or a corrupt reply; its reply carries
        `params_len` bytes of parameters (0: an acknowledgement).

        Raises:
            _NoReply: after the last attempt, with the last reason.
        """
        attempts = 1 + self._config.retries
        reason = "no attempt"
        for attempt in range(1, attempts + 1):
            got, failed = await self._exchange(packet, (servo_id,), params_len)
            if servo_id in got:
                self._note_reply(got[servo_id], what)
                return got[servo_id]
            reason = failed[servo_id]
            if attempt < attempts:
                logger.info(
                    "%s: %s on %s; retry %d of %d", self._name(servo_id), reason, what, attempt, attempts - 1
                )
        raise _NoReply(servo_id, f"{reason} on {what}, {attempts} attempt(s)")

    async def _read_block(self, address: int, length: int, ids: Sequence[int], what: str) -> _BlockRead:
        """Sync read of one block from several servos; a servo missing from it is read alone, with retries."""
        got, failed = await self._exchange(sync_read_packet(address, length, ids), ids, length)
        data: dict[int, bytes] = {}
        alerted: set[int] = set()
        replies: dict[int, StatusPacket] = {}
        for servo_id, status in got.items():
            self._note_reply(status, what)
            replies[servo_id] = status
        for servo_id, reason in sorted(failed.items()):
            logger.info("%s: %s in the sync read of %s; reading it alone", self._name(servo_id), reason, what)
            try:
                replies[servo_id] = await self._request(
                    servo_id, read_packet(servo_id, address, length), what, length
                )
            except _NoReply as err:
                failed[servo_id] = err.reason
                continue
            del failed[servo_id]
        for servo_id, status in replies.items():
            if status.error_number:
                failed[servo_id] = f"{what} refused: {describe_status_error(status.error)}"
            elif len(status.params) != length:
                failed[servo_id] = f"{what} returned {len(status.params)} bytes (expected {length})"
            else:
                data[servo_id] = status.params
                if status.alert:
                    alerted.add(servo_id)
        return _BlockRead(data, failed, frozenset(alerted))

    async def _read_register(self, servo_id: int, register: ct.Register) -> int:
        status = await self._request(
            servo_id, read_packet(servo_id, register.address, register.size), register.name, register.size
        )
        if status.error_number or len(status.params) != register.size:
            raise DeviceError(
                DEVICE,
                f"{self._name(servo_id)} on {self.port}: reading {register.name} failed:"
                f" {describe_status_error(status.error) if status.error_number else 'wrong length'}",
            )
        return register.decode(status.params)

    async def _write_register(self, servo_id: int, register: ct.Register, value: int) -> None:
        packet = write_packet(servo_id, register.address, register.encode(value))
        status = await self._request(servo_id, packet, f"write {register.name} = {value}")
        if status.error_number:
            raise DeviceError(
                DEVICE,
                f"{self._name(servo_id)} on {self.port} refused {register.name} = {value}:"
                f" {describe_status_error(status.error)}",
            )

    async def _ensure_register(self, servo_id: int, register: ct.Register, value: int) -> None:
        """Write a register only if it differs (EEPROM wears out)."""
        current = await self._read_register(servo_id, register)
        if current != value:
            logger.info("%s: %s %d → %d", self._name(servo_id), register.name, current, value)
            await self._write_register(servo_id, register, value)

    def _sync_write(self, register: ct.Register, values: dict[int, int]) -> bytes:
        return sync_write_packet(
            register.address, register.size, {i: register.encode(v) for i, v in values.items()}
        )

    # --- start-up --------------------------------------------------------------------------------

    async def start(self) -> None:
        """Ping every id, check models, set mode, limits and profile, read present positions, torque on.

        Raises:
            DeviceError: naming missing ids (with port and baud), a wrong model, a refused setting, or a servo
                outside its limits; no servo has torque on then, so nothing moves.
        """
        if self._started:
            raise RuntimeError("the servo bus is already started")
        self._started = True
        try:
            await self._start()
        except _NoReply as err:
            await self._torque_off_quietly()
            raise DeviceError(
                DEVICE, f"{self._name(err.servo_id)} on {self.port} at {self.baud} baud: {err.reason}"
            ) from None
        except DeviceError:
            await self._torque_off_quietly()
            raise
        self.online = True
        logger.info(
            "servo bus on %s at %d baud: servos %s online, torque on", self.port, self.baud, self.servo_ids
        )

    async def _start(self) -> None:
        pings: dict[int, StatusPacket] = {}
        missing: dict[int, str] = {}
        for servo_id in self.servo_ids:
            try:
                pings[servo_id] = await self._request(servo_id, ping_packet(servo_id), "ping", PING_REPLY_LEN)
            except _NoReply as err:
                missing[servo_id] = err.reason
        if missing:
            ids = ", ".join(str(i) for i in sorted(missing))
            raise DeviceError(
                DEVICE,
                f"no reply from servo id(s) {ids} on {self.port} at {self.baud} baud"
                f" (configured ids {list(self.servo_ids)}; {next(iter(missing.values()))});"
                " check the servos' power and cable, their ids and baud rate",
            )
        for servo_id, model in zip(self.servo_ids, self.models, strict=True):
            number, firmware = decode_ping(pings[servo_id])
            if number != model.number:
                raise DeviceError(
                    DEVICE,
                    f"{self._name(servo_id)} on {self.port} is a {ct.model_name(number)}"
                    f" (model number {number}), but servos.joints says {model.name}"
                    f" (model number {model.number})",
                )
            logger.debug("%s: %s, firmware %d", self._name(servo_id), model.name, firmware)
        for servo_id in self.servo_ids:
            if pings[servo_id].alert:
                await self._reboot_latched(servo_id)
        await self._send_only(self._sync_write(ct.TORQUE_ENABLE, dict.fromkeys(self.servo_ids, 0)))
        velocity = ct.profile_velocity_units(self._config.profile_velocity_deg_s)
        acceleration = ct.profile_acceleration_units(self._config.profile_acceleration_deg_s2)
        for servo_id, joint in zip(self.servo_ids, self.joints, strict=True):
            await self._ensure_register(servo_id, ct.OPERATING_MODE, ct.OPERATING_MODE_POSITION)
            await self._ensure_register(servo_id, ct.MAX_POSITION_LIMIT, joint.max_ticks)
            await self._ensure_register(servo_id, ct.MIN_POSITION_LIMIT, joint.min_ticks)
            self._shutdown_mask[servo_id] = await self._read_register(servo_id, ct.SHUTDOWN)
            self._temperature_limit_c[servo_id] = await self._read_register(servo_id, ct.TEMPERATURE_LIMIT)
            await self._write_register(servo_id, ct.PROFILE_ACCELERATION, acceleration)
            await self._write_register(servo_id, ct.PROFILE_VELOCITY, velocity)
        blocks, failed, _ = await self._read_block(
            ct.STATUS_BLOCK_ADDRESS, ct.STATUS_BLOCK_LENGTH, self.servo_ids, "status"
        )
        if failed:
            servo_id, reason = next(iter(sorted(failed.items())))
            raise _NoReply(servo_id, reason)
        now = self._clock.now()
        goals: dict[int, int] = {}
        for servo_id, joint in zip(self.servo_ids, self.joints, strict=True):
            status = self._decode_status(servo_id, blocks[servo_id], now)
            self._status[servo_id] = status
            tolerance_ticks = math.ceil(START_TOLERANCE_RAD * joint.ticks_per_rev / math.tau)
            if not joint.in_limits(status.present_ticks, tolerance_ticks):
                raise DeviceError(
                    DEVICE,
                    f"{self._name(servo_id)} is at {math.degrees(status.present_rad):.1f}°, outside its"
                    f" limits {math.degrees(joint.min_rad):.1f}°…{math.degrees(joint.max_rad):.1f}°"
                    f" (expected within them, ±{math.degrees(START_TOLERANCE_RAD):.0f}°): move the joint"
                    " into range by hand, or check offset_deg and direction in servos.joints",
                )
            goals[servo_id] = min(joint.max_ticks, max(joint.min_ticks, status.present_ticks))
        await self._send_only(self._sync_write(ct.GOAL_POSITION, goals))
        self.goal_rad = tuple(j.to_rad(goals[i]) for i, j in zip(self.servo_ids, self.joints, strict=True))
        await self._send_only(self._sync_write(ct.TORQUE_ENABLE, dict.fromkeys(self.servo_ids, 1)))
        torque, failed, _ = await self._read_block(
            ct.TORQUE_ENABLE.address, 1, self.servo_ids, "Torque Enable"
        )
        off = sorted(set(failed) | {i for i, data in torque.items() if data != b"\x01"})
        if off:
            raise DeviceError(
                DEVICE, f"servo id(s) {off} on {self.port} did not turn torque on ({failed or 'read back 0'})"
            )

    async def _reboot_latched(self, servo_id: int) -> None:
        """A hardware error latched before we started: say which, REBOOT the servo, and check it cleared."""
        bits = await self._read_register(servo_id, ct.HARDWARE_ERROR_STATUS)
        words = ", ".join(ct.describe_hardware_error(bits)) or "none"
        logger.warning(
            "%s: hardware error latched at start-up (%s); rebooting it", self._name(servo_id), words
        )
        await self._request(servo_id, reboot_packet(servo_id), "reboot")
        status: StatusPacket | None = None
        for _ in range(REBOOT_PINGS):
            try:
                status = await self._request(
                    servo_id, ping_packet(servo_id), "ping after reboot", PING_REPLY_LEN
                )
                break
            except _NoReply:
                await asyncio.sleep(_REBOOT_PING_GAP_S)
        if status is None:
            raise _NoReply(servo_id, "no reply after reboot")
        if status.alert:
            bits = await self._read_register(servo_id, ct.HARDWARE_ERROR_STATUS)
            raise DeviceError(
                DEVICE,
                f"{self._name(servo_id)} on {self.port}: hardware error persists after reboot:"
                f" {', '.join(ct.describe_hardware_error(bits))} (let it cool, check its load and supply)",
            )

    # --- running ---------------------------------------------------------------------------------

    async def ping(self, servo_id: int) -> tuple[int, int]:
        """(model number, firmware version) of one servo, retried like every request.

        Raises:
            DeviceError: no reply after the retries, naming the servo, the port and the reason.
        """
        try:
            status = await self._request(servo_id, ping_packet(servo_id), "ping", PING_REPLY_LEN)
        except _NoReply as err:
            raise DeviceError(DEVICE, f"{self._name(servo_id)} on {self.port}: {err.reason}") from None
        return decode_ping(status)

    async def check(self) -> dict[int, str]:
        """Between sessions: ping every servo; the ids that did not answer, each with why."""
        if not self.online:
            return dict.fromkeys(self.servo_ids, self.offline_reason or "the bus is offline")
        missing: dict[int, str] = {}
        for servo_id in self.servo_ids:
            try:
                await self.ping(servo_id)
            except DeviceError as err:
                missing[servo_id] = str(err)
        return missing

    async def write_goals(self, angles_rad: Sequence[float]) -> tuple[float, ...]:
        """One sync write of every goal position, clamped to the joint limits; returns the angles commanded.

        Never raises on a bus fault (a lost port takes the robot offline); does nothing while offline.

        Raises:
            ValueError: wrong number of angles, or a NaN/infinite angle (a bug upstream, not a bus fault).
        """
        if len(angles_rad) != len(self.joints):
            raise ValueError(f"{len(angles_rad)} goal angles (expected {len(self.joints)}, one per joint)")
        goals = {j.servo_id: j.to_ticks(a) for j, a in zip(self.joints, angles_rad, strict=True)}
        commanded = tuple(j.to_rad(goals[j.servo_id]) for j in self.joints)
        if not self.online:
            return commanded
        try:
            await self._send_only(self._sync_write(ct.GOAL_POSITION, goals))
        except DeviceError as err:
            await self._go_offline(err.reason)
            return commanded
        self.goal_rad = commanded
        return commanded

    async def poll_status(self) -> None:
        """The slow status read: present position, input voltage, temperature; hardware errors on alert."""
        if not self.online:
            return
        try:
            blocks, failed, alerted = await self._read_block(
                ct.STATUS_BLOCK_ADDRESS, ct.STATUS_BLOCK_LENGTH, self.servo_ids, "status"
            )
            now = self._clock.now()
            for servo_id, block in blocks.items():
                faults = self._faults[servo_id]
                if faults.consecutive_failures:  # the run of failures ends (most polls: there is none)
                    self._faults[servo_id] = dataclasses.replace(faults, consecutive_failures=0)
                previous = self._status.get(servo_id)
                hardware_error = previous.hardware_error if previous and servo_id in alerted else 0
                status = self._decode_status(servo_id, block, now, hardware_error)
                self._status[servo_id] = status
                self._check_temperature(servo_id, status.temperature_c)
                if servo_id not in alerted and previous is not None and previous.hardware_error:
                    logger.info("%s: hardware error cleared", self._name(servo_id))
            for servo_id, reason in sorted(failed.items()):
                await self._failure(servo_id, reason)
            if alerted and self.online:
                await self._read_hardware_errors(sorted(alerted))
        except DeviceError as err:
            await self._go_offline(err.reason)

    async def run_status_polls(self) -> None:
        """`poll_status` at `servos.status_rate_hz` (clock time) until the bus goes offline; run as a task."""
        async for _tick in ticks(self._clock, 1.0 / self._config.status_rate_hz):
            if not self.online:
                return
            await self.poll_status()

    def _decode_status(self, servo_id: int, block: bytes, now: float, hardware_error: int = 0) -> ServoStatus:
        address = ct.STATUS_BLOCK_ADDRESS
        present = ct.PRESENT_POSITION.decode_from(block, address)
        return ServoStatus(
            servo_id=servo_id,
            joint=self._joint_of[servo_id].joint,
            t_s=now,
            present_ticks=present,
            present_rad=self._joint_of[servo_id].to_rad(present),
            voltage_v=round(ct.PRESENT_INPUT_VOLTAGE.decode_from(block, address) * ct.VOLTAGE_UNIT_V, 1),
            temperature_c=ct.PRESENT_TEMPERATURE.decode_from(block, address),
            hardware_error=hardware_error,
        )

    def _check_temperature(self, servo_id: int, temperature_c: int) -> None:
        warn_at = self._temperature_limit_c[servo_id] - TEMPERATURE_WARNING_MARGIN_C
        if temperature_c >= warn_at and servo_id not in self._warm:
            self._warm.add(servo_id)
            logger.warning(
                "%s: %d °C, close to its limit of %d °C",
                self._name(servo_id),
                temperature_c,
                self._temperature_limit_c[servo_id],
            )
        elif temperature_c < warn_at - 3:
            self._warm.discard(servo_id)

    async def _read_hardware_errors(self, ids: Sequence[int]) -> None:
        """Hardware Error Status of the servos whose replies carried the alert bit; shutdown → offline."""
        blocks, failed, _ = await self._read_block(
            ct.HARDWARE_ERROR_STATUS.address, 1, ids, "Hardware Error Status"
        )
        for servo_id, reason in sorted(failed.items()):
            await self._failure(servo_id, reason)
        shut_down = []
        for servo_id, data in blocks.items():
            bits = data[0]
            previous = self._status.get(servo_id)
            if previous is not None:
                if bits != previous.hardware_error and bits:
                    self._count(servo_id, hardware_errors=1)
                    logger.error(
                        "%s: hardware error: %s",
                        self._name(servo_id),
                        ", ".join(ct.describe_hardware_error(bits)),
                    )
                self._status[servo_id] = dataclasses.replace(previous, hardware_error=bits)
            if bits & self._shutdown_mask[servo_id]:
                shut_down.append(servo_id)
        if shut_down:
            names = "; ".join(
                f"{self._name(i)} shut down: {', '.join(self._status[i].hardware_error_words)}"
                for i in shut_down
            )
            await self._go_offline(names)

    async def _failure(self, servo_id: int, reason: str) -> None:
        self._count(servo_id, failures=1, consecutive_failures=1)
        run = self._faults[servo_id].consecutive_failures
        limit = self._config.max_consecutive_failures
        logger.warning(
            "%s: %s (%d failure(s) in a row, offline at %d)", self._name(servo_id), reason, run, limit
        )
        if run >= limit:
            await self._go_offline(f"{self._name(servo_id)} failed {run} requests in a row, last: {reason}")

    async def take_offline(self, reason: str) -> None:
        """A fault outside the bus (the posture solver keeps failing) stops the robot as a bus fault does."""
        await self._go_offline(reason)

    async def _go_offline(self, reason: str) -> None:
        """Torque off for the whole robot; the game goes on with the robot shown offline."""
        if not self.online:
            return
        self.online = False
        self.offline_reason = reason
        logger.error("robot offline: %s; turning torque off for every servo", reason)
        await self._torque_off_quietly()
        self.offline_event.set()
        if self._on_offline is not None:
            try:
                self._on_offline(reason)
            except Exception:
                logger.exception("on_offline callback failed")

    # --- torque off and close --------------------------------------------------------------------

    async def _torque_off_all(self) -> tuple[int, ...]:
        """One sync write of Torque Enable = 0, read back; unconfirmed servos get their own write.

        Returns the ids whose torque off could not be confirmed.
        """
        ids = self.servo_ids
        await self._send_only(self._sync_write(ct.TORQUE_ENABLE, dict.fromkeys(ids, 0)))
        torque, failed, _ = await self._read_block(ct.TORQUE_ENABLE.address, 1, ids, "Torque Enable")
        unconfirmed = []
        for servo_id in ids:
            if torque.get(servo_id) == b"\x00":
                continue
            try:
                packet = write_packet(servo_id, ct.TORQUE_ENABLE.address, b"\x00")
                status = await self._request(servo_id, packet, "torque off")
                if status.error_number == 0:
                    continue
            except _NoReply:
                pass
            unconfirmed.append(servo_id)
            logger.error(
                "%s: torque off not confirmed (%s); switch the servo power off",
                self._name(servo_id),
                failed.get(servo_id, "still on"),
            )
        return tuple(unconfirmed)

    async def _torque_off_quietly(self) -> None:
        """Torque off within the close budget; logs instead of raising (every exit path calls it)."""
        try:
            async with asyncio.timeout(self._close_budget_s):
                self.torque_off_unconfirmed = await self._torque_off_all()
        except TimeoutError:
            self.torque_off_unconfirmed = self.servo_ids
            logger.error("%s: torque off did not finish within %.2f s", self.port, self._close_budget_s)
        except (DeviceError, ProtocolError) as err:
            self.torque_off_unconfirmed = self.servo_ids
            logger.error("%s: torque off failed: %s", self.port, err)

    def torque_off_now(self) -> tuple[int, ...]:
        """Last resort for a forced exit, synchronous and bounded (EMERGENCY_BUDGET_S): returns the ids whose
        torque off was not confirmed.

        The transport is stopped first (it reads and writes nothing more; its unsent bytes are dropped), so
        nothing it still had to send can land inside our packet. Zero bytes, as many as the longest packet
        sent, then complete whatever packet the transport had half-sent (its CRC fails, the servos drop it).
        Then one complete sync write of Torque Enable = 0 is written blocking, and read back, with one
        retry. Servos that live in this process (the simulated twin) cannot answer a blocked loop: for them
        it is written, not read back.
        """
        transport = self._link.transport
        if self._stopped_now or transport is None or transport.is_closing():
            # The port is gone only after close() tried its torque off: what that could not confirm.
            return self.torque_off_unconfirmed
        self._stopped_now = True
        self.online = False
        transport.pause_reading()
        transport.flush()  # type: ignore[attr-defined]  # pyserial-asyncio: drop unsent bytes, stop writing
        port = transport.serial  # type: ignore[attr-defined]
        deadline = time.monotonic() + EMERGENCY_BUDGET_S
        try:
            unconfirmed = _blocking_torque_off(
                port,
                self.servo_ids,
                padding=self._link.longest_sent,
                reply_timeout_s=self._config.timeout_s,
                deadline=deadline,
                confirm=self.peer is None,
            )
        except (OSError, serial.SerialException) as err:
            logger.error("%s: emergency torque off failed: %s", self.port, err)
            unconfirmed = self.servo_ids
        self.torque_off_unconfirmed = unconfirmed
        return unconfirmed

    async def close(self) -> None:
        """Torque off every servo (best effort, bounded time), then close the port; idempotent."""
        if self._closed:
            return
        self._closed = True
        self.online = False
        try:
            if self._link.alive and not self._stopped_now:
                await self._torque_off_quietly()
        finally:
            await close_port(self._link, self.peer, DEVICE, self.port)

    async def __aenter__(self) -> ServoBus:
        return self

    async def __aexit__(self, *exc_info: object) -> None:
        await self.close()
