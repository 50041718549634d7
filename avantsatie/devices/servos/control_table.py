"""The X-series control table (the subset this project uses), supported models, joint angle ↔ ticks.

Addresses and sizes are the ROBOTIS e-manual's for XL430-W250 / XM430-W350 / XL330-M288 (Protocol 2.0),
which agree on every register named here; the tests check them against the SDK's machine-readable tables.
Everything else — the servo bus, the simulated servos — takes addresses from here and nowhere else.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import IntFlag

from avantsatie.config import JointConfig, ServoJointConfig, ServosConfig

EEPROM_END = 64  # EEPROM registers (below this address) can only be written with torque off


@dataclass(frozen=True, slots=True)
class Register:
    """One control-table item: where it is, how wide, whether it may be written, and its valid range."""

    name: str
    address: int
    size: int
    writable: bool = False
    signed: bool = False
    valid: tuple[int, int] | None = None  # the e-manual's range for writes (None: any value that fits)

    @property
    def eeprom(self) -> bool:
        return self.address < EEPROM_END

    @property
    def end(self) -> int:
        return self.address + self.size

    def encode(self, value: int) -> bytes:
        """Little-endian bytes of `value`; raises ValueError if it cannot fit this register."""
        try:
            return int(value).to_bytes(self.size, "little", signed=self.signed)
        except OverflowError:
            raise ValueError(f"{value} does not fit {self.name} ({self.size} bytes)") from None

    def decode(self, data: bytes) -> int:
        """Value of this register from exactly its own bytes."""
        if len(data) != self.size:
            raise ValueError(f"{self.name} needs {self.size} bytes, got {len(data)}")
        return int.from_bytes(data, "little", signed=self.signed)

    def decode_from(self, block: bytes, block_address: int) -> int:
        """Value of this register inside a block read that started at `block_address`."""
        start = self.address - block_address
        if start < 0 or start + self.size > len(block):
            raise ValueError(
                f"{self.name} is not inside the {len(block)}-byte block read from {block_address}"
            )
        return self.decode(block[start : start + self.size])


MODEL_NUMBER = Register("Model Number", 0, 2)
FIRMWARE_VERSION = Register("Firmware Version", 6, 1)
ID = Register("ID", 7, 1, writable=True, valid=(0, 252))
BAUD_RATE = Register("Baud Rate", 8, 1, writable=True, valid=(0, 7))
RETURN_DELAY_TIME = Register("Return Delay Time", 9, 1, writable=True, valid=(0, 254))
DRIVE_MODE = Register("Drive Mode", 10, 1, writable=True, valid=(0, 13))
OPERATING_MODE = Register("Operating Mode", 11, 1, writable=True, valid=(0, 16))
HOMING_OFFSET = Register("Homing Offset", 20, 4, writable=True, signed=True, valid=(-1_044_479, 1_044_479))
TEMPERATURE_LIMIT = Register("Temperature Limit", 31, 1, writable=True, valid=(0, 100))
MAX_VOLTAGE_LIMIT = Register("Max Voltage Limit", 32, 2, writable=True)
MIN_VOLTAGE_LIMIT = Register("Min Voltage Limit", 34, 2, writable=True)
VELOCITY_LIMIT = Register("Velocity Limit", 44, 4, writable=True, valid=(0, 2047))
MAX_POSITION_LIMIT = Register("Max Position Limit", 48, 4, writable=True, valid=(0, 4095))
MIN_POSITION_LIMIT = Register("Min Position Limit", 52, 4, writable=True, valid=(0, 4095))
SHUTDOWN = Register("Shutdown", 63, 1, writable=True)
TORQUE_ENABLE = Register("Torque Enable", 64, 1, writable=True, valid=(0, 1))
LED = Register("LED", 65, 1, writable=True, valid=(0, 1))
STATUS_RETURN_LEVEL = Register("Status Return Level", 68, 1, writable=True, valid=(0, 2))
HARDWARE_ERROR_STATUS = Register("Hardware Error Status", 70, 1)
PROFILE_ACCELERATION = Register("Profile Acceleration", 108, 4, writable=True, valid=(0, 32767))
PROFILE_VELOCITY = Register("Profile Velocity", 112, 4, writable=True, valid=(0, 32767))
GOAL_POSITION = Register("Goal Position", 116, 4, writable=True, signed=True)
MOVING = Register("Moving", 122, 1)
PRESENT_LOAD = Register("Present Load/Current", 126, 2, signed=True)
PRESENT_VELOCITY = Register("Present Velocity", 128, 4, signed=True)
PRESENT_POSITION = Register("Present Position", 132, 4, signed=True)
VELOCITY_TRAJECTORY = Register("Velocity Trajectory", 136, 4, signed=True)
POSITION_TRAJECTORY = Register("Position Trajectory", 140, 4, signed=True)
PRESENT_INPUT_VOLTAGE = Register("Present Input Voltage", 144, 2)
PRESENT_TEMPERATURE = Register("Present Temperature", 146, 1)

REGISTERS: tuple[Register, ...] = (
    MODEL_NUMBER,
    FIRMWARE_VERSION,
    ID,
    BAUD_RATE,
    RETURN_DELAY_TIME,
    DRIVE_MODE,
    OPERATING_MODE,
    HOMING_OFFSET,
    TEMPERATURE_LIMIT,
    MAX_VOLTAGE_LIMIT,
    MIN_VOLTAGE_LIMIT,
    VELOCITY_LIMIT,
    MAX_POSITION_LIMIT,
    MIN_POSITION_LIMIT,
    SHUTDOWN,
    TORQUE_ENABLE,
    LED,
    STATUS_RETURN_LEVEL,
    HARDWARE_ERROR_STATUS,
    PROFILE_ACCELERATION,
    PROFILE_VELOCITY,
    GOAL_POSITION,
    MOVING,
    PRESENT_LOAD,
    PRESENT_VELOCITY,
    PRESENT_POSITION,
    VELOCITY_TRAJECTORY,
    POSITION_TRAJECTORY,
    PRESENT_INPUT_VOLTAGE,
    PRESENT_TEMPERATURE,
)
CONTROL_TABLE_SIZE = 148  # bytes 0…147 (147 is Backup Ready); reads beyond are access errors

# The slow status read: one block from Present Position to Present Temperature (15 bytes) gives position,
# input voltage and temperature in one sync read.
STATUS_BLOCK_ADDRESS = PRESENT_POSITION.address
STATUS_BLOCK_LENGTH = PRESENT_TEMPERATURE.end - PRESENT_POSITION.address

OPERATING_MODE_POSITION = 3  # position control, one turn 0…4095, honours Min/Max Position Limit
POSITION_CENTRE_TICKS = 2048
POSITION_MIN_TICKS = 0
POSITION_MAX_TICKS = 4095
TICKS_PER_REV = 4096  # position mode, every supported model: not configurable (the firmware's, not ours)
VELOCITY_UNIT_DEG_S = 0.229 * 6.0  # 0.229 rev/min per unit (Profile Velocity, Present Velocity)
ACCELERATION_UNIT_DEG_S2 = 214.577 / 10.0  # 214.577 rev/min² per unit (Profile Acceleration)
VOLTAGE_UNIT_V = 0.1


class HardwareError(IntFlag):
    """Bits of Hardware Error Status (70) and of Shutdown (63)."""

    INPUT_VOLTAGE = 0x01
    OVERHEATING = 0x04
    MOTOR_ENCODER = 0x08
    ELECTRICAL_SHOCK = 0x10
    OVERLOAD = 0x20


_HARDWARE_ERROR_WORDS = {
    HardwareError.INPUT_VOLTAGE: "input voltage out of range",
    HardwareError.OVERHEATING: "overheating",
    HardwareError.MOTOR_ENCODER: "motor encoder failure",
    HardwareError.ELECTRICAL_SHOCK: "electrical shock or insufficient power",
    HardwareError.OVERLOAD: "overload",
}


def describe_hardware_error(bits: int) -> tuple[str, ...]:
    """Hardware Error Status in words, one per set bit (empty when no error)."""
    words = [text for flag, text in _HARDWARE_ERROR_WORDS.items() if bits & flag]
    unknown = bits & ~sum(_HARDWARE_ERROR_WORDS) & 0xFF
    if unknown:
        words.append(f"unknown bits 0x{unknown:02X}")
    return tuple(words)


def profile_velocity_units(velocity_deg_s: float) -> int:
    """Profile Velocity register value for a speed (0 means 'no limit' to the servo, so at least 1)."""
    return max(1, min(32767, round(velocity_deg_s / VELOCITY_UNIT_DEG_S)))


def profile_acceleration_units(acceleration_deg_s2: float) -> int:
    """Profile Acceleration register value for an acceleration (at least 1, see above)."""
    return max(1, min(32767, round(acceleration_deg_s2 / ACCELERATION_UNIT_DEG_S2)))


@dataclass(frozen=True, slots=True)
class ServoModel:
    """A supported servo model and the factory defaults the simulated twin starts from (e-manual)."""

    name: str
    number: int
    supply_v: float  # recommended supply voltage
    temperature_limit_c: int
    min_voltage_limit: int  # register units (0.1 V)
    max_voltage_limit: int
    shutdown: int  # default Shutdown bits
    firmware_version: int = 48


SUPPORTED_MODELS: dict[str, ServoModel] = {
    model.name: model
    for model in (
        ServoModel("XL430-W250", 1060, 11.1, 72, 60, 140, 0x34),
        ServoModel("XM430-W350", 1020, 12.0, 80, 95, 160, 0x34),
        ServoModel("XL330-M288", 1200, 5.0, 70, 35, 70, 0x35),
    )
}
MODELS_BY_NUMBER: dict[int, ServoModel] = {model.number: model for model in SUPPORTED_MODELS.values()}
# Model numbers the bus may meet but does not drive (different control table or untested), for messages.
_OTHER_MODEL_NAMES = {
    30: "MX-28 (2.0)",
    311: "MX-64 (2.0)",
    321: "MX-106 (2.0)",
    350: "XL-320",
    1000: "XH430-W350",
    1010: "XH430-W210",
    1030: "XM430-W210",
    1070: "XC430-W150",
    1080: "XC430-W240",
    1090: "2XL430-W250",
    1120: "XM540-W270",
    1130: "XM540-W150",
    1190: "XL330-M077",
}


def servo_model(name: str) -> ServoModel:
    """The supported model called `name`; raises ValueError naming the supported ones."""
    try:
        return SUPPORTED_MODELS[name]
    except KeyError:
        supported = ", ".join(SUPPORTED_MODELS)
        raise ValueError(f"servo model {name!r} is not supported (expected one of: {supported})") from None


def model_name(number: int) -> str:
    """A model number's name, for messages ('model 350' when unknown)."""
    if number in MODELS_BY_NUMBER:
        return MODELS_BY_NUMBER[number].name
    return _OTHER_MODEL_NAMES.get(number, f"model {number}")


