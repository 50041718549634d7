"""Simulated X-series servos on a pty pair: the real servo bus (or the ROBOTIS SDK) talks to them over serial.

A physically plausible twin, not a mock. Each servo keeps a control-table image with the e-manual's
semantics (EEPROM locked while torque is on, read-only registers, range and limit errors, Status Return
Level), follows its goal through a velocity- and acceleration-limited profile so the present position
lags the goal, heats up with load (first-order thermal model), sags its input voltage under load, and
applies the X-series protections: overheating, overload and input-voltage errors set Hardware Error
Status and the alert bit; errors in the Shutdown mask torque the servo off until a REBOOT. Faults on
demand: no reply (as if unplugged), a damaged CRC on replies, a latched hardware error, extra load.

It runs in the event loop as a reader on the pty master; time is the injected Clock, integrated lazily
whenever a packet arrives, so a sped-up world slews sped-up servos and a ManualClock freezes them.

What the twin does not model: gravity and back-driving (a limp joint stays where it is), Return Delay
Time and baud rate (a pty has no line timing), and the instructions the bus never sends (reg write,
action, factory reset, clear, bulk read/write), which it answers with an Instruction Error.
"""

from __future__ import annotations

import asyncio
import collections
import enum
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

from avantsatie.clock import Clock
from avantsatie.config import JointConfig, ServosConfig
from avantsatie.devices.servos import control_table as ct
from avantsatie.devices.servos.control_table import HardwareError, JointTicks, ServoModel
from avantsatie.devices.servos.dynamixel import (
    BROADCAST_ID,
    CorruptPacket,
    Instruction,
    InstructionPacket,
    Packet,
    StatusError,
    StreamParser,
    decode_sync_params,
    status_packet,
)
from avantsatie.devices.servos.pty_peer import PtyPeer

logger = logging.getLogger(__name__)

AMBIENT_C = 25.0
THERMAL_TIME_CONSTANT_S = 300.0  # motor + case, minutes to warm up
FULL_LOAD_RISE_C = 60.0  # steady-state rise above ambient at stall load
HOLDING_LOAD = 0.08  # fraction of stall torque to hold the arm's weight with torque on
MOTION_LOAD = 0.25  # extra fraction at full speed (friction, back-EMF losses)
ACCELERATION_LOAD = 0.2  # extra fraction at the motor's maximum acceleration
OVERLOAD_TIME_S = 1.0  # stall load sustained this long latches an overload error
VOLTAGE_SAG_V = 0.6  # input voltage drop at stall load (supply cable and connector resistance)
MOTOR_ACCELERATION_DEG_S2 = 20000.0  # Profile Acceleration 0 means "unlimited": the motor's own limit
STEP_S = 0.002  # integration step while moving
_TICKS_PER_DEG = ct.TICKS_PER_REV / 360.0
_TORQUE_ENABLE_ADDRESS = ct.TORQUE_ENABLE.address  # one byte, so `memory[address] == 1` is its value
_ID_ADDRESS = ct.ID.address  # one unsigned byte likewise
_CLEAR_INPUT_VOLTAGE = ~int(HardwareError.INPUT_VOLTAGE)  # a plain int: IntFlag arithmetic is slow per step
_MOTOR_ACCELERATION_TICKS_S2 = MOTOR_ACCELERATION_DEG_S2 * _TICKS_PER_DEG


# What `SimServo._publish` writes, one group per element of its state: the present position and velocity
# also fill their trajectory registers (the twin's profile has no separate trajectory).
_STATUS_REGISTERS: tuple[tuple[ct.Register, ...], ...] = (
    (ct.PRESENT_POSITION, ct.POSITION_TRAJECTORY),
    (ct.PRESENT_VELOCITY, ct.VELOCITY_TRAJECTORY),
    (ct.PRESENT_LOAD,),
    (ct.MOVING,),
    (ct.PRESENT_INPUT_VOLTAGE,),
    (ct.PRESENT_TEMPERATURE,),
    (ct.HARDWARE_ERROR_STATUS,),
)


