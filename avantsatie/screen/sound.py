"""Replay sound: piano-like tones synthesised with NumPy and played with pygame.mixer, or MIDI out.

`make_sound_player(config.sound)` returns a player with `play(note, duration_s)` (returns at once),
`prepare(tones)` (synthesise the tones a game will use, at start-up) and `close()`. The game's
runtime calls `play` at each replay note's start, so the timing lives in the game; when there is
no audio device (mixer init fails) or no MIDI port, the player is silent and says so once in the
log, and the game keeps its timing.
"""

from __future__ import annotations

import asyncio
import logging
import os
import threading
from collections.abc import Callable, Iterable
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from avantsatie.config import SoundConfig

logger = logging.getLogger(__name__)

SAMPLE_RATE_HZ = 44_100
RELEASE_S = 0.12  # the damper: how long a tone takes to die away after its duration
ATTACK_S = 0.004
MAX_PARTIALS = 12
DETUNE = 0.0003  # each of a note's two strings, relative
INHARMONICITY = 0.0004  # string stiffness B: partial k sits at k·f0·sqrt(1 + B·k²)


class SoundPlayer(Protocol):
    def play(self, note: int, duration_s: float) -> None: ...

    def prepare(self, tones: Iterable[tuple[int, float]]) -> None: ...

    def close(self) -> None: ...


def note_frequency_hz(note: int) -> float:
    """Equal temperament, A4 (MIDI 69) = 440 Hz."""
    return 440.0 * 2.0 ** ((note - 69) / 12.0)


def piano_tone(note: int, duration_s: float, sample_rate_hz: int = SAMPLE_RATE_HZ) -> npt.NDArray[np.float32]:
    """A piano-like tone, peak 1.0: stiff-string partials, each decaying faster the higher it is,
    a hammer attack, two slightly detuned strings, and a damper release after `duration_s`."""
    if not duration_s > 0:
        raise ValueError(f"duration_s must be > 0, got {duration_s}")
    f0 = note_frequency_hz(note)
    n = int((duration_s + RELEASE_S) * sample_rate_hz)
    t = np.arange(n, dtype=np.float64) / sample_rate_hz
    ring_s = 1.6 * (261.6 / f0) ** 0.5  # lower strings ring longer
    t32 = t.astype(np.float32)
    wave = np.zeros(n, dtype=np.float32)
    for k in range(1, MAX_PARTIALS + 1):
        fk = k * f0 * np.sqrt(1.0 + INHARMONICITY * k * k)
        if fk >= sample_rate_hz * 0.45:
            break
        amplitude = 1.0 / k**1.1 * (1.0 if k < 7 else 0.6)  # the hammer excites low partials most
        envelope = np.exp((-(k**0.8) / ring_s) * t32)
        # Two strings per note, detuned by ±DETUNE, beat slowly (a warmer sound):
        # sin(ω(1 − d)t) + sin(ω(1 + d)t) = 2 sin(ωt) cos(ωdt). The phase is kept in float64 and wrapped
        # to one turn, so the sines can be taken in float32 (NumPy's vectorised ones, several times faster).
        phase = 2 * np.pi * fk * t
        fast = np.sin(np.mod(phase, 2 * np.pi).astype(np.float32))
        beat = np.cos((DETUNE * phase).astype(np.float32))
        wave += (2 * amplitude) * envelope * fast * beat
    attack = np.clip(t / ATTACK_S, 0.0, 1.0)
    release = np.clip((duration_s + RELEASE_S - t) / RELEASE_S, 0.0, 1.0)
    wave *= attack * release**2
    peak = float(np.max(np.abs(wave)))
    return (wave / peak).astype(np.float32) if peak > 0 else wave.astype(np.float32)


class SilentPlayer:
    """No sound; the game's timing is unaffected. Counts notes so a log or test can see them."""

    def __init__(self, reason: str = "") -> None:
        self.reason = reason
        self.notes_played = 0

    def play(self, note: int, duration_s: float) -> None:
        self.notes_played += 1
        logger.debug("silent note %d for %.2f s", note, duration_s)

    def prepare(self, tones: Iterable[tuple[int, float]]) -> None:
        pass

    def close(self) -> None:
        pass


