"""Dynamixel Protocol 2.0, pure: packets built and parsed, CRC-16, byte stuffing, a resynchronising parser.

Byte-exact with the ROBOTIS e-manual (docs/en/dxl/protocol2): header FF FF FD 00, id, little-endian LEN
(instruction + parameters + CRC, counted *after* stuffing), instruction, parameters, CRC-16 (poly 0x8005,
init 0, no reflection) over everything before it, little-endian. Stuffing follows the manual's rule, not
the SDK's transmit path (which drops it): in the instruction+parameter field (for a status packet that
includes the error byte), every FF FF FD gets an extra FD.

No I/O here: the servo bus (servo_bus.py) and the simulated servos (sim_servo.py) both speak through it.
"""

from __future__ import annotations

import array
import enum
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from avantsatie.errors import ProtocolError

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE
MAX_SERVO_ID = 252
# LEN is 16 bits on the wire; no instruction this project sends or receives comes near this bound, and a
# garbage header claiming more is rejected at once instead of stalling the parser.
MAX_LENGTH = 1024
_STUFF_PATTERN = b"\xff\xff\xfd"
_ALERT_BIT = 0x80


class Instruction(enum.IntEnum):
    """Instruction byte values (e-manual, Protocol 2.0 → Instruction)."""

    PING = 0x01
    READ = 0x02
    WRITE = 0x03
    REG_WRITE = 0x04
    ACTION = 0x05
    FACTORY_RESET = 0x06
    REBOOT = 0x08
    CLEAR = 0x10
    STATUS = 0x55
    SYNC_READ = 0x82
    SYNC_WRITE = 0x83
    BULK_READ = 0x92
    BULK_WRITE = 0x93


class StatusError(enum.IntEnum):
    """The error number in bits 0–6 of a status packet's error byte."""

    NONE = 0
    RESULT_FAIL = 1
    INSTRUCTION = 2
    CRC = 3
    DATA_RANGE = 4
    DATA_LENGTH = 5
    DATA_LIMIT = 6
    ACCESS = 7


_STATUS_ERROR_TEXT = {
    StatusError.NONE: "no error",
    StatusError.RESULT_FAIL: "result fail (the instruction could not be processed)",
    StatusError.INSTRUCTION: "instruction error (undefined instruction, or action without reg write)",
    StatusError.CRC: "CRC error (the servo received a damaged packet)",
    StatusError.DATA_RANGE: "data range error (value outside the register's range)",
    StatusError.DATA_LENGTH: "data length error (write shorter than the register)",
    StatusError.DATA_LIMIT: "data limit error (value outside the configured limit)",
    StatusError.ACCESS: "access error (read-only or undefined address, or EEPROM locked by torque on)",
}


def describe_status_error(error: int) -> str:
    """A status packet's error byte in words, e.g. 'data limit error (…); alert: …'."""
    number = error & ~_ALERT_BIT & 0xFF
    try:
        text = _STATUS_ERROR_TEXT[StatusError(number)]
    except ValueError:
        text = f"unknown error number {number}"
    if error & _ALERT_BIT:
        text += "; alert: a hardware error is latched (read Hardware Error Status)"
    return text


# --- CRC-16 -------------------------------------------------------------------------------------------


def _crc_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


_CRC_TABLE = _crc_table()
# Two bytes at a time: the CRC is linear and 16 bits wide, so after a 16-bit word w the register is the
# CRC of the two bytes of x = crc ^ w from zero, which is _CRC_PAIR_HIGH[x >> 8] ^ _CRC_TABLE[x & 0xFF]
# (the high byte's CRC shifted through the low byte's step). Every packet is checked this way twice.
_CRC_PAIR_HIGH = tuple(((c << 8) & 0xFFFF) ^ _CRC_TABLE[c >> 8] for c in _CRC_TABLE)
_SWAP_TO_BIG_ENDIAN = sys.byteorder == "little"


def crc16(data: bytes | bytearray | memoryview, crc: int = 0) -> int:
    """CRC-16/BUYPASS (poly 0x8005, init 0, MSB first, no xor-out), as the e-manual's CRC page computes it;
    `crc` continues an earlier result."""
    data = bytes(data)
    crc &= 0xFFFF
    even = len(data) & ~1
    words = array.array("H", data[:even])  # big-endian 16-bit words, the order the CRC shifts them in
    if _SWAP_TO_BIG_ENDIAN:
        words.byteswap()
    high, low = _CRC_PAIR_HIGH, _CRC_TABLE
    for word in words:
        x = crc ^ word
        crc = high[x >> 8] ^ low[x & 0xFF]
    if even < len(data):
        crc = ((crc << 8) ^ low[((crc >> 8) ^ data[-1]) & 0xFF]) & 0xFFFF
    return crc