def _covered(address: int, end: int) -> tuple[ct.Register, ...]:
    """The registers that start within [address, end), in address order (cached: every goal write asks)."""
    key = (address, end)
    registers = _COVERED.get(key)
    if registers is None:
        registers = _COVERED[key] = tuple(r for r in ct.REGISTERS if address <= r.address < end)
    return registers


_COVERED: dict[tuple[int, int], tuple[ct.Register, ...]] = {}


@dataclass(frozen=True, slots=True)
class _Settings:
    """The registers the physics and a goal write read, decoded once until a write changes one of them.

    Not the goal, which every controller tick writes: the servo keeps it apart (`SimServo._goal_ticks`),
    so that a goal write does not make the next step decode the limits and the profile again.
    """

    max_speed_ticks_s: float
    max_acceleration_ticks_s2: float
    temperature_limit_c: int
    min_voltage_units: int
    max_voltage_units: int
    min_position_ticks: int
    max_position_ticks: int
    step_s: float
    decay_per_step: float  # thermal decay over one whole integration step


class Fault(enum.StrEnum):
    """Communication faults to inject."""

    NO_REPLY = "no_reply"  # the servo hears nothing and says nothing (unplugged)
    BAD_CRC = "bad_crc"  # the servo executes the instruction but its reply's CRC is damaged


@dataclass(frozen=True, slots=True)
class GoalFrame:
    """What the servos held after an instruction that changed a goal or a torque (config order)."""

    t_s: float
    goal_ticks: tuple[int, ...]
    goal_rad: tuple[float, ...]
    torque_on: tuple[bool, ...]


@dataclass(frozen=True, slots=True)
class RejectedWrite:
    """A write a servo refused, with the error it answered (or would have, for a sync write)."""

    t_s: float
    servo_id: int
    address: int
    data: bytes
    error: StatusError


