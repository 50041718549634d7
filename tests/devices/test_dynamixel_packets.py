"""Protocol 2.0 packets byte for byte: the e-manual's examples, the SDK's gold vectors, the stuffing rule."""

from __future__ import annotations

import dynamixel_sdk as dxl
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from avantsatie.devices.dynamixel import (
    BROADCAST_ID,
    Instruction,
    InstructionPacket,
    StatusError,
    StatusPacket,
    crc16,
    decode_ping,
    describe_status_error,
    instruction_packet,
    parse_packet,
    ping_packet,
    read_packet,
    reboot_packet,
    status_packet,
    stuff,
    sync_read_packet,
    sync_write_packet,
    unstuff,
    write_packet,
)
from avantsatie.errors import ProtocolError


def hexbytes(text: str) -> bytes:
    return bytes.fromhex(text)


def u32(value: int) -> bytes:
    return value.to_bytes(4, "little")


# The ROBOTIS e-manual, docs/en/dxl/protocol2.md (ROBOTIS-GIT/emanual): instruction and status examples.
MANUAL_VECTORS = [
    (ping_packet(1), "FF FF FD 00 01 03 00 01 19 4E"),
    (ping_packet(BROADCAST_ID), "FF FF FD 00 FE 03 00 01 31 42"),
    (status_packet(1, 0, hexbytes("06 04 26")), "FF FF FD 00 01 07 00 55 00 06 04 26 65 5D"),
    (status_packet(2, 0, hexbytes("06 04 26")), "FF FF FD 00 02 07 00 55 00 06 04 26 6F 6D"),
    (read_packet(1, 132, 4), "FF FF FD 00 01 07 00 02 84 00 04 00 1D 15"),
    (status_packet(1, 0, u32(166)), "FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0"),
    (write_packet(1, 116, u32(512)), "FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89"),
    (status_packet(1, 0), "FF FF FD 00 01 04 00 55 00 A1 0C"),
    (reboot_packet(1), "FF FF FD 00 01 03 00 08 2F 4E"),
    (instruction_packet(1, Instruction.ACTION), "FF FF FD 00 01 03 00 05 02 CE"),
    (
        instruction_packet(1, Instruction.REG_WRITE, hexbytes("68 00") + u32(200)),
        "FF FF FD 00 01 09 00 04 68 00 C8 00 00 00 AE 8E",
    ),
    (sync_read_packet(132, 4, [1, 2]), "FF FF FD 00 FE 09 00 82 84 00 04 00 01 02 CE FA"),
    (status_packet(2, 0, u32(2079)), "FF FF FD 00 02 08 00 55 00 1F 08 00 00 BA BE"),
    (
        sync_write_packet(116, 4, {1: u32(150), 2: u32(170)}),
        "FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00 82 87",
    ),
    (status_packet(1, 0, hexbytes("77 00")), "FF FF FD 00 01 06 00 55 00 77 00 C3 69"),
    (status_packet(2, 0, hexbytes("24")), "FF FF FD 00 02 05 00 55 00 24 8B A9"),
]

# What dynamixel-sdk 4.1.0 put on the wire (docs/dependencies.md).
SDK_VECTORS = [
    (write_packet(1, 116, u32(2048)), "FF FF FD 00 01 09 00 03 74 00 00 08 00 00 42 89"),
    (
        sync_write_packet(116, 4, {i: u32(2048) for i in range(1, 6)}),
        "FF FF FD 00 FE 20 00 83 74 00 04 00 01 00 08 00 00 02 00 08 00 00 03 00 08 00 00 04 00 08 00 00"
        " 05 00 08 00 00 94 A9",
    ),
    (
        sync_write_packet(
            116, 4, dict(zip(range(1, 6), map(u32, (1000, 1500, 2048, 2500, 3000)), strict=True))
        ),
        "FF FF FD 00 FE 20 00 83 74 00 04 00 01 E8 03 00 00 02 DC 05 00 00 03 00 08 00 00 04 C4 09 00 00"
        " 05 B8 0B 00 00 10 C8",
    ),
    (write_packet(1, 64, b"\x01"), "FF FF FD 00 01 06 00 03 40 00 01 DB 66"),
    (sync_read_packet(132, 4, range(1, 6)), "FF FF FD 00 FE 0C 00 82 84 00 04 00 01 02 03 04 05 E6 F1"),
    (status_packet(1, 0, hexbytes("24 04 2C")), "FF FF FD 00 01 07 00 55 00 24 04 2C F1 5F"),
]


