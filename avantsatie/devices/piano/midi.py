"""The floor piano: MIDI input through mido, re-opened by name after an unplug.

The backend is a mido Backend, chosen by factory.py: python-rtmidi for the real piano, the simulated
piano (sim.py) in simulation, or any test module, so both run this same code. rtmidi calls back from its own
thread; each note is stamped there, on the shared clock, as it arrives (a busy loop may drain it
milliseconds later, which must not move the guess), then crosses into the loop with
`call_soon_threadsafe` and is queued, never dropped. rtmidi gives no disconnect signal, so the port
list is polled; a device that re-enumerates inside one poll (a USB reset: the same name, a new device,
the old handle dead) is told apart by `port_identity` — for ALSA, the sequencer client behind the name
and its card's USB address (bus/device number, new on every enumeration) — and re-opened.
"""

from __future__ import annotations

import asyncio
import logging
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mido

from avantsatie.clock import Clock
from avantsatie.config import PianoConfig
from avantsatie.messages import NoteEvent

logger = logging.getLogger(__name__)


def to_note_event(message: mido.Message, t: float) -> NoteEvent | None:
    """A NoteEvent for note messages (velocity 0 is a release), None for anything else."""
    if message.type == "note_on":
        return NoteEvent(message.note, message.velocity, message.channel + 1, message.velocity > 0, t)
    if message.type == "note_off":
        return NoteEvent(message.note, message.velocity, message.channel + 1, False, t)
    return None


def find_port(names: list[str], pattern: str) -> str | None:
    """The first input port whose name contains `pattern` (case-insensitive; a regex is accepted)."""
    try:
        regex = re.compile(pattern, re.IGNORECASE)
    except re.error:
        regex = re.compile(re.escape(pattern), re.IGNORECASE)
    return next((n for n in names if regex.search(n)), None)


_ALSA_CLIENT = re.compile(r"(\d+):\d+$")  # rtmidi's port names end in "client:port"
_SEQ_CLIENT = re.compile(r"^Client\s+(\d+)\s*:(.*)$")
_CARD = re.compile(r"card[=: ]*(\d+)", re.IGNORECASE)
_FIRST_CARD_CLIENT, _CLIENTS_PER_CARD = 16, 4  # ALSA numbers each sound card's sequencer clients so


def alsa_port_identity(name: str, proc: Path = Path("/proc/asound")) -> object:
    """Which device is behind an rtmidi port name on ALSA: (client, card, USB bus/device) — the device
    number is new on every USB enumeration; None where the system does not say (then the name alone)."""
    match = _ALSA_CLIENT.search(name)
    if match is None:
        return None
    client = int(match.group(1))
    try:
        lines = (proc / "seq" / "clients").read_text().splitlines()
    except OSError:
        return None
    header = next(
        (m.group(2) for line in lines if (m := _SEQ_CLIENT.match(line)) and int(m.group(1)) == client), None
    )
    if header is None:
        return None
    card_match = _CARD.search(header)
    if card_match is not None:
        card = int(card_match.group(1))
    elif client >= _FIRST_CARD_CLIENT:
        card = (client - _FIRST_CARD_CLIENT) // _CLIENTS_PER_CARD
    else:
        return (client,)
    try:
        usb = (proc / f"card{card}" / "usbbus").read_text().strip()
    except OSError:
        usb = ""
    return (client, card, usb)


def _no_identity(name: str) -> object:
    return None


class PianoInput:
    """Owns the MIDI input port. `run()` delivers every note to `on_note` and connection changes
    to `on_status(connected, detail)`; it never returns on its own (cancel it)."""

    def __init__(
        self,
        config: PianoConfig,
        clock: Clock,
        on_note: Callable[[NoteEvent], None],
        on_status: Callable[[bool, str], None],
        backend: mido.Backend,
        port_identity: Callable[[str], object] = _no_identity,
    ) -> None:
        self.config = config
        self.clock = clock
        self.on_note = on_note
        self.on_status = on_status
        self.backend = backend
        self.port_identity = port_identity
        self.port_name: str | None = None
        self._identity: object = None  # the device behind port_name when it was opened
        self.connected = False
        self._reported: bool | None = None  # the last state told to on_status
        self._port: Any = None
        self._queue: asyncio.Queue[NoteEvent] = asyncio.Queue()

    def _input_names(self) -> list[str]:
        try:
            return list(self.backend.get_input_names())
        except OSError as err:  # rtmidi raises RtMidiError (an OSError) when there is no MIDI system
            logger.debug("piano: cannot list MIDI inputs: %s", err)
            return []

    def _open(self, name: str, loop: asyncio.AbstractEventLoop) -> None:
        def callback(message: mido.Message) -> None:  # runs in the backend's thread
            event = to_note_event(message, self.clock.now())  # when it arrived, not when it is drained
            if event is not None:
                loop.call_soon_threadsafe(self._queue.put_nowait, event)

        self._identity = self.port_identity(name)
        self._port = self.backend.open_input(name, callback=callback)
        self.port_name = name

    def _close(self) -> None:
        if self._port is not None:
            try:
                self._port.close()
            except OSError as err:
                logger.warning("piano: closing %s failed: %s", self.port_name, err)
            self._port = None

    def _set_connected(self, connected: bool, detail: str) -> None:
        self.connected = connected
        if connected != self._reported:
            self._reported = connected
            (logger.info if connected else logger.warning)("piano: %s", detail)
            self.on_status(connected, detail)

    async def run(self) -> None:
        loop = asyncio.get_running_loop()
        drain = asyncio.create_task(self._drain(), name="piano-drain")
        poll_s = self.config.reconnect_poll_s
        try:
            while True:
                names = await asyncio.to_thread(self._input_names)
                if self._port is not None and self.port_name not in names:
                    self._close()
                    self._set_connected(False, f"{self.port_name} was unplugged; waiting for it to come back")
                elif self._port is not None and self._re_enumerated():
                    self._close()
                    self._set_connected(False, f"{self.port_name} re-enumerated (a USB reset); re-opening it")
                if self._port is None:
                    name = find_port(names, self.config.port_pattern)
                    if name is None:
                        inputs = ", ".join(names) or "none"
                        self._set_connected(
                            False, f"no MIDI input matches {self.config.port_pattern!r} (inputs: {inputs})"
                        )
                    else:
                        try:
                            self._open(name, loop)
                            self._set_connected(True, f"connected to {name}")
                        except OSError as err:
                            self._set_connected(False, f"cannot open {name}: {err}")
                await asyncio.sleep(poll_s)  # wall time: the USB bus does not speed up with --speed
        finally:
            self._close()
            drain.cancel()
            await asyncio.gather(drain, return_exceptions=True)
            while not self._queue.empty():  # nothing that arrived is lost
                self.on_note(self._queue.get_nowait())

    def _re_enumerated(self) -> bool:
        """Whether another device is behind the open port's name now (the open handle is dead)."""
        assert self.port_name is not None
        now = self.port_identity(self.port_name)
        return now is not None and self._identity is not None and now != self._identity

    async def _drain(self) -> None:
        while True:
            self.on_note(await self._queue.get())