class SimServo:
    """One simulated X-series servo: its control table and its physics."""

    def __init__(
        self,
        servo_id: int,
        model: ServoModel,
        speed_deg_s: float,
        start_ticks: int = ct.POSITION_CENTRE_TICKS,
        joint: JointTicks | None = None,
        now_s: float = 0.0,
        step_s: float = STEP_S,
    ) -> None:
        self.model = model
        self.step_s = step_s  # integration step while moving (simulated studies may take a coarser one)
        self.joint = joint
        self.speed_deg_s = speed_deg_s
        self.memory = bytearray(ct.CONTROL_TABLE_SIZE)
        self._decoded: _Settings | None = None  # `_settings()`, until a write or a reboot changes the table
        self._goal_ticks = 0  # Goal Position, as `_set` last wrote it (the control table starts zeroed)
        self._published: tuple[int, ...] = ()  # what `_publish` last wrote; () once another write lands
        self._factory_defaults(servo_id)
        self._position = float(start_ticks)
        self._velocity = 0.0  # ticks/s
        self._set(ct.GOAL_POSITION, start_ticks)
        self.temperature_c = AMBIENT_C
        self.supply_v = model.supply_v
        self.external_load = 0.0  # extra load as a fraction of stall torque (someone pushing the arm)
        self.load = 0.0
        self._overload_s = 0.0
        self._latched = 0  # hardware error bits held until reboot
        self._live = 0  # hardware error bits present while their condition lasts (input voltage)
        self._t_s = now_s
        self._faults: dict[Fault, int | None] = {}
        self.changes = 0  # bumped whenever goal or torque changes, for the goal log
        self._publish()

    # --- control table ---------------------------------------------------------------------------

    def _factory_defaults(self, servo_id: int) -> None:
        model = self.model
        for register, value in (
            (ct.MODEL_NUMBER, model.number),
            (ct.FIRMWARE_VERSION, model.firmware_version),
            (ct.ID, servo_id),
            (ct.BAUD_RATE, 3),
            (ct.RETURN_DELAY_TIME, 250),
            (ct.OPERATING_MODE, ct.OPERATING_MODE_POSITION),
            (ct.TEMPERATURE_LIMIT, model.temperature_limit_c),
            (ct.MAX_VOLTAGE_LIMIT, model.max_voltage_limit),
            (ct.MIN_VOLTAGE_LIMIT, model.min_voltage_limit),
            (ct.VELOCITY_LIMIT, 265),
            (ct.MAX_POSITION_LIMIT, ct.POSITION_MAX_TICKS),
            (ct.MIN_POSITION_LIMIT, ct.POSITION_MIN_TICKS),
            (ct.SHUTDOWN, model.shutdown),
            (ct.STATUS_RETURN_LEVEL, 2),
        ):
            self._set(register, value)

    def value(self, register: ct.Register) -> int:
        """The register's current value in the control table."""
        address = register.address
        data = self.memory[address : address + register.size]
        return int.from_bytes(data, "little", signed=register.signed)

    def _set(self, register: ct.Register, value: int) -> None:
        address = register.address
        self.memory[address : address + register.size] = register.encode(value)
        if register is ct.GOAL_POSITION:
            self._goal_ticks = int(value)
        elif register.writable:
            self._decoded = None

    @property
    def servo_id(self) -> int:
        return self.memory[_ID_ADDRESS]

    @property
    def torque_on(self) -> bool:
        return self.memory[_TORQUE_ENABLE_ADDRESS] == 1

    @property
    def goal_ticks(self) -> int:
        return self.value(ct.GOAL_POSITION)

    @property
    def present_ticks(self) -> int:
        return round(self._position)

    @property
    def hardware_error(self) -> int:
        return self._latched | self._live

    @property
    def voltage_v(self) -> float:
        return self.supply_v - VOLTAGE_SAG_V * abs(self.load)

    def read(self, address: int, length: int) -> tuple[StatusError, bytes]:
        if address < 0 or length < 1 or address + length > ct.CONTROL_TABLE_SIZE:
            return StatusError.ACCESS, b""
        return StatusError.NONE, bytes(self.memory[address : address + length])

    def write(self, address: int, data: bytes) -> StatusError:
        """Apply a write as an X-series servo would: all of it, or nothing and an error number."""
        end = address + len(data)
        covered = _covered(address, end)
        if not covered or covered[0].address != address:
            return StatusError.ACCESS
        position = address
        for register in covered:
            if register.address != position:
                return StatusError.ACCESS  # a gap: undefined address
            position = register.end
        if position != end:
            return StatusError.DATA_LENGTH
        values = []
        for register in covered:
            if not register.writable:
                return StatusError.ACCESS
            if register.eeprom and self.torque_on:
                return StatusError.ACCESS  # EEPROM locked while torque is on
            value = register.decode(data[register.address - address : register.end - address])
            if register.valid is not None and not register.valid[0] <= value <= register.valid[1]:
                return StatusError.DATA_RANGE
            values.append((register, value))
        for register, value in values:
            if register is ct.GOAL_POSITION:
                settings = self._settings()
                if not settings.min_position_ticks <= value <= settings.max_position_ticks:
                    return StatusError.DATA_LIMIT
            if register is ct.TORQUE_ENABLE and value == 1 and self._latched & self.value(ct.SHUTDOWN):
                return StatusError.RESULT_FAIL  # after a shutdown only REBOOT re-enables torque
        for register, value in values:
            if register in (ct.GOAL_POSITION, ct.TORQUE_ENABLE) and self.value(register) != value:
                self.changes += 1
            if register is ct.TORQUE_ENABLE:
                self._velocity = 0.0
            self._set(register, value)
        return StatusError.NONE

    def reboot(self) -> None:
        """RAM back to defaults, latched errors cleared (they come back if their cause persists)."""
        for register in ct.REGISTERS:
            if not register.eeprom and register.writable:
                self._set(register, 0)
        self._set(ct.STATUS_RETURN_LEVEL, 2)
        self._set(ct.GOAL_POSITION, self.present_ticks)
        self._latched = 0
        self._overload_s = 0.0
        self._velocity = 0.0
        self.changes += 1
        self._check_protections()  # a cause that persists is detected again at once
        self._publish()

    # --- faults ----------------------------------------------------------------------------------

    def inject(self, fault: Fault, count: int | None = None) -> None:
        """Apply `fault` to the next `count` packets (None: until cleared)."""
        self._faults[fault] = count

    def clear_faults(self) -> None:
        self._faults.clear()

    def _take(self, fault: Fault) -> bool:
        if fault not in self._faults:
            return False
        left = self._faults[fault]
        if left is not None:
            if left <= 1:
                del self._faults[fault]
            else:
                self._faults[fault] = left - 1
        return True

    def hears(self) -> bool:
        """Whether this packet reaches the servo at all (False while NO_REPLY is injected)."""
        return not self._take(Fault.NO_REPLY)

    def latch_hardware_error(self, bits: int) -> None:
        """A hardware error as the servo's firmware would detect it; shutdown bits torque it off."""
        self._raise_error(bits)

    def _raise_error(self, bits: int) -> None:
        new = bits & ~self.hardware_error
        # An input voltage error outside the Shutdown mask is reported only while the voltage is out of range.
        live = bits & HardwareError.INPUT_VOLTAGE & ~self.value(ct.SHUTDOWN)
        self._live |= live
        self._latched |= bits & ~live
        if new:
            logger.info(
                "sim servo %d: hardware error %s", self.servo_id, ", ".join(ct.describe_hardware_error(new))
            )
        if self.hardware_error & self.value(ct.SHUTDOWN) and self.torque_on:
            self._set(ct.TORQUE_ENABLE, 0)
            self._velocity = 0.0
            self.changes += 1
        self._set(ct.HARDWARE_ERROR_STATUS, self.hardware_error)
        self._published = ()  # written here too: the next `_publish` rewrites every status register

    def reply(self, error: StatusError | int = StatusError.NONE, params: bytes = b"") -> bytes:
        """A status packet from this servo: alert bit when a hardware error is set; BAD_CRC damages it."""
        byte = int(error) | (0x80 if self.hardware_error else 0)
        packet = bytearray(status_packet(self.servo_id, byte, params))
        if self._take(Fault.BAD_CRC):
            packet[-1] ^= 0x5A
        return bytes(packet)

    def answers(self, instruction: int) -> bool:
        """Status Return Level: 0 = ping only, 1 = ping and reads, 2 = everything."""
        level = self.value(ct.STATUS_RETURN_LEVEL)
        if instruction == Instruction.PING:
            return True
        if instruction in (Instruction.READ, Instruction.SYNC_READ):
            return level >= 1
        return level >= 2

    # --- physics ---------------------------------------------------------------------------------

    def _settings(self) -> _Settings:
        """The registers the physics reads, decoded once until one of them may have changed."""
        settings = self._decoded
        if settings is None or settings.step_s != self.step_s:
            max_speed, max_acceleration = self._limits_ticks()
            settings = self._decoded = _Settings(
                max_speed,
                max_acceleration,
                self.value(ct.TEMPERATURE_LIMIT),
                self.value(ct.MIN_VOLTAGE_LIMIT),
                self.value(ct.MAX_VOLTAGE_LIMIT),
                self.value(ct.MIN_POSITION_LIMIT),
                self.value(ct.MAX_POSITION_LIMIT),
                self.step_s,
                math.exp(-self.step_s / THERMAL_TIME_CONSTANT_S),
            )
        return settings

    def _limits_ticks(self) -> tuple[float, float]:
        velocity_deg_s = self.speed_deg_s
        profile_velocity = self.value(ct.PROFILE_VELOCITY)
        if profile_velocity > 0:
            velocity_deg_s = min(velocity_deg_s, profile_velocity * ct.VELOCITY_UNIT_DEG_S)
        profile_acceleration = self.value(ct.PROFILE_ACCELERATION)
        acceleration_deg_s2 = MOTOR_ACCELERATION_DEG_S2
        if profile_acceleration > 0:
            acceleration_deg_s2 = min(acceleration_deg_s2, profile_acceleration * ct.ACCELERATION_UNIT_DEG_S2)
        return velocity_deg_s * _TICKS_PER_DEG, acceleration_deg_s2 * _TICKS_PER_DEG

    def advance(self, now_s: float) -> None:
        """Integrate motion, heat and protections up to `now_s` (clock seconds)."""
        remaining = now_s - self._t_s
        if remaining <= 0:
            return
        self._t_s = now_s
        settings = self._settings()
        goal_ticks, step_s = self._goal_ticks, self.step_s
        while remaining > 1e-12:
            settled = not self.torque_on or (self._velocity == 0.0 and self._position == goal_ticks)
            h = remaining if settled else min(remaining, step_s)
            self._step(h, settings)
            remaining -= h
        self._publish()

    def _step(self, h: float, settings: _Settings) -> None:
        # The integration's hot loop (every servo, every step while it moves): locals, and conditional
        # expressions for min and max (`b if b < a else a` is min(a, b) exactly, the builtins keep the first).
        if self.memory[_TORQUE_ENABLE_ADDRESS] == 1:
            max_speed, max_acceleration = settings.max_speed_ticks_s, settings.max_acceleration_ticks_s2
            goal = float(self._goal_ticks)
            position, velocity = self._position, self._velocity
            error = goal - position
            speed = math.sqrt(2.0 * max_acceleration * abs(error))
            target = math.copysign(speed if speed < max_speed else max_speed, error)
            limit = max_acceleration * h
            dv = target - velocity
            dv = dv if dv > -limit else -limit
            dv = dv if dv < limit else limit
            new_velocity = velocity + dv
            new_position = position + 0.5 * (velocity + new_velocity) * h
            if error == 0.0 or (goal - new_position) * error <= 0.0:
                new_position, new_velocity = goal, 0.0
            acceleration = (new_velocity - velocity) / h
            self._position, self._velocity = new_position, new_velocity
            motor_speed = self.speed_deg_s * _TICKS_PER_DEG
            effort = abs(acceleration) / _MOTOR_ACCELERATION_TICKS_S2
            load = (
                HOLDING_LOAD
                + MOTION_LOAD * abs(new_velocity) / motor_speed
                + ACCELERATION_LOAD * (effort if effort < 1.0 else 1.0)
                + self.external_load
            )
        else:
            self._velocity = 0.0
            load = 0.0
        self.load = load
        equilibrium = AMBIENT_C + FULL_LOAD_RISE_C * load**2
        decay = settings.decay_per_step if h == self.step_s else math.exp(-h / THERMAL_TIME_CONSTANT_S)
        self.temperature_c = equilibrium + (self.temperature_c - equilibrium) * decay
        self._overload_s = self._overload_s + h if abs(load) >= 1.0 else 0.0
        self._check_protections(settings)

    def _check_protections(self, settings: _Settings | None = None) -> None:
        """The firmware's checks: sustained stall, temperature over its limit, input voltage out of range."""
        if settings is None:
            settings = self._settings()
        detected = 0
        if self._overload_s >= OVERLOAD_TIME_S:
            detected |= HardwareError.OVERLOAD
        if self.temperature_c > settings.temperature_limit_c:
            detected |= HardwareError.OVERHEATING
        voltage_units = self.voltage_v / ct.VOLTAGE_UNIT_V
        if not settings.min_voltage_units <= voltage_units <= settings.max_voltage_units:
            detected |= HardwareError.INPUT_VOLTAGE
        else:
            self._live &= _CLEAR_INPUT_VOLTAGE
        if detected and detected & ~self.hardware_error:
            self._raise_error(detected)

    def _publish(self) -> None:
        """Copy the physical state into the read-only registers."""
        velocity_units = self._velocity / _TICKS_PER_DEG / ct.VELOCITY_UNIT_DEG_S
        sign = 1.0 if self._velocity >= 0 else -1.0
        present = self.present_ticks
        state = (
            present,
            round(velocity_units),
            max(-1000, min(1000, round(sign * self.load * 1000))),
            int(self._velocity != 0.0 or self._position != self._goal_ticks),
            max(0, round(self.voltage_v / ct.VOLTAGE_UNIT_V)),
            max(0, min(255, round(self.temperature_c))),
            int(self.hardware_error),
        )
        previous: tuple[int | None, ...] = self._published
        if state == previous:
            return  # a servo at rest: the registers already hold these values
        self._published = state
        if len(previous) != len(state):
            previous = (None,) * len(state)  # nothing published yet (or overwritten since): all of them
        for registers, value, old in zip(_STATUS_REGISTERS, state, previous, strict=True):
            if value != old:  # the others still hold what the last publish wrote
                for register in registers:
                    self._set(register, value)