@pytest.mark.parametrize(("packet", "expected"), MANUAL_VECTORS + SDK_VECTORS)
def test_packets_match_reference_bytes(packet: bytes, expected: str) -> None:
    assert packet.hex(" ").upper() == expected


@pytest.mark.parametrize(("packet", "expected"), MANUAL_VECTORS + SDK_VECTORS)
def test_reference_packets_parse_back(packet: bytes, expected: str) -> None:
    parsed = parse_packet(hexbytes(expected))
    data = hexbytes(expected)
    if data[7] == Instruction.STATUS:
        assert parsed == StatusPacket(data[4], data[8], data[9:-2])
    else:
        assert parsed == InstructionPacket(data[4], data[7], data[8:-2])


def test_crc_check_value_and_manual_example() -> None:
    assert crc16(b"123456789") == 0xFEE8  # CRC-16/BUYPASS check value
    assert crc16(hexbytes("FF FF FD 00 01 03 00 01")) == 0x4E19


def _crc_bitwise(data: bytes) -> int:
    crc = 0
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300))
def test_crc_matches_bitwise_definition_and_the_sdk(data: bytes) -> None:
    ours = crc16(data)
    assert ours == _crc_bitwise(data)
    assert ours == dxl.PacketHandler(2.0).updateCRC(0, list(data), len(data))
    half = len(data) // 3  # a CRC continued from an earlier one (odd and even splits)
    assert crc16(data[half:], crc16(data[:half])) == ours


# --- stuffing: the manual's rule (the SDK's transmit path drops it, so it is no reference here) -------


@pytest.mark.parametrize(
    ("raw", "stuffed"),
    [
        ("FF FF FD", "FF FF FD FD"),
        ("03 74 00 FF FF FD 00", "03 74 00 FF FF FD FD 00"),
        ("FF FF FD FD", "FF FF FD FD FD"),
        ("FF FF FF FD", "FF FF FF FD FD"),
        ("FF FF FD FF FF FD", "FF FF FD FD FF FF FD FD"),
        ("FF FD FF FF", "FF FD FF FF"),
        ("FF FF FC FD", "FF FF FC FD"),
    ],
)
def test_stuffing_inserts_fd_after_every_ff_ff_fd(raw: str, stuffed: str) -> None:
    assert stuff(hexbytes(raw)).hex(" ").upper() == stuffed
    assert unstuff(hexbytes(stuffed)) == hexbytes(raw)


def test_write_with_ff_ff_fd_in_params_is_stuffed_and_length_counts_it() -> None:
    packet = write_packet(1, 116, hexbytes("FF FF FD 00"))
    body = hexbytes("FF FF FD 00 01 0A 00 03 74 00 FF FF FD FD 00")  # LEN 0x0A: 9 + the stuffed FD
    sdk_crc = dxl.PacketHandler(2.0).updateCRC(0, list(body), len(body))  # CRC over the stuffed bytes
    assert packet == body + sdk_crc.to_bytes(2, "little")
    assert parse_packet(packet) == InstructionPacket(1, Instruction.WRITE, hexbytes("74 00 FF FF FD 00"))


def test_our_stuffing_agrees_with_the_sdk_addstuffing_return_value() -> None:
    """addStuffing() returns the right packet (txPacket just ignores it); compare everything but the CRC."""
    handler = dxl.PacketHandler(2.0)
    params = [0x74, 0x00, 0xFF, 0xFF, 0xFD, 0x00, 0xFF, 0xFF, 0xFD, 0xFD]
    unstuffed = [0xFF, 0xFF, 0xFD, 0x00, 0x01, len(params) + 3, 0x00, Instruction.WRITE, *params, 0, 0]
    sdk = bytes(handler.addStuffing(list(unstuffed)))
    ours = write_packet(1, 116, bytes(params[2:]))
    assert ours[:-2] == sdk[:-2]


