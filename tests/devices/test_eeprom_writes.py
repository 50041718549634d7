"""The servo bus writes a servo's EEPROM only where it differs from the config (EEPROM wears out)."""

from __future__ import annotations

from collections.abc import Callable

from avantsatie.clock import ManualClock
from avantsatie.config import Backend
from avantsatie.devices.servos import control_table as ct
from avantsatie.devices.servos.dynamixel import StatusError
from avantsatie.devices.servos.factory import open_servo_bus
from avantsatie.devices.servos.sim import SimServo
from tests.devices.test_servo_bus import JOINTS, configured_sims, custom_sim, servos_config


def record_eeprom_writes(servos: tuple[SimServo, ...]) -> list[tuple[int, int]]:
    """(servo id, address) of every EEPROM write the twin accepts, in order."""
    writes: list[tuple[int, int]] = []

    def recorded(servo: SimServo) -> Callable[[int, bytes], StatusError]:
        real_write = servo.write

        def write(address: int, data: bytes) -> StatusError:
            error = real_write(address, data)
            if address < ct.EEPROM_END and not error:
                writes.append((servo.servo_id, address))
            return error

        return write

    for servo in servos:
        servo.write = recorded(servo)  # type: ignore[method-assign,assignment]
    return writes


async def start_and_close(port: str, clock: ManualClock) -> None:
    config = servos_config(backend=Backend.REAL)
    bus = await open_servo_bus(config, JOINTS, clock, port)
    try:
        await bus.start()
    finally:
        await bus.close()


async def test_eeprom_is_written_once_where_it_differs_and_never_again() -> None:
    clock = ManualClock()
    sim = custom_sim(clock, configured_sims())
    try:
        writes = record_eeprom_writes(sim.servos)
        await start_and_close(sim.port_name, clock)  # fresh servos: factory limits differ from the config
        first = list(writes)
        assert first and len(first) == len(set(first))  # something to set, each register once
        writes.clear()
        await start_and_close(sim.port_name, clock)  # the same servos, already configured
        assert writes == []
        servo = sim.servos[2]  # someone changed one limit with another tool
        limit = ct.MAX_POSITION_LIMIT
        assert not servo.write(limit.address, limit.encode(servo.value(limit) - 10))
        writes.clear()
        await start_and_close(sim.port_name, clock)
        assert writes == [(servo.servo_id, limit.address)]
    finally:
        sim.close()
