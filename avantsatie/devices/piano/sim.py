"""A simulated MIDI floor piano, as a mido backend module.

`mido.Backend("avantsatie.devices.piano.sim")` lists and opens it exactly like python-rtmidi's ports,
so `--sim` runs the real piano input code (port lookup by name, the callback thread hand-off, the
unplug/replug polling). The simulated player (or a test) steps on keys with `press()`; each
message is delivered from the caller's thread, as rtmidi delivers from its own.

As unkind as a mat piano: each step on a key and off it chatters (`configure(chatter_bounces=…)`: a press
sends on, then off-on per bounce; a release off, then on-off per bounce, the foot rocking as it lifts),
and `reenumerate()` makes the USB device come back under the same port name between two polls (the old
handles dead, a new device behind the name: `port_identity` tells them apart, as ALSA's client and USB
address do for the real one).
"""

from __future__ import annotations

import threading
from typing import Any

import mido
from mido.ports import BaseInput, BaseOutput

PORT_NAME = "FloorPiano MIDI 1"

_lock = threading.Lock()
_plugged: dict[str, bool] = {PORT_NAME: True}
_generation: dict[str, int] = {PORT_NAME: 0}  # bumped by every re-enumeration
_open_inputs: list[Input] = []
_chatter_bounces = 1


def configure(chatter_bounces: int = 1) -> None:
    """The twin's mat switches: bounces per step on and per step off a key (0: clean switches)."""
    global _chatter_bounces
    with _lock:
        _chatter_bounces = chatter_bounces


def port_identity(name: str) -> object:
    """Which device is behind a port name now (changes when it re-enumerates)."""
    with _lock:
        return _generation.get(name, 0)


def get_devices(**_: Any) -> list[dict[str, Any]]:
    """mido backend hook: the ports that are plugged in now."""
    with _lock:
        return [{"name": n, "is_input": True, "is_output": False} for n, up in _plugged.items() if up]


def plug(name: str = PORT_NAME) -> None:
    """The piano's USB cable goes (back) in: the port is listed again; old handles stay dead."""
    with _lock:
        _plugged[name] = True


def unplug(name: str = PORT_NAME) -> None:
    """The cable is pulled: the port disappears and open handles stop delivering, as with rtmidi."""
    with _lock:
        _plugged[name] = False
        _kill(name)


def reenumerate(name: str = PORT_NAME) -> None:
    """The USB device resets and comes back under the same name at once (inside one poll): the port is
    listed throughout, but the open handles are dead and a new device is behind the name."""
    with _lock:
        _kill(name)
        _generation[name] = _generation.get(name, 0) + 1
        _plugged[name] = True


def _kill(name: str) -> None:  # under the lock
    for port in _open_inputs:
        if port.name == name:
            port.dead = True


def reset() -> None:
    """Back to one plugged piano and no open ports (tests)."""
    global _chatter_bounces
    with _lock:
        _plugged.clear()
        _plugged[PORT_NAME] = True
        _generation.clear()
        _generation[PORT_NAME] = 0
        _open_inputs.clear()
        _chatter_bounces = 1


def send(message: mido.Message, name: str = PORT_NAME) -> bool:
    """Deliver a message to every open handle of the port; False if the port is unplugged."""
    with _lock:
        if not _plugged.get(name, False):
            return False
        targets = [p for p in _open_inputs if p.name == name and not p.dead and not p.closed]
    for port in targets:
        port.deliver(message)
    return True


def press(note: int, velocity: int = 100, channel: int = 1, name: str = PORT_NAME) -> bool:
    """Step on a key (channel 1–16); its switch chatters as configured (on, then off-on per bounce)."""
    on = mido.Message("note_on", note=note, velocity=velocity, channel=channel - 1)
    off = mido.Message("note_on", note=note, velocity=0, channel=channel - 1)
    return _send_all([on] + [off, on] * _bounces(), name)


def release(note: int, channel: int = 1, name: str = PORT_NAME, as_note_off: bool = False) -> bool:
    """Step off a key: note_on with velocity 0 (what most keyboards send) or a note_off; its switch
    chatters as configured (off, then on-off per bounce)."""
    kind = "note_off" if as_note_off else "note_on"
    off = mido.Message(kind, note=note, velocity=0, channel=channel - 1)
    on = mido.Message("note_on", note=note, velocity=64, channel=channel - 1)
    return _send_all([off] + [on, off] * _bounces(), name)


def _bounces() -> int:
    with _lock:
        return _chatter_bounces


def _send_all(messages: list[mido.Message], name: str) -> bool:
    return all([send(m, name) for m in messages])


class Input(BaseInput):
    """An input handle; with a callback, messages go straight to it (like rtmidi's callback thread)."""

    def _open(self, callback: Any = None, virtual: bool = False, **_: Any) -> None:
        if virtual:
            raise OSError("the simulated piano has no virtual ports")
        with _lock:
            if not _plugged.get(self.name, False):
                raise OSError(f"unknown port {self.name!r}")
            _open_inputs.append(self)
        self.dead = False
        self._callback = callback

    @property
    def callback(self) -> Any:
        return self._callback

    @callback.setter
    def callback(self, fn: Any) -> None:
        self._callback = fn

    def deliver(self, message: mido.Message) -> None:
        if self._callback is not None:
            self._callback(message)
        else:
            self._messages.append(message)

    def _receive(self, block: bool = True) -> mido.Message | None:
        return self._messages.popleft() if self._messages else None

    def _close(self) -> None:
        with _lock:
            if self in _open_inputs:
                _open_inputs.remove(self)


class Output(BaseOutput):
    """The piano has no output; opening one is an error as with a real input-only device."""

    def _open(self, **_: Any) -> None:
        raise OSError(f"{self.name!r} is an input-only port")