def test_status_packet_stuffs_error_byte_and_data() -> None:
    packet = status_packet(3, 0x80, hexbytes("FF FF FD 01"))
    assert packet[5:7] == (4 + 4 + 1).to_bytes(2, "little")  # instruction, error, 4 data, 1 stuffed, CRC
    assert hexbytes("FF FF FD FD 01") in packet
    assert parse_packet(packet) == StatusPacket(3, 0x80, hexbytes("FF FF FD 01"))


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=64).map(lambda b: b.replace(b"\x00", b"\xff")))
def test_stuffing_round_trips_and_leaves_no_header(raw: bytes) -> None:
    stuffed = stuff(raw)
    assert unstuff(stuffed) == raw
    # every FF FF FD in the stuffed field is followed by the stuffed FD, so no header can appear in it
    at = stuffed.find(b"\xff\xff\xfd")
    while at >= 0:
        assert stuffed[at + 3 : at + 4] == b"\xfd"
        at = stuffed.find(b"\xff\xff\xfd", at + 4)


@settings(max_examples=200, deadline=None)
@given(
    servo_id=st.integers(0, 252),
    instruction=st.sampled_from([i for i in Instruction if i != Instruction.STATUS]),
    params=st.binary(max_size=40),
)
def test_instruction_packets_round_trip(servo_id: int, instruction: int, params: bytes) -> None:
    assert parse_packet(instruction_packet(servo_id, instruction, params)) == InstructionPacket(
        servo_id, instruction, params
    )


@settings(max_examples=200, deadline=None)
@given(servo_id=st.integers(0, 252), error=st.integers(0, 255), params=st.binary(max_size=40))
def test_status_packets_round_trip(servo_id: int, error: int, params: bytes) -> None:
    assert parse_packet(status_packet(servo_id, error, params)) == StatusPacket(servo_id, error, params)


# --- errors ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (b"\xff\xff\xfd\x00\x01", "expected at least 10"),
        (hexbytes("FF FF FE 00 01 03 00 01 19 4E"), "expected the header FF FF FD 00"),
        (hexbytes("FF FF FD 00 FF 03 00 01 19 4E"), "id 255 is invalid"),
        (hexbytes("FF FF FD 00 01 02 00 01 19 4E"), "LEN 2 is too short"),
        (hexbytes("FF FF FD 00 01 04 00 01 19 4E"), "LEN 4 says 11"),
        (hexbytes("FF FF FD 00 01 03 00 01 19 4F"), "CRC 0x4F19 (expected 0x4E19)"),
    ],
)
def test_parse_errors_say_what_and_what_was_expected(data: bytes, message: str) -> None:
    with pytest.raises(ProtocolError, match=message.replace("(", r"\(").replace(")", r"\)")):
        parse_packet(data)


def test_status_packet_without_error_byte_is_rejected() -> None:
    body = hexbytes("FF FF FD 00 01 03 00 55")
    with pytest.raises(ProtocolError, match="no error byte"):
        parse_packet(body + crc16(body).to_bytes(2, "little"))


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: ping_packet(253), "servo id 253 is out of range"),
        (lambda: read_packet(BROADCAST_ID, 132, 4), "servo id 254 is out of range"),
        (lambda: write_packet(1, 70000, b"\x00"), "address 70000 does not fit"),
        (lambda: write_packet(1, 64, b""), "write data is empty"),
        (lambda: sync_write_packet(116, 4, {1: b"\x00\x00"}), "has 2 bytes \\(expected 4\\)"),
        (lambda: sync_write_packet(116, 4, {}), "no servos"),
        (lambda: sync_read_packet(132, 4, [1, 1]), "lists a servo twice"),
        (lambda: status_packet(BROADCAST_ID, 0), "out of range"),
        (lambda: instruction_packet(1, 0x55), "is not an instruction"),
        (lambda: write_packet(1, 116, bytes(1100)), "too long"),
    ],
)
def test_builders_reject_bad_input(build: object, message: str) -> None:
    with pytest.raises(ProtocolError, match=message):
        build()  # type: ignore[operator]


def test_status_error_byte_decodes_number_and_alert() -> None:
    status = StatusPacket(1, 0x80 | StatusError.DATA_LIMIT)
    assert status.alert and status.error_number == StatusError.DATA_LIMIT
    text = describe_status_error(status.error)
    assert text.startswith("data limit error") and "alert" in text and "Hardware Error Status" in text
    assert describe_status_error(0) == "no error"
    assert not StatusPacket(1, StatusError.CRC).alert
    assert "unknown error number 9" in describe_status_error(9)


def test_decode_ping_reads_model_and_firmware() -> None:
    assert decode_ping(StatusPacket(1, 0, hexbytes("06 04 26"))) == (1030, 38)
    with pytest.raises(ProtocolError, match="expected 3"):
        decode_ping(StatusPacket(1, 0, b"\x06"))