class SynthPlayer:
    """Synthesised tones through pygame.mixer; tones are made once per (note, duration) and cached."""

    def __init__(self, volume: float, mixer: Any) -> None:
        self.volume = volume
        self.mixer = mixer
        frequency, size, channels = mixer.get_init()
        if abs(size) != 16:
            raise ValueError(f"mixer sample size {size} (expected 16-bit samples)")
        self.sample_rate_hz = frequency
        self.channels = channels
        self._cache: dict[tuple[int, int], Any] = {}
        mixer.set_num_channels(16)

    def sound(self, note: int, duration_s: float) -> Any:
        key = (note, round(duration_s * 100))
        sound = self._cache.get(key)
        if sound is None:
            tone = piano_tone(note, max(0.01, key[1] / 100), self.sample_rate_hz)
            pcm = np.round(tone * (0.9 * 32767)).astype(np.int16)
            if self.channels > 1:
                pcm = np.repeat(pcm[:, None], self.channels, axis=1)
            sound = self.mixer.Sound(buffer=np.ascontiguousarray(pcm).tobytes())
            self._cache[key] = sound
        return sound

    def prepare(self, tones: Iterable[tuple[int, float]]) -> None:
        """Synthesise these (note, duration) tones now (a 2 s tone takes ~25 ms of CPU), so no replay waits.

        Blocking; NumPy releases the GIL, so the app can run it with asyncio.to_thread at start-up.
        """
        for note, duration_s in tones:
            self.sound(note, duration_s)

    def play(self, note: int, duration_s: float) -> None:
        sound = self.sound(note, duration_s)
        sound.set_volume(self.volume)
        sound.play()

    def close(self) -> None:
        self.mixer.stop()
        self.mixer.quit()


Scheduler = Callable[[float, Callable[[], None]], Any]


def _call_later(delay_s: float, fn: Callable[[], None]) -> Any:
    """On the running loop if there is one (the app's), else on a timer thread."""
    try:
        return asyncio.get_running_loop().call_later(delay_s, fn)
    except RuntimeError:
        timer = threading.Timer(delay_s, fn)
        timer.daemon = True
        timer.start()
        return timer


class MidiPlayer:
    """Notes to a MIDI output port: note-on now, note-off after the duration."""

    def __init__(self, port: Any, volume: float, channel: int = 0, schedule: Scheduler = _call_later) -> None:
        import mido

        self._mido = mido
        self.port = port
        self.velocity = max(1, min(127, round(127 * volume)))
        self.channel = channel
        self.schedule = schedule
        self._sounding: dict[int, int] = {}  # note → how many plays hold it

    def play(self, note: int, duration_s: float) -> None:
        if not 0 <= note <= 127:
            raise ValueError(f"note {note} is outside MIDI's range (expected 0..127)")
        self.port.send(self._mido.Message("note_on", note=note, velocity=self.velocity, channel=self.channel))
        self._sounding[note] = self._sounding.get(note, 0) + 1
        self.schedule(max(0.0, duration_s), lambda: self._release(note))

    def prepare(self, tones: Iterable[tuple[int, float]]) -> None:
        pass

    def _release(self, note: int) -> None:
        count = self._sounding.get(note, 0)
        if count <= 0:
            return
        if count == 1:
            del self._sounding[note]
            self._send_off(note)
        else:
            self._sounding[note] = count - 1

    def _send_off(self, note: int) -> None:
        try:
            self.port.send(self._mido.Message("note_off", note=note, velocity=0, channel=self.channel))
        except (OSError, ValueError) as err:
            logger.warning("MIDI output %s: note-off failed: %s", getattr(self.port, "name", "?"), err)

    def close(self) -> None:
        for note in list(self._sounding):
            self._send_off(note)
        self._sounding.clear()
        self.port.close()


def _open_mixer() -> Any:
    """pygame.mixer, initialised for the synth; raises pygame.error when there is no audio device."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    import pygame

    if pygame.mixer.get_init() is None:
        pygame.mixer.init(frequency=SAMPLE_RATE_HZ, size=-16, channels=2, buffer=512)
    return pygame.mixer


def _open_midi_output(name: str) -> Any:
    """The output port named `name` (exact, else the first whose name contains it, case-insensitive)."""
    import mido

    names = mido.get_output_names()
    match = next((n for n in names if n == name), None) or next(
        (n for n in names if name.lower() in n.lower()), None
    )
    if match is None:
        raise OSError(f"no MIDI output port named {name!r} (ports: {', '.join(names) or 'none'})")
    return mido.open_output(match)


def make_sound_player(config: SoundConfig) -> SoundPlayer:
    """The configured player; falls back to a silent one (logged once) when its device is missing."""
    if config.backend == "none":
        return SilentPlayer("sound.backend is none")
    if config.backend == "midi":
        if not config.midi_output_port:
            logger.warning("sound: backend is midi but sound.midi_output_port is empty: replays are silent")
            return SilentPlayer("no MIDI output port configured")
        try:
            port = _open_midi_output(config.midi_output_port)
        except OSError as err:  # rtmidi's errors are OSErrors too (no ALSA sequencer, no JACK)
            logger.warning(
                "sound: MIDI output %r unavailable: %s: replays are silent", config.midi_output_port, err
            )
            return SilentPlayer(f"MIDI output unavailable: {err}")
        logger.info("sound: replays go to MIDI output %s", port.name)
        return MidiPlayer(port, config.volume)
    try:
        mixer = _open_mixer()
    except RuntimeError as err:  # pygame.error (no audio device, no driver) is a RuntimeError
        logger.warning("sound: no audio device (%s): replays are silent but keep their timing", err)
        return SilentPlayer(f"no audio device: {err}")
    return SynthPlayer(config.volume, mixer)