# --- byte stuffing ------------------------------------------------------------------------------------


def stuff(body: bytes) -> bytes:
    """Insert FD after every FF FF FD of the raw instruction+parameter field (the manual's transmit rule)."""
    if _STUFF_PATTERN not in body:
        return bytes(body)
    out = bytearray()
    for i, byte in enumerate(body):
        out.append(byte)
        if byte == 0xFD and i >= 2 and body[i - 2] == 0xFF and body[i - 1] == 0xFF:
            out.append(0xFD)
    return bytes(out)


def unstuff(body: bytes) -> bytes:
    """Remove the FD that follows every FF FF FD FD of a received field (inverse of `stuff`)."""
    if _STUFF_PATTERN not in body:
        return bytes(body)
    out = bytearray()
    i = 0
    n = len(body)
    while i < n:
        if body[i : i + 4] == b"\xff\xff\xfd\xfd":
            out += _STUFF_PATTERN
            i += 4
        else:
            out.append(body[i])
            i += 1
    return bytes(out)


# --- packets ------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class InstructionPacket:
    """A packet to the servos (what the simulated servos receive). `params` are unstuffed."""

    servo_id: int
    instruction: int
    params: bytes = b""


@dataclass(frozen=True, slots=True)
class StatusPacket:
    """A servo's reply: `error` is the raw error byte, `params` the unstuffed data after it."""

    servo_id: int
    error: int
    params: bytes = b""

    @property
    def alert(self) -> bool:
        """Bit 7: a hardware error is latched in the servo; read its Hardware Error Status."""
        return bool(self.error & _ALERT_BIT)

    @property
    def error_number(self) -> int:
        """Bits 0–6: why the instruction failed (0 = it did not); see `StatusError`."""
        return self.error & 0x7F


@dataclass(frozen=True, slots=True)
class CorruptPacket:
    """A header with a plausible id and length whose bytes did not check out; `servo_id` is the claimed id."""

    servo_id: int
    reason: str
    raw: bytes


Packet = InstructionPacket | StatusPacket


def _check_id(servo_id: int, *, broadcast_ok: bool) -> None:
    if not isinstance(servo_id, int) or isinstance(servo_id, bool):
        raise ProtocolError(f"servo id {servo_id!r} is not an integer (expected 0…{MAX_SERVO_ID})")
    if 0 <= servo_id <= MAX_SERVO_ID or (broadcast_ok and servo_id == BROADCAST_ID):
        return
    expected = f"0…{MAX_SERVO_ID}" + (f" or {BROADCAST_ID} (broadcast)" if broadcast_ok else "")
    raise ProtocolError(f"servo id {servo_id} is out of range (expected {expected})")


def _u16(value: int, what: str) -> bytes:
    if not 0 <= value <= 0xFFFF:
        raise ProtocolError(f"{what} {value} does not fit in 16 bits (expected 0…65535)")
    return value.to_bytes(2, "little")


def _frame(servo_id: int, field: bytes) -> bytes:
    """Header + id + LEN + stuffed field + CRC: the framing shared by instruction and status packets."""
    stuffed = stuff(field)
    length = len(stuffed) + 2
    if length > MAX_LENGTH:
        raise ProtocolError(f"packet LEN {length} is too long (expected at most {MAX_LENGTH})")
    head = HEADER + bytes([servo_id]) + length.to_bytes(2, "little") + stuffed
    return head + crc16(head).to_bytes(2, "little")


def instruction_packet(servo_id: int, instruction: int, params: bytes = b"") -> bytes:
    """Any instruction packet, stuffed and with its CRC."""
    _check_id(servo_id, broadcast_ok=True)
    if not 0 <= instruction <= 0xFF or instruction == Instruction.STATUS:
        raise ProtocolError(
            f"instruction 0x{instruction:02X} is not an instruction (expected a byte other than 0x55)"
        )
    return _frame(servo_id, bytes([instruction]) + bytes(params))


def status_packet(servo_id: int, error: int = 0, params: bytes = b"") -> bytes:
    """A status (reply) packet as a servo sends it: instruction 0x55, error byte, data."""
    _check_id(servo_id, broadcast_ok=False)
    if not 0 <= error <= 0xFF:
        raise ProtocolError(f"status error byte {error} does not fit in a byte (expected 0…255)")
    return _frame(servo_id, bytes([Instruction.STATUS, error]) + bytes(params))


def ping_packet(servo_id: int) -> bytes:
    """PING: the servo replies with its model number (2 bytes) and firmware version."""
    return instruction_packet(servo_id, Instruction.PING)


def read_packet(servo_id: int, address: int, length: int) -> bytes:
    """READ `length` bytes of the control table from `address`."""
    _check_id(servo_id, broadcast_ok=False)
    if length < 1:
        raise ProtocolError(f"read length {length} is not positive (expected at least 1 byte)")
    return instruction_packet(servo_id, Instruction.READ, _u16(address, "address") + _u16(length, "length"))


