"""The serial port under a servo driver: what the Dynamixel bus's link and the Adelino board's share.

`SerialLink` is a pyserial-asyncio protocol that keeps its transport, says whether the port is still
usable (and why not), and closes it in bounded time: a port that does not close is aborted, so every exit
path of a driver ends. Each driver's link adds how it parses what arrives. `connect` opens the port
exclusively, so no second program can drive the same servos; `close_port` is the last step of each
driver's `close()`, after it has made the robot safe: the port, then the simulated device it owns.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Sequence
from typing import Protocol, TypeVar

import serial
import serial_asyncio

from avantsatie.devices.servos.goal_log import GoalRow
from avantsatie.errors import DeviceError

logger = logging.getLogger(__name__)

CLOSE_TIMEOUT_S = 1.0  # wall seconds a port may take to close before it is aborted


class SimulatedPeer(Protocol):
    """The simulated device at the other end of a driver's pty, which the driver owns: what it received (the
    goal log), and its end (closed after the port)."""

    @property
    def goal_log(self) -> Sequence[GoalRow]: ...

    def close(self) -> None: ...


class SerialLink(asyncio.Protocol):
    """One open serial port: its transport, whether it is usable, a bounded close."""

    def __init__(self, port: str) -> None:
        self.port = port
        self._lost = asyncio.get_running_loop().create_future()
        self.transport: asyncio.Transport | None = None
        self.lost_reason: str | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        assert isinstance(transport, asyncio.Transport)
        self.transport = transport

    def connection_lost(self, exc: Exception | None) -> None:
        self.lost_reason = f"{exc}" if exc is not None else "port closed"
        if not self._lost.done():
            self._lost.set_result(None)

    @property
    def alive(self) -> bool:
        return self.transport is not None and self.lost_reason is None and not self.transport.is_closing()

    async def close(self, timeout_s: float) -> None:
        """Close the port, waiting at most `timeout_s` (wall) for it to go; then abort it."""
        if self.transport is None:
            return
        if not self.transport.is_closing():
            self.transport.close()
        try:
            async with asyncio.timeout(timeout_s):
                await asyncio.shield(self._lost)
        except TimeoutError:
            logger.warning("serial port %s did not close within %.2f s; aborting it", self.port, timeout_s)
            self.transport.abort()
            await asyncio.sleep(0)


def open_serial(port: str, baud: int) -> serial.Serial:
    """Blocking open (run in an executor): exclusive, so no second program can share the port."""
    return serial.Serial(port=port, baudrate=baud, timeout=0, write_timeout=0, exclusive=True)


Link = TypeVar("Link", bound=SerialLink)


async def connect(link: Link, baud: int, device: str) -> Link:
    """Open `link.port` at `baud` and attach `link` to it.

    Raises:
        DeviceError: the port cannot be opened (named, with the baud rate), for `device`.
    """
    loop = asyncio.get_running_loop()
    try:
        ser = await loop.run_in_executor(None, open_serial, link.port, baud)
    except (serial.SerialException, OSError, ValueError) as err:
        raise DeviceError(device, f"cannot open serial port {link.port} at {baud} baud: {err}") from None
    transport, _ = await serial_asyncio.connection_for_serial(loop, lambda: link, ser)
    link.transport = transport
    return link


async def close_port(link: SerialLink | None, peer: SimulatedPeer | None, device: str, port: str) -> None:
    """Close the port (within CLOSE_TIMEOUT_S, then aborted), then the device the driver owns, if any."""
    try:
        if link is not None:
            await link.close(timeout_s=CLOSE_TIMEOUT_S)
    finally:
        if peer is not None:
            peer.close()
        logger.info("%s on %s closed", device, port)
