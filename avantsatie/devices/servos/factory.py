"""Opens the servo driver the config asks for: `servos.protocol` picks Dynamixel servos or the Adelino
board; `servos.backend` the real port, or the simulated twin on a pty driven by the same driver code."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, ClassVar, Protocol

from avantsatie.clock import Clock
from avantsatie.config import Backend, FilterConfig, JointConfig, ServosConfig
from avantsatie.devices.servos.adelino_board import AdelinoBoard, board_plan, open_board_link
from avantsatie.devices.servos.adelino_sim import SimAdelinoBoard
from avantsatie.devices.servos.bus import ServoBus, open_link, servo_plan
from avantsatie.devices.servos.serial_link import SimulatedPeer
from avantsatie.devices.servos.sim import SimServoBus
from avantsatie.errors import ConfigError


class FaultCounts(Protocol):
    """One device's fault counters (`ServoFaults` per servo, `BoardFaults` for the board): a frozen dataclass
    whose `serious` faults are those a technician should hear of."""

    __dataclass_fields__: ClassVar[dict[str, Any]]

    @property
    def serious(self) -> int: ...


class ServoDriver(Protocol):
    """Everything the controller, the rig and the app use of a servo driver; `ServoBus` and `AdelinoBoard`
    both satisfy it (`open_servo_bus` returns either as one, so mypy checks both)."""

    port: str
    baud: int
    servo_ids: tuple[int, ...]
    online: bool
    torque_off_unconfirmed: tuple[int, ...]

    @property
    def peer(self) -> SimulatedPeer | None: ...

    @property
    def present_rad(self) -> tuple[float, ...]: ...

    @property
    def faults(self) -> Mapping[int, FaultCounts]: ...

    async def start(self) -> None: ...

    async def write_goals(self, angles_rad: Sequence[float]) -> tuple[float, ...]: ...

    async def run_status_polls(self) -> None: ...

    async def check(self) -> dict[int, str]:
        """Between sessions: the servo ids that did not answer, each with why (empty: all answered)."""
        ...

    async def take_offline(self, reason: str) -> None:
        """A fault outside the device (the posture solver keeps failing): stop the robot as a device fault
        does (safe pose, `on_offline`)."""
        ...

    def torque_off_now(self) -> tuple[int, ...]:
        """Forced exit: safe at once, synchronously; the ids whose safe state was not confirmed."""
        ...

    async def close(self) -> None: ...


async def open_servo_bus(
    servos: ServosConfig,
    joints: Sequence[JointConfig],
    clock: Clock,
    port: str | None = None,
    *,
    on_offline: Callable[[str], None] | None = None,
    on_online: Callable[[str], None] | None = None,
    sim_start_rad: Sequence[float] | None = None,
    park_filter: FilterConfig | None = None,
    control_rate_hz: float = 50.0,
) -> ServoDriver:
    """Open the servo driver (not started: call `start()`).

    `port` selects the real port whatever `servos.backend` says (`run --servo-port`). Without it, backend
    "real" opens `servos.port`; backend "sim" starts the protocol's twin on a pty (resting at
    `sim_start_rad`, default 0 rad) and opens that — the driver then owns it (`.peer`). `park_filter` is
    the motion filter (at the controller's `control_rate_hz`) both drivers bring the robot back through
    when the device comes back within the session (`on_online(detail)` then), and the one the Adelino
    board parks through when it goes offline (default: FilterConfig()).

    Raises:
        ConfigError: a servo model is unsupported, a joint's limits do not fit its servo, an Adelino joint
            has no calibration, or a real port on a sped-up clock (`cli` refuses that first: the backstop of
            docs/design.md §8 ◆ "a real robot is never sped up").
        DeviceError: the serial port cannot be opened (named, with the baud rate).
    """
    real = port is not None or servos.backend == Backend.REAL
    if real and clock.speed != 1.0:
        raise ConfigError(
            [f"--speed: {clock.speed:g} with a real servo bus (expected 1: a real robot is never sped up)"]
        )
    if servos.protocol == "adelino":
        return await open_adelino_board(
            servos,
            joints,
            clock,
            port,
            on_offline=on_offline,
            on_online=on_online,
            sim_start_rad=sim_start_rad,
            park_filter=park_filter,
            control_rate_hz=control_rate_hz,
        )
    servo_plan(servos, joints)
    sim: SimServoBus | None = None
    if port is None and servos.backend == Backend.SIM:
        sim = SimServoBus.from_config(servos, joints, clock, start_rad=sim_start_rad)
        sim.start()
        port = sim.port_name
    elif port is None:
        port = servos.port
    try:
        link = await open_link(port, servos.baud)
    except BaseException:
        if sim is not None:
            sim.close()
        raise
    return ServoBus(
        servos,
        joints,
        clock,
        port,
        link,
        peer=sim,
        on_offline=on_offline,
        on_online=on_online,
        motion_filter=park_filter,
        control_rate_hz=control_rate_hz,
    )


async def open_adelino_board(
    servos: ServosConfig,
    joints: Sequence[JointConfig],
    clock: Clock,
    port: str | None = None,
    *,
    on_offline: Callable[[str], None] | None = None,
    on_online: Callable[[str], None] | None = None,
    sim_start_rad: Sequence[float] | None = None,
    park_filter: FilterConfig | None = None,
    control_rate_hz: float = 50.0,
    virtual_wall: Callable[[], float] | None = None,
) -> AdelinoBoard:
    """`open_servo_bus` for protocol "adelino". `virtual_wall` is for a day in virtual time only (its loop's
    time, with the twin: `AdelinoBoard`'s stall guards then need no wall clock)."""
    if virtual_wall is not None and (port is not None or servos.backend == Backend.REAL):
        raise ConfigError(["virtual time drives the simulated board only, never a real port"])
    calibrations = board_plan(servos, joints)
    sim: SimAdelinoBoard | None = None
    if port is None and servos.backend == Backend.SIM:
        start = None
        if sim_start_rad is not None:
            start = [c.to_pulse_us(a) for c, a in zip(calibrations, sim_start_rad, strict=True)]
        sim = SimAdelinoBoard(calibrations, clock, start_widths=start, twin=servos.adelino.sim)
        sim.start()
        port = sim.port_name
    elif port is None:
        port = servos.port
    board = AdelinoBoard(
        servos,
        joints,
        clock,
        port,
        peer=sim,
        on_offline=on_offline,
        on_online=on_online,
        park_filter=park_filter,
        control_rate_hz=control_rate_hz,
        virtual_wall=virtual_wall,
    )
    try:
        board.attach(await open_board_link(port, servos.baud, board.receive))
    except BaseException:
        if sim is not None:
            sim.close()
        raise
    return board