def write_packet(servo_id: int, address: int, data: bytes) -> bytes:
    """WRITE `data` into the control table at `address` (broadcast id: every servo, no reply)."""
    if not data:
        raise ProtocolError("write data is empty (expected at least 1 byte)")
    return instruction_packet(servo_id, Instruction.WRITE, _u16(address, "address") + bytes(data))


def sync_write_packet(address: int, length: int, data_by_id: Mapping[int, bytes]) -> bytes:
    """SYNC WRITE: the same register of several servos, one packet, no replies (ids in the given order)."""
    if length < 1:
        raise ProtocolError(f"sync write length {length} is not positive (expected at least 1 byte)")
    if not data_by_id:
        raise ProtocolError("sync write has no servos (expected at least one id)")
    params = bytearray(_u16(address, "address") + _u16(length, "length"))
    for servo_id, data in data_by_id.items():
        _check_id(servo_id, broadcast_ok=False)
        if len(data) != length:
            raise ProtocolError(
                f"sync write data for servo {servo_id} has {len(data)} bytes (expected {length})"
            )
        params.append(servo_id)
        params += data
    return instruction_packet(BROADCAST_ID, Instruction.SYNC_WRITE, bytes(params))


def sync_read_packet(address: int, length: int, servo_ids: Iterable[int]) -> bytes:
    """SYNC READ: the same register of several servos; each replies with its own status packet, in order."""
    ids = list(servo_ids)
    if length < 1:
        raise ProtocolError(f"sync read length {length} is not positive (expected at least 1 byte)")
    if not ids:
        raise ProtocolError("sync read has no servos (expected at least one id)")
    if len(set(ids)) != len(ids):
        raise ProtocolError(f"sync read lists a servo twice: {ids} (expected each id once)")
    for servo_id in ids:
        _check_id(servo_id, broadcast_ok=False)
    params = _u16(address, "address") + _u16(length, "length") + bytes(ids)
    return instruction_packet(BROADCAST_ID, Instruction.SYNC_READ, params)


def reboot_packet(servo_id: int) -> bytes:
    """REBOOT: the only way to clear a shutdown (latched hardware error) short of a power cycle."""
    return instruction_packet(servo_id, Instruction.REBOOT)


PING_REPLY_LEN = 3  # a ping's status parameters: model number (2 bytes), firmware version (1)


def decode_ping(status: StatusPacket) -> tuple[int, int]:
    """(model number, firmware version) from a ping reply."""
    if len(status.params) != PING_REPLY_LEN:
        raise ProtocolError(
            f"ping reply from servo {status.servo_id} has {len(status.params)} data bytes"
            " (expected 3: model number, firmware version)"
        )
    return int.from_bytes(status.params[:2], "little"), status.params[2]


def decode_sync_params(params: bytes) -> tuple[int, int, bytes]:
    """(address, length, rest) of a sync read/write instruction's parameters."""
    if len(params) < 4:
        raise ProtocolError(
            f"sync parameters have {len(params)} bytes (expected at least 4: address, length)"
        )
    return int.from_bytes(params[:2], "little"), int.from_bytes(params[2:4], "little"), params[4:]


def _decode_field(servo_id: int, field: bytes) -> Packet:
    """Instruction/status from the unstuffed field of a CRC-checked packet."""
    instruction = field[0]
    if instruction == Instruction.STATUS:
        if len(field) < 2:
            raise ProtocolError(f"status packet from servo {servo_id} has no error byte (expected LEN ≥ 4)")
        if servo_id == BROADCAST_ID:
            raise ProtocolError("status packet carries the broadcast id (expected the replying servo's id)")
        return StatusPacket(servo_id, field[1], field[2:])
    return InstructionPacket(servo_id, instruction, field[1:])


def parse_packet(data: bytes) -> Packet:
    """Parse exactly one complete packet (strict; the stream parser is the lenient one).

    Raises:
        ProtocolError: naming what is wrong (header, id, length, CRC, …) and what was expected.
    """
    data = bytes(data)
    if len(data) < 10:
        raise ProtocolError(f"packet has {len(data)} bytes (expected at least 10)")
    if data[:4] != HEADER:
        raise ProtocolError(
            f"packet starts with {data[:4].hex(' ').upper()} (expected the header FF FF FD 00)"
        )
    servo_id = data[4]
    if not (servo_id <= MAX_SERVO_ID or servo_id == BROADCAST_ID):
        raise ProtocolError(f"packet id {servo_id} is invalid (expected 0…{MAX_SERVO_ID} or {BROADCAST_ID})")
    length = int.from_bytes(data[5:7], "little")
    if length < 3:
        raise ProtocolError(f"packet LEN {length} is too short (expected at least 3)")
    if len(data) != 7 + length:
        raise ProtocolError(f"packet has {len(data)} bytes but LEN {length} says {7 + length}")
    expected_crc = crc16(data[:-2])
    got_crc = int.from_bytes(data[-2:], "little")
    if got_crc != expected_crc:
        raise ProtocolError(
            f"packet from id {servo_id} has CRC 0x{got_crc:04X} (expected 0x{expected_crc:04X})"
        )
    return _decode_field(servo_id, unstuff(data[7:-2]))


