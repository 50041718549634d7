"""The Adelino board's serial protocol, byte for byte: pure frame builders and a resynchronising parser.

The author's Arduino firmware (docs/adelino.md, Sources), 115200 baud, little-endian, every frame
ending in the XOR of all its preceding bytes:

    PC → board  joint command  AA 01  J1..J5 pulse widths (uint16 µs)  flags  xor        14 bytes
    PC → board  LED command    AA 04  flags brightness offset count  count × RGB  xor   7 + 3·count
    board → PC  state          BB 02  J1..J5 pulse widths (the commanded ones)  status  xor   14 bytes
    board → PC  state + IMU    BB 03  quaternion (4 × float32)  J1..J5 widths  status  xor     30 bytes

Command flags: bit 0 lights the status LED, bit 1 disables the board's 500 ms watchdog (which otherwise
sends every joint to 1500 µs when no valid command arrives for that long). State status: bit 0 the IMU's
data is valid, bit 1 the watchdog has tripped. There is no acknowledgement: the state frames' echo of the
widths is the only sign that a command arrived.

`FrameParser` takes bytes in any chunking and yields whole frames in order; garbage between frames is
skipped, and a frame whose checksum fails comes out as `CorruptFrame` (its first byte is then dropped and
the search resumes at the next one, so a stray sync byte never hides the real frame behind it).
"""

from __future__ import annotations

import struct
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import reduce
from operator import xor

from avantsatie.errors import ProtocolError

BAUD = 115_200
JOINTS = 5
SYNC_COMMAND = 0xAA
SYNC_STATE = 0xBB
TYPE_JOINTS = 0x01
TYPE_STATE = 0x02
TYPE_STATE_IMU = 0x03
TYPE_LED = 0x04

COMMAND_SIZE = 14
STATE_SIZE = 14
STATE_IMU_SIZE = 30
LED_HEADER_SIZE = 6  # sync, type, flags, brightness, offset, count
LED_MATRIX_PIXELS = 32  # the face: an 8 × 4 WS2812B matrix

FLAG_STATUS_LED = 0x01
FLAG_DISABLE_WATCHDOG = 0x02
FLAG_LED_SHOW = 0x01
STATUS_IMU_VALID = 0x01
STATUS_WATCHDOG_TRIPPED = 0x02

PULSE_MIN_US = 500  # the firmware clamps every joint to this range
PULSE_MAX_US = 2500
PULSE_NEUTRAL_US = 1500  # where the watchdog (and a power-up) sends every joint
WATCHDOG_S = 0.5
STATE_PERIOD_S = 0.02  # the board sends a state frame every 20 ms (CONTROL_RATE_HZ = 50)

_WIDTHS = struct.Struct(f"<{JOINTS}H")
_QUATERNION = struct.Struct("<4f")

Widths = tuple[int, ...]
Rgb = tuple[int, int, int]


def checksum(data: bytes | bytearray) -> int:
    """XOR of every byte (the firmware's checksum over all bytes before it)."""
    return reduce(xor, data, 0)


def _sealed(body: bytes) -> bytes:
    return body + bytes((checksum(body),))


def _pack_widths(widths_us: Sequence[int]) -> bytes:
    if len(widths_us) != JOINTS:
        raise ValueError(f"{len(widths_us)} pulse widths (expected {JOINTS}, J1..J5)")
    for width in widths_us:
        if not 0 <= width <= 0xFFFF:
            raise ValueError(f"pulse width {width} µs does not fit a uint16 (expected 0..65535)")
    return _WIDTHS.pack(*widths_us)


@dataclass(frozen=True, slots=True)
class JointCommand:
    """PC → board: the five pulse widths to hold, and the two flags."""

    widths_us: Widths
    status_led: bool = False
    disable_watchdog: bool = False

    @property
    def flags(self) -> int:
        return (FLAG_STATUS_LED if self.status_led else 0) | (
            FLAG_DISABLE_WATCHDOG if self.disable_watchdog else 0
        )


