"""A simulated device's end of a pty pair: the real driver opens `port_name` as its serial port.

Both servo twins serve their port through this (`SimServoBus` on the program's loop, `SimAdelinoBoard` on
a loop of its own thread): the master end is read whenever the loop sees it readable, and what the device
says is written at once, or queued in order until the port drains (a pty's queue is small).

The port's name is a stable link to the pty (as udev's /dev/serial/by-id/… names are), so the cable can be
pulled (`unplug`: the pair closes, the driver's reads fail, the name is gone) and plugged back (`plug`: a
new pair behind the same name). With `on_open`, the master runs in packet mode and every open of the port
by the driver is reported: pyserial flushes the input when it opens a port, which a pty shows its master
as a flush packet — the moment a real USB-serial adapter pulses DTR (and resets an Arduino Uno).
"""

from __future__ import annotations

import asyncio
import contextlib
import fcntl
import logging
import os
import shutil
import struct
import tempfile
import termios
import tty
from collections.abc import Callable
from pathlib import Path

logger = logging.getLogger(__name__)

_TIOCPKT = getattr(termios, "TIOCPKT", 0x5420)
_TIOCPKT_FLUSHREAD = 0x01


class PtyPeer:
    """One pty pair, the device at its master end; `on_data` gets every chunk the driver wrote."""

    def __init__(
        self, device: str, on_data: Callable[[bytes], None], *, on_open: Callable[[], None] | None = None
    ) -> None:
        self._device = device  # for the log and the errors: "the simulated servos", "the simulated board"
        self._on_data = on_data
        self._on_open = on_open
        self._master_fd: int | None = None
        self._slave_fd: int | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._outbox = bytearray()
        self._port_name = ""
        self._folder: Path | None = None  # holds the stable link to the current pty
        self.plugged = False
        self.bytes_sent = 0  # to the driver, written or queued (virtual-time tests wait for them to arrive)

    @property
    def port_name(self) -> str:
        if not self._port_name:
            raise RuntimeError(f"{self._device}: not started (call start() first)")
        return self._port_name

    @property
    def is_open(self) -> bool:
        return self._master_fd is not None

    @property
    def fds(self) -> tuple[int, int]:
        """(master, slave): for a test harness that stalls the port on purpose."""
        if self._master_fd is None or self._slave_fd is None:
            raise RuntimeError(f"{self._device}: not started (call start() first)")
        return self._master_fd, self._slave_fd

    def open(self) -> str:
        """Open the pair; the port's (stable) name. The slave is raw before anyone opens it: no echo, no
        editing."""
        if self._master_fd is None:
            master, slave = os.openpty()
            tty.setraw(slave)
            os.set_blocking(master, False)
            if self._on_open is not None:
                fcntl.ioctl(master, _TIOCPKT, struct.pack("i", 1))
            self._master_fd, self._slave_fd = master, slave
            if self._folder is None:
                self._folder = Path(tempfile.mkdtemp(prefix="avantsatie-port-"))
            link = self._folder / "tty"
            with contextlib.suppress(FileNotFoundError):
                link.unlink()
            link.symlink_to(os.ttyname(slave))
            self._port_name = str(link)
            self.plugged = True
        return self._port_name

    def serve(self, loop: asyncio.AbstractEventLoop) -> None:
        """Read the port on `loop` (from the loop's own thread, or before that loop runs)."""
        assert self._master_fd is not None, "open() first"
        self._loop = loop
        loop.add_reader(self._master_fd, self.read_now)

    def in_flight(self) -> int:
        """Bytes the driver wrote that the device has not read yet (virtual-time tests wait for none)."""
        if self._master_fd is None or self._slave_fd is None:
            return 0
        pending = 0
        for fd, request in ((self._slave_fd, termios.TIOCOUTQ), (self._master_fd, termios.FIONREAD)):
            pending += struct.unpack("i", fcntl.ioctl(fd, request, b"\0\0\0\0"))[0]
        return pending

    def read_now(self) -> None:
        """Hand what the port holds to the device (the loop's reader; also callable to drain it)."""
        if self._master_fd is None:
            return
        try:
            data = os.read(self._master_fd, 4096)
        except BlockingIOError:
            return
        except OSError as err:  # the other end vanished; keep serving whoever opens it next
            logger.debug("%s: pty read: %s", self._device, err)
            return
        if self._on_open is not None:  # packet mode: a control byte first (0: data follows)
            if not data:
                return
            control, data = data[0], data[1:]
            if control:
                if control & _TIOCPKT_FLUSHREAD:
                    self._on_open()
                return
        self._on_data(data)

    def send(self, data: bytes) -> None:
        """Write to the driver: at once, or queued behind what the port has not taken yet."""
        if self._master_fd is None or self._loop is None:
            return
        self.bytes_sent += len(data)
        if self._outbox:
            self._outbox += data
            return
        try:
            written = os.write(self._master_fd, data)
        except BlockingIOError:
            written = 0
        except OSError as err:
            logger.debug("%s: pty write: %s", self._device, err)
            return
        if written < len(data):
            self._outbox += data[written:]
            self._loop.add_writer(self._master_fd, self._flush)

    def _flush(self) -> None:
        assert self._master_fd is not None and self._loop is not None
        try:
            written = os.write(self._master_fd, self._outbox)
        except BlockingIOError:
            return
        del self._outbox[:written]
        if not self._outbox:
            self._loop.remove_writer(self._master_fd)

    def unplug(self) -> None:
        """The cable is pulled (from the serving loop's thread): both ends close, so the driver's port
        fails, and the port's name is gone until `plug()`."""
        loop = self._loop
        self._close_pair()
        if self._folder is not None:
            with contextlib.suppress(FileNotFoundError):
                (self._folder / "tty").unlink()
        self._loop = loop  # `plug` serves the new pair on the same loop
        self.plugged = False

    def plug(self) -> None:
        """The cable goes back in: a new pair behind the same name, served on the same loop."""
        if self._master_fd is not None:
            return
        self.open()
        if self._loop is not None:
            self.serve(self._loop)

    def close(self) -> None:
        """Stop serving and close both ends (from the serving loop's thread); idempotent."""
        self._close_pair()
        self._loop = None
        if self._folder is not None:
            shutil.rmtree(self._folder, ignore_errors=True)
            self._folder = None
        self.plugged = False

    def _close_pair(self) -> None:
        if self._master_fd is None:
            return
        if self._loop is not None and not self._loop.is_closed():
            self._loop.remove_reader(self._master_fd)
            self._loop.remove_writer(self._master_fd)
        os.close(self._master_fd)
        if self._slave_fd is not None:
            os.close(self._slave_fd)
        self._master_fd = self._slave_fd = None
        self._outbox.clear()