@dataclass(frozen=True, slots=True)
class JointTicks:
    """One joint's angle ↔ its servo's position ticks, clamped to the joint's limits *before* conversion.

    ticks = centre + direction · (angle + offset) · ticks_per_rev / 2π. `min_ticks`…`max_ticks` are the
    whole ticks that lie inside the joint limits, so a goal built here can never leave them.
    """

    servo_id: int
    joint: str
    min_rad: float
    max_rad: float
    offset_rad: float = 0.0
    direction: int = 1
    ticks_per_rev: int = TICKS_PER_REV
    centre_ticks: int = POSITION_CENTRE_TICKS
    min_ticks: int = field(init=False)
    max_ticks: int = field(init=False)

    def __post_init__(self) -> None:
        if self.direction not in (1, -1):
            raise ValueError(f"servo {self.servo_id}: direction {self.direction} (expected 1 or -1)")
        if not self.min_rad < self.max_rad:
            raise ValueError(
                f"joint {self.joint!r}: min {self.min_rad} rad is not below max {self.max_rad} rad"
            )
        low, high = sorted((self._raw_ticks(self.min_rad), self._raw_ticks(self.max_rad)))
        min_ticks, max_ticks = math.ceil(low), math.floor(high)
        where = f"servo {self.servo_id} (joint {self.joint!r})"
        if min_ticks > max_ticks:
            raise ValueError(f"{where}: its limits span less than one tick (expected a wider range)")
        if min_ticks < POSITION_MIN_TICKS or max_ticks > POSITION_MAX_TICKS:
            raise ValueError(
                f"{where}: limits {math.degrees(self.min_rad):.1f}°…{math.degrees(self.max_rad):.1f}°"
                f" with offset {math.degrees(self.offset_rad):.1f}° map to ticks {min_ticks}…{max_ticks}"
                f" (expected within the servo's {POSITION_MIN_TICKS}…{POSITION_MAX_TICKS}:"
                " check offset_deg and the joint limits)"
            )
        object.__setattr__(self, "min_ticks", min_ticks)
        object.__setattr__(self, "max_ticks", max_ticks)

    @classmethod
    def from_config(cls, servo: ServoJointConfig, joint: JointConfig) -> JointTicks:
        return cls(
            servo_id=servo.id,
            joint=joint.name,
            min_rad=joint.min_rad,
            max_rad=joint.max_rad,
            offset_rad=math.radians(servo.offset_deg),
            direction=servo.direction,
        )

    def _raw_ticks(self, angle_rad: float) -> float:
        return (
            self.centre_ticks + self.direction * (angle_rad + self.offset_rad) * self.ticks_per_rev / math.tau
        )

    def clamp_rad(self, angle_rad: float) -> float:
        """The angle clamped to the joint limits; raises ValueError for NaN or infinity."""
        if not math.isfinite(angle_rad):
            raise ValueError(f"joint {self.joint!r}: angle {angle_rad} is not a finite number of radians")
        return min(self.max_rad, max(self.min_rad, angle_rad))

    def to_ticks(self, angle_rad: float) -> int:
        """Goal ticks for an angle: clamped to the limits, rounded, and kept inside min_ticks…max_ticks."""
        ticks = round(self._raw_ticks(self.clamp_rad(angle_rad)))
        return min(self.max_ticks, max(self.min_ticks, ticks))

    def to_rad(self, ticks: int) -> float:
        """Joint angle of a position in ticks (not clamped: a present position may lie outside the limits)."""
        return self.direction * (ticks - self.centre_ticks) * math.tau / self.ticks_per_rev - self.offset_rad

    def in_limits(self, ticks: int, tolerance_ticks: int = 0) -> bool:
        return self.min_ticks - tolerance_ticks <= ticks <= self.max_ticks + tolerance_ticks


