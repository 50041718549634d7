"""Picks the piano's mido backend by config: python-rtmidi for the real floor piano, or its simulated twin."""

from __future__ import annotations

from collections.abc import Callable

import mido

from avantsatie.clock import Clock
from avantsatie.config import Backend, PianoConfig
from avantsatie.devices.piano.midi import PianoInput
from avantsatie.messages import NoteEvent

REAL_BACKEND = "mido.backends.rtmidi"
SIM_BACKEND = "avantsatie.devices.piano.sim"


def mido_backend(backend: Backend | str) -> mido.Backend:
    """The mido backend for a config backend name, or a module path (tests)."""
    names: dict[Backend | str, str] = {Backend.REAL: REAL_BACKEND, Backend.SIM: SIM_BACKEND}
    name = names.get(backend, str(backend))
    return mido.Backend(name, load=True, use_environ=False)


def open_piano(
    config: PianoConfig,
    clock: Clock,
    on_note: Callable[[NoteEvent], None],
    on_status: Callable[[bool, str], None],
) -> PianoInput:
    """The piano input on the backend the config names."""
    return PianoInput(config, clock, on_note, on_status, mido_backend(config.backend))