def _plausible_length(buffer: bytearray, at: int, max_length: int) -> int:
    """LEN of the packet whose header is at `at` if its id and LEN are plausible, else -1."""
    servo_id = buffer[at + 4]
    length = buffer[at + 5] | (buffer[at + 6] << 8)
    if not (servo_id <= MAX_SERVO_ID or servo_id == BROADCAST_ID) or not 3 <= length <= max_length:
        return -1
    return length


class StreamParser:
    """Turns a byte stream into packets, resynchronising on the next header after garbage.

    `feed(bytes)` returns the complete packets found so far, in order: `InstructionPacket` /
    `StatusPacket`, or `CorruptPacket` for a plausible header whose CRC (or content) failed. Garbage,
    truncated packets and bad CRCs are skipped byte by byte up to the next header, so a valid packet
    after them is never lost; an incomplete packet is given up as soon as a later, complete and valid
    packet proves it was truncated. It never raises on any input.
    """

    def __init__(self, max_length: int = MAX_LENGTH) -> None:
        self._buffer = bytearray()
        self._max_length = max_length
        self._shared = 0  # leading bytes that were also the tail of the last packet (not garbage)
        self.discarded_bytes = 0

    def feed(self, data: bytes) -> list[Packet | CorruptPacket]:
        self._buffer += data
        found: list[Packet | CorruptPacket] = []
        buffer = self._buffer
        while True:
            start = buffer.find(HEADER)
            if start < 0:
                self._drop(len(buffer) - _partial_header_tail(buffer))
                break
            self._drop(start)
            outcome = self._try_packet(0)
            if outcome is None:  # incomplete: wait, unless a later valid packet proves it truncated
                later = self._later_valid_packet()
                if later is None:
                    break
                self._drop(later)
                continue
            size, item = outcome
            if item is None or isinstance(item, CorruptPacket):
                if item is not None:
                    found.append(item)
                self._drop(1)  # not a packet here: look for the next header from the following byte
                continue
            found.append(item)
            # A packet truncated by 1–3 bytes that the next packet's header happens to complete still passes
            # its CRC (its content is right); its last bytes then also start the next header: keep them.
            shared = _partial_header_tail(buffer[:size])
            del buffer[: size - shared]
            self._shared = shared
        return found

    def _drop(self, count: int) -> None:
        if count > 0:
            del self._buffer[:count]
            self.discarded_bytes += max(0, count - self._shared)
            self._shared = max(0, self._shared - count)

    def _try_packet(self, at: int) -> tuple[int, Packet | CorruptPacket | None] | None:
        """(size, packet) for a header at `at`; packet None = implausible header; None = need more bytes."""
        buffer = self._buffer
        if len(buffer) < at + 7:
            return None
        length = _plausible_length(buffer, at, self._max_length)
        if length < 0:
            return 1, None
        end = at + 7 + length
        if len(buffer) < end:
            return None
        raw = bytes(buffer[at:end])
        servo_id = raw[4]
        crc_expected = crc16(raw[:-2])
        crc_got = int.from_bytes(raw[-2:], "little")
        if crc_got != crc_expected:
            reason = f"CRC 0x{crc_got:04X} (expected 0x{crc_expected:04X})"
            return end - at, CorruptPacket(servo_id, reason, raw)
        try:
            return end - at, _decode_field(servo_id, unstuff(raw[7:-2]))
        except ProtocolError as err:
            return end - at, CorruptPacket(servo_id, str(err), raw)

    def _later_valid_packet(self) -> int | None:
        """Offset of the first later header that starts a complete, CRC-valid packet."""
        buffer = self._buffer
        at = buffer.find(HEADER, 1)
        while at >= 0:
            outcome = self._try_packet(at)
            if outcome is not None and outcome[1] is not None and not isinstance(outcome[1], CorruptPacket):
                return at
            at = buffer.find(HEADER, at + 1)
        return None


def _partial_header_tail(buffer: bytes | bytearray) -> int:
    """How many trailing bytes could be the start of a header (kept for the next feed)."""
    for keep in (3, 2, 1):
        if len(buffer) >= keep and buffer[-keep:] == HEADER[:keep]:
            return keep
    return 0