def servo_problems(servos: ServosConfig, joints: Sequence[JointConfig]) -> list[tuple[str, str]]:
    """(config location, what is wrong) for each servo the bus could not drive: the count against the
    joints, a duplicate id, an unsupported model, limits that do not fit the servo's ticks. Empty if none."""
    if len(servos.joints) != len(joints):
        return [
            (
                "servos.joints",
                f"{len(servos.joints)} entries (expected {len(joints)}, one per robot joint, same order)",
            )
        ]
    problems: list[tuple[str, str]] = []
    first_index: dict[int, int] = {}
    for index, (servo, joint) in enumerate(zip(servos.dynamixel_joints, joints, strict=True)):
        where = f"servos.joints[{index}]"
        if servo.id in first_index:
            problems.append(
                (
                    f"{where}.id",
                    f"id {servo.id} is also servos.joints[{first_index[servo.id]}]'s"
                    " (expected one id per servo)",
                )
            )
        first_index.setdefault(servo.id, index)
        try:
            servo_model(servo.model)
        except ValueError as err:
            problems.append((f"{where}.model", str(err)))
        try:
            JointTicks.from_config(servo, joint)
        except ValueError as err:
            location = f"{where}.offset_deg" if servo.offset_deg else f"robot.joints[{index}]"
            problems.append((location, str(err)))
    return problems
