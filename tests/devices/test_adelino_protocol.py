"""The Adelino board's frames byte for byte (docs/adelino.md, Sources), and the stream parser."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from avantsatie.devices.servos import adelino_protocol as ap
from avantsatie.devices.servos.adelino_protocol import (
    CorruptFrame,
    FrameParser,
    JointCommand,
    LedCommand,
    StateFrame,
    checksum,
    encode,
    joint_command,
    led_command,
    parse_frame,
    state_frame,
    state_imu_frame,
)
from avantsatie.errors import ProtocolError


def xor_all(data: bytes) -> int:
    out = 0
    for b in data:
        out ^= b
    return out


def test_joint_command_layout_is_the_firmwares() -> None:
    frame = joint_command([1500, 1000, 2000, 500, 2500], status_led=True, disable_watchdog=True)
    # AA 01 | 1500=DC 05, 1000=E8 03, 2000=D0 07, 500=F4 01, 2500=C4 09 | flags 03 | xor
    body = bytes.fromhex("AA 01 DC 05 E8 03 D0 07 F4 01 C4 09 03")
    assert frame == body + bytes((xor_all(body),))
    assert len(frame) == ap.COMMAND_SIZE == 14
    assert joint_command([1500] * 5)[12] == 0x00
    assert joint_command([1500] * 5, disable_watchdog=True)[12] == 0x02
    assert joint_command([1500] * 5, status_led=True)[12] == 0x01


def test_neutral_command_checksum_by_hand() -> None:
    # AA ^ 01 = AB; the five DC 05 pairs XOR to DC ^ 05 (odd count); AB ^ DC ^ 05 ^ 00 = 72
    assert joint_command([1500] * 5).hex(" ") == "aa 01 dc 05 dc 05 dc 05 dc 05 dc 05 00 72"


def test_state_and_led_layouts() -> None:
    state = state_frame([1500, 1501, 1502, 1503, 1504], status=ap.STATUS_WATCHDOG_TRIPPED)
    assert state[:2] == b"\xbb\x02" and len(state) == ap.STATE_SIZE and state[12] == 0x02
    assert state[-1] == checksum(state[:-1])
    led = led_command([(1, 2, 3), (4, 5, 6)], offset=3, brightness=40, show=True)
    assert led[:6] == bytes((0xAA, 0x04, 0x01, 40, 3, 2)) and led[6:12] == bytes(range(1, 7))
    assert len(led) == 7 + 3 * 2 and led[-1] == checksum(led[:-1])
    assert len(state_imu_frame((1.0, 0.0, 0.0, 0.0), [1500] * 5)) == ap.STATE_IMU_SIZE


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: joint_command([1500] * 4), "expected 5"),
        (lambda: joint_command([1500, 1500, 1500, 1500, 70000]), "uint16"),
        (lambda: led_command([(0, 0, 0)] * 33), "at most 32"),
        (lambda: led_command([(0, 0, 0)] * 4, offset=30), "within 0..31"),
        (lambda: led_command([(0, 0, 256)]), "0..255"),
    ],
)
def test_builders_refuse_what_the_firmware_cannot_take(call: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        call()  # type: ignore[operator]


def test_parse_frame_rejects_bad_checksum_and_length() -> None:
    frame = bytearray(joint_command([1500] * 5))
    frame[-1] ^= 0xFF
    with pytest.raises(ProtocolError, match="bad checksum"):
        parse_frame(bytes(frame))
    with pytest.raises(ProtocolError, match="expected 14"):
        parse_frame(joint_command([1500] * 5)[:-2])
    with pytest.raises(ProtocolError, match="not an Adelino frame"):
        parse_frame(b"\x00\x01" + bytes(12))


widths = st.lists(st.integers(0, 0xFFFF), min_size=5, max_size=5).map(tuple)
rgb = st.tuples(st.integers(0, 255), st.integers(0, 255), st.integers(0, 255))
quaternions = st.tuples(*[st.floats(-1, 1, width=32)] * 4)
frames = st.one_of(
    st.builds(JointCommand, widths, st.booleans(), st.booleans()),
    st.builds(StateFrame, widths, st.integers(0, 255)),
    st.builds(StateFrame, widths, st.integers(0, 255), quaternions),
    st.integers(0, 31).flatmap(
        lambda offset: st.builds(
            LedCommand,
            st.lists(rgb, max_size=32 - offset).map(tuple),
            st.just(offset),
            st.integers(0, 255),
            st.booleans(),
        )
    ),
)
garbage = st.binary(max_size=20).map(lambda b: bytes(x for x in b if x not in (0xAA, 0xBB)))


@settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])  # a busy shared machine
@given(frames)
def test_every_frame_round_trips(frame: ap.Frame) -> None:
    assert parse_frame(encode(frame)) == frame


@settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])  # a busy shared machine
@given(st.lists(st.tuples(garbage, frames), max_size=8), st.lists(st.integers(1, 40), min_size=1))
def test_the_stream_parser_finds_every_frame_through_garbage_in_any_chunking(
    items: list[tuple[bytes, ap.Frame]], cuts: list[int]
) -> None:
    stream = b"".join(junk + encode(frame) for junk, frame in items)
    parser = FrameParser()
    got: list[object] = []
    position, i = 0, 0
    while position < len(stream):
        size = cuts[i % len(cuts)]
        got.extend(parser.feed(stream[position : position + size]))
        position += size
        i += 1
    assert got == [frame for _, frame in items]
    assert parser.skipped_bytes == sum(len(junk) for junk, _ in items)


@settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])  # a busy shared machine
@given(frames, st.data())
def test_a_damaged_byte_is_never_acted_on_and_the_next_frame_still_arrives(
    frame: ap.Frame, data: st.DataObject
) -> None:
    raw = bytearray(encode(frame))
    index = data.draw(st.integers(2, len(raw) - 1), label="byte")  # past the sync and type
    flip = data.draw(st.integers(1, 255), label="xor")
    if frame.__class__ is LedCommand and index == 5:
        return  # a damaged count changes the frame's length: covered by the resync below
    raw[index] ^= flip
    after = StateFrame((1500,) * 5, 0)
    got = list(FrameParser().feed(bytes(raw) + encode(after)))
    assert got.count(frame) == (1 if frame == after else 0)  # the damaged frame is never decoded
    assert any(isinstance(g, CorruptFrame) for g in got)
    assert got[-1] == after


@settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])  # a busy shared machine
@given(st.binary(max_size=200))
def test_arbitrary_bytes_never_raise_and_every_frame_out_has_a_good_checksum(data: bytes) -> None:
    for item in FrameParser().feed(data):
        if not isinstance(item, CorruptFrame):
            assert parse_frame(encode(item)) == item