class SimServoBus:
    """The simulated servos of one bus, served on a pty; `port_name` is the serial port to open.

    Not a fake ServoBus: the real `ServoBus` opens `port_name` and drives these servos with the same
    packets it sends to hardware. What they received is kept for tests: `goal_log` (goals and torque
    over time), `rejected_writes`, `instruction_counts`.
    """

    def __init__(self, servos: Sequence[SimServo], clock: Clock, goal_log_size: int = 200_000) -> None:
        self.servos = tuple(servos)
        self._clock = clock
        self._parser = StreamParser()
        self.goal_log: collections.deque[GoalFrame] = collections.deque(maxlen=goal_log_size)
        self.rejected_writes: list[RejectedWrite] = []
        self.instruction_counts: collections.Counter[int] = collections.Counter()
        self.corrupt_packets = 0
        self.pty = PtyPeer("the simulated servos", self.receive)

    @classmethod
    def from_config(
        cls,
        servos: ServosConfig,
        joints: Sequence[JointConfig],
        clock: Clock,
        start_rad: Sequence[float] | None = None,
        step_s: float = STEP_S,
    ) -> SimServoBus:
        """One simulated servo per configured joint, resting at `start_rad` (default 0, within the limits)."""
        mapping = [JointTicks.from_config(s, j) for s, j in zip(servos.dynamixel_joints, joints, strict=True)]
        angles = list(start_rad) if start_rad is not None else [0.0] * len(mapping)
        now = clock.now()
        sims = [
            SimServo(
                servo.id,
                ct.servo_model(servo.model),
                servos.sim_speed_deg_s,
                start_ticks=joint.to_ticks(angle),
                joint=joint,
                now_s=now,
                step_s=step_s,
            )
            for servo, joint, angle in zip(servos.dynamixel_joints, mapping, angles, strict=True)
        ]
        return cls(sims, clock)

    # --- pty -------------------------------------------------------------------------------------

    @property
    def port_name(self) -> str:
        return self.pty.port_name

    @property
    def serving(self) -> bool:
        return self.pty.is_open

    def start(self) -> None:
        """Open the pty pair and serve on the running loop."""
        if self.pty.is_open:
            return
        self.pty.open()
        self.pty.serve(asyncio.get_running_loop())
        logger.info("simulated servos %s on %s", [s.servo_id for s in self.servos], self.port_name)

    def close(self) -> None:
        """Stop serving and close both ends of the pty; idempotent."""
        self.pty.close()

    def receive(self, data: bytes) -> None:
        """Bytes from the bus: every whole packet is handled, its replies sent in order."""
        for item in self._parser.feed(data):
            for reply in self.handle(item):
                self.pty.send(reply)

    # --- the bus ---------------------------------------------------------------------------------

    def servo(self, servo_id: int) -> SimServo:
        for servo in self.servos:
            if servo.servo_id == servo_id:
                return servo
        raise KeyError(f"no simulated servo with id {servo_id}")

    def _find(self, servo_id: int) -> SimServo | None:
        for servo in self.servos:  # a loop, not a generator: every sync read and write asks per servo
            if servo.servo_id == servo_id:
                return servo
        return None

    def inject_fault(self, servo_id: int, fault: Fault, count: int | None = None) -> None:
        """Inject a communication fault into one servo for its next `count` packets (None: until cleared)."""
        self.servo(servo_id).inject(fault, count)

    def clear_faults(self) -> None:
        for servo in self.servos:
            servo.clear_faults()

    @property
    def torque_on(self) -> tuple[bool, ...]:
        return tuple(s.torque_on for s in self.servos)

    def advance(self) -> None:
        """Bring every servo's physics up to the clock's now."""
        now = self._clock.now()
        for servo in self.servos:
            servo.advance(now)

    def handle(self, item: Packet | CorruptPacket) -> list[bytes]:
        """Replies (status packets, in bus order) to one received packet."""
        if isinstance(item, CorruptPacket):
            self.corrupt_packets += 1
            servo = self._find(item.servo_id)
            if servo is not None and servo.hears():
                return [servo.reply(StatusError.CRC)]
            return []
        if not isinstance(item, InstructionPacket):
            return []  # another device's status packet on the bus
        self.instruction_counts[item.instruction] += 1
        self.advance()
        before = sum(s.changes for s in self.servos)
        replies = self._dispatch(item)
        if sum(s.changes for s in self.servos) != before:
            self._log_goals()
        return replies

    def _dispatch(self, packet: InstructionPacket) -> list[bytes]:
        instruction, params = packet.instruction, packet.params
        if instruction == Instruction.SYNC_WRITE and packet.servo_id == BROADCAST_ID:
            self._sync_write(params)
            return []
        if instruction == Instruction.SYNC_READ and packet.servo_id == BROADCAST_ID:
            return self._sync_read(params)
        if packet.servo_id == BROADCAST_ID:
            targets = sorted((s for s in self.servos if s.hears()), key=lambda s: s.servo_id)
            if instruction == Instruction.PING:
                return [reply for s in targets if (reply := self._one(s, packet)) is not None]
            for target in targets:
                self._one(target, packet)  # broadcast write / reboot: executed, never answered
            return []
        servo = self._find(packet.servo_id)
        if servo is None or not servo.hears():
            return []
        reply = self._one(servo, packet)
        return [reply] if reply is not None and servo.answers(instruction) else []

    def _one(self, servo: SimServo, packet: InstructionPacket) -> bytes | None:
        instruction, params = packet.instruction, packet.params
        if instruction == Instruction.PING:
            model = servo.value(ct.MODEL_NUMBER).to_bytes(2, "little")
            return servo.reply(StatusError.NONE, model + bytes([servo.value(ct.FIRMWARE_VERSION)]))
        if instruction == Instruction.READ:
            if len(params) != 4:
                return servo.reply(StatusError.DATA_LENGTH)
            error, data = servo.read(
                int.from_bytes(params[:2], "little"), int.from_bytes(params[2:], "little")
            )
            return servo.reply(error, data)
        if instruction == Instruction.WRITE:
            if len(params) < 3:
                return servo.reply(StatusError.DATA_LENGTH)
            address, data = int.from_bytes(params[:2], "little"), params[2:]
            error = servo.write(address, data)
            if error:
                self._rejected(servo, address, data, error)
            return servo.reply(error)
        if instruction == Instruction.REBOOT:
            reply = servo.reply(StatusError.NONE)
            servo.reboot()
            return reply
        return servo.reply(StatusError.INSTRUCTION)

    def _sync_write(self, params: bytes) -> None:
        try:
            address, length, rest = decode_sync_params(params)
        except ValueError:
            return
        if length < 1 or len(rest) % (length + 1):
            logger.debug("sim servos: malformed sync write (%d data bytes for length %d)", len(rest), length)
            return
        for at in range(0, len(rest), length + 1):
            servo = self._find(rest[at])
            if servo is None or not servo.hears():
                continue
            data = rest[at + 1 : at + 1 + length]
            error = servo.write(address, data)
            if error:
                self._rejected(servo, address, data, error)

    def _sync_read(self, params: bytes) -> list[bytes]:
        try:
            address, length, ids = decode_sync_params(params)
        except ValueError:
            return []
        replies = []
        for servo_id in ids:
            servo = self._find(servo_id)
            if servo is None or not servo.hears() or not servo.answers(Instruction.SYNC_READ):
                continue
            error, data = servo.read(address, length)
            replies.append(servo.reply(error, data))
        return replies

    def _rejected(self, servo: SimServo, address: int, data: bytes, error: StatusError) -> None:
        self.rejected_writes.append(
            RejectedWrite(self._clock.now(), servo.servo_id, address, bytes(data), error)
        )
        logger.debug("sim servo %d: refused write at %d (%s)", servo.servo_id, address, error.name)

    def _log_goals(self) -> None:
        goals = tuple(s.goal_ticks for s in self.servos)
        goal_rad = tuple(
            s.joint.to_rad(g) if s.joint is not None else math.nan
            for s, g in zip(self.servos, goals, strict=True)
        )
        self.goal_log.append(GoalFrame(self._clock.now(), goals, goal_rad, self.torque_on))