@dataclass(frozen=True, slots=True)
class LedCommand:
    """PC → board: `rgb` written to the matrix from pixel `offset`; shown (pushed to the LEDs) if `show`."""

    rgb: tuple[Rgb, ...]
    offset: int = 0
    brightness: int = 32
    show: bool = True


@dataclass(frozen=True, slots=True)
class StateFrame:
    """Board → PC: the widths the board is commanding now (no position feedback), and its status."""

    widths_us: Widths
    status: int = 0
    quaternion: tuple[float, float, float, float] | None = None

    @property
    def watchdog_tripped(self) -> bool:
        return bool(self.status & STATUS_WATCHDOG_TRIPPED)

    @property
    def imu_valid(self) -> bool:
        return bool(self.status & STATUS_IMU_VALID)


@dataclass(frozen=True, slots=True)
class CorruptFrame:
    """A frame whose checksum failed (`raw` is what was on the wire); it is dropped, never acted on."""

    frame_type: int
    raw: bytes
    reason: str


Frame = JointCommand | LedCommand | StateFrame


# --- builders ------------------------------------------------------------------------------------


def joint_command(
    widths_us: Sequence[int], *, status_led: bool = False, disable_watchdog: bool = False
) -> bytes:
    """`AA 01` + five uint16 LE widths + flags + xor (14 bytes)."""
    flags = JointCommand((), status_led, disable_watchdog).flags
    return _sealed(bytes((SYNC_COMMAND, TYPE_JOINTS)) + _pack_widths(widths_us) + bytes((flags,)))


def led_command(rgb: Sequence[Rgb], *, offset: int = 0, brightness: int = 32, show: bool = True) -> bytes:
    """`AA 04` + flags + brightness + offset + count + RGB × count + xor; at most 32 pixels per frame."""
    if len(rgb) > LED_MATRIX_PIXELS:
        raise ValueError(f"{len(rgb)} pixels (expected at most {LED_MATRIX_PIXELS}, the 8 × 4 matrix)")
    if not 0 <= offset < LED_MATRIX_PIXELS or offset + len(rgb) > LED_MATRIX_PIXELS:
        raise ValueError(
            f"pixels {offset}..{offset + len(rgb) - 1} (expected within 0..{LED_MATRIX_PIXELS - 1})"
        )
    if not 0 <= brightness <= 255:
        raise ValueError(f"brightness {brightness} (expected 0..255)")
    body = bytearray((SYNC_COMMAND, TYPE_LED, FLAG_LED_SHOW if show else 0, brightness, offset, len(rgb)))
    for pixel in rgb:
        if len(pixel) != 3 or not all(0 <= c <= 255 for c in pixel):
            raise ValueError(f"pixel {pixel!r} (expected three channel values 0..255)")
        body += bytes(pixel)
    return _sealed(bytes(body))


def state_frame(widths_us: Sequence[int], status: int = 0) -> bytes:
    """`BB 02` + five uint16 LE widths + status + xor (14 bytes): what the board sends every 20 ms."""
    return _sealed(bytes((SYNC_STATE, TYPE_STATE)) + _pack_widths(widths_us) + bytes((status & 0xFF,)))


def state_imu_frame(
    quaternion: Sequence[float], widths_us: Sequence[int], status: int = STATUS_IMU_VALID
) -> bytes:
    """`BB 03` + quaternion (4 × float32 LE) + widths + status + xor (30 bytes), with the IMU fitted."""
    return _sealed(
        bytes((SYNC_STATE, TYPE_STATE_IMU))
        + _QUATERNION.pack(*quaternion)
        + _pack_widths(widths_us)
        + bytes((status & 0xFF,))
    )


def encode(frame: Frame) -> bytes:
    """The wire bytes of a parsed frame (the inverse of `parse_frame`)."""
    if isinstance(frame, JointCommand):
        return joint_command(
            frame.widths_us, status_led=frame.status_led, disable_watchdog=frame.disable_watchdog
        )
    if isinstance(frame, LedCommand):
        return led_command(frame.rgb, offset=frame.offset, brightness=frame.brightness, show=frame.show)
    if frame.quaternion is not None:
        return state_imu_frame(frame.quaternion, frame.widths_us, frame.status)
    return state_frame(frame.widths_us, frame.status)


# --- parsing -------------------------------------------------------------------------------------


def _frame_size(head: bytes | bytearray) -> int | None:
    """The whole frame's length from its first bytes; 0 if it is no frame; None if more bytes are needed."""
    if len(head) < 2:
        return None
    key = (head[0], head[1])
    if key == (SYNC_COMMAND, TYPE_JOINTS):
        return COMMAND_SIZE
    if key == (SYNC_STATE, TYPE_STATE):
        return STATE_SIZE
    if key == (SYNC_STATE, TYPE_STATE_IMU):
        return STATE_IMU_SIZE
    if key == (SYNC_COMMAND, TYPE_LED):
        if len(head) < LED_HEADER_SIZE:
            return None
        count = head[5]
        return LED_HEADER_SIZE + 3 * count + 1 if count <= LED_MATRIX_PIXELS else 0
    return 0


def _decode(raw: bytes) -> Frame:
    kind = raw[1]
    if raw[0] == SYNC_COMMAND and kind == TYPE_JOINTS:
        flags = raw[12]
        return JointCommand(
            _WIDTHS.unpack_from(raw, 2),
            status_led=bool(flags & FLAG_STATUS_LED),
            disable_watchdog=bool(flags & FLAG_DISABLE_WATCHDOG),
        )
    if raw[0] == SYNC_COMMAND and kind == TYPE_LED:
        count = raw[5]
        rgb = tuple((raw[6 + 3 * i], raw[7 + 3 * i], raw[8 + 3 * i]) for i in range(count))
        return LedCommand(rgb, offset=raw[4], brightness=raw[3], show=bool(raw[2] & FLAG_LED_SHOW))
    if kind == TYPE_STATE:
        return StateFrame(_WIDTHS.unpack_from(raw, 2), raw[12])
    quaternion = _QUATERNION.unpack_from(raw, 2)
    return StateFrame(_WIDTHS.unpack_from(raw, 18), raw[28], quaternion)


def parse_frame(data: bytes) -> Frame:
    """Exactly one whole frame.

    Raises:
        ProtocolError: unknown sync/type, wrong length or a bad checksum.
    """
    size = _frame_size(data)
    if not size:
        raise ProtocolError(
            f"not an Adelino frame: starts {data[:2].hex(' ')} (expected AA 01, AA 04, BB 02, BB 03)"
        )
    if len(data) != size:
        raise ProtocolError(f"frame of {len(data)} bytes (expected {size})")
    if checksum(data[:-1]) != data[-1]:
        raise ProtocolError(f"bad checksum {data[-1]:#04x} (expected {checksum(data[:-1]):#04x})")
    return _decode(data)


class FrameParser:
    """Bytes in, whole frames out; resynchronises on garbage. Feed it what the port reads, in any chunks."""

    def __init__(self) -> None:
        self._buffer = bytearray()
        self.skipped_bytes = 0  # garbage dropped while searching for a frame
        self.corrupt_frames = 0

    def feed(self, data: bytes) -> Iterator[Frame | CorruptFrame]:
        buffer = self._buffer
        buffer += data
        while buffer:
            if buffer[0] not in (SYNC_COMMAND, SYNC_STATE):
                start = next(
                    (i for i, b in enumerate(buffer) if b in (SYNC_COMMAND, SYNC_STATE)), len(buffer)
                )
                self.skipped_bytes += start
                del buffer[:start]
                continue
            size = _frame_size(buffer)
            if size is None:
                return
            if size == 0:
                self.skipped_bytes += 1
                del buffer[:1]
                continue
            if len(buffer) < size:
                return
            raw = bytes(buffer[:size])
            if checksum(raw[:-1]) != raw[-1]:
                self.corrupt_frames += 1
                del buffer[:1]  # the search resumes inside it: this sync byte may have been garbage
                yield CorruptFrame(
                    raw[1], raw, f"bad checksum {raw[-1]:#04x} (expected {checksum(raw[:-1]):#04x})"
                )
                continue
            del buffer[:size]
            yield _decode(raw)
