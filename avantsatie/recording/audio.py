"""The microphone: an input FFmpeg reads (an ALSA device; for its twin a WAV file or generated tones),
decoded to mono float samples at the video file's rate by its own thread, each block with its time.

One input code for the real microphone and the simulated one: the twin is another FFmpeg input (a WAV
file, played in a loop, or `lavfi` tones: a 440 Hz beep of 0.2 s each second), paced on the clock as a
device paces itself. A device that fails is logged and retried every second, like the camera.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import av
import numpy as np

from avantsatie.clock import Clock
from avantsatie.config import Backend, RecordingConfig
from avantsatie.recording.encoder import AUDIO_RATE_HZ

logger = logging.getLogger(__name__)

RETRY_S = 1.0
# The twin's generated sound: a 440 Hz beep for the first 0.2 s of every second.
TONES = "aevalsrc=exprs='0.3*sin(2*PI*440*t)*lt(mod(t\\,1)\\,0.2)':s=48000"

Sink = Callable[[np.ndarray, float], None]  # (mono float32 samples, the clock time of the first)


@dataclass(frozen=True, slots=True)
class AudioSpec:
    """An FFmpeg input: what to open, its format, and whether it must be paced (files and generators)."""

    url: str
    format: str | None
    paced: bool

    @property
    def name(self) -> str:
        return "generated tones" if self.format == "lavfi" else self.url


def audio_spec(config: RecordingConfig) -> AudioSpec | None:
    """The configured microphone (or its twin), or None when `audio_device` is ""."""
    if not config.audio_device:
        return None
    if config.audio_backend is Backend.SIM:
        if config.sim_audio_file:
            return AudioSpec(config.sim_audio_file, None, paced=True)
        return AudioSpec(TONES, "lavfi", paced=True)
    return AudioSpec(config.audio_device, "alsa", paced=False)


class AudioInput:
    """Reads `spec` in its own thread and hands every block to `sink` until `close()`."""

    def __init__(self, spec: AudioSpec, clock: Clock, sink: Sink) -> None:
        self.spec = spec
        self.clock = clock
        self.sink = sink
        self.samples = 0
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._read, name=f"microphone {spec.name}", daemon=True)
        self._thread.start()

    def close(self) -> None:
        self._stopping.set()
        self._thread.join(timeout=2.0)

    def _read(self) -> None:
        down_logged = False
        while not self._stopping.is_set():
            try:
                container: Any = av.open(self.spec.url, format=self.spec.format)
            except (OSError, av.FFmpegError) as err:
                if not down_logged:
                    logger.warning("microphone %s: cannot be opened (%s); retrying", self.spec.name, err)
                    down_logged = True
                self._stopping.wait(RETRY_S)
                continue
            down_logged = False
            try:
                self._stream(container)
            except (OSError, av.FFmpegError) as err:
                logger.warning("microphone %s: read failed (%s); reopening", self.spec.name, err)
                self._stopping.wait(RETRY_S)
            finally:
                container.close()

    def _stream(self, container: Any) -> None:
        resampler = av.AudioResampler(format="flt", layout="mono", rate=AUDIO_RATE_HZ)
        origin = self.clock.now()  # paced: the input's sample 0 is now
        played = 0
        for frame in container.decode(audio=0):
            for out in resampler.resample(frame):
                block = out.to_ndarray().reshape(-1).astype(np.float32, copy=False)
                if self.spec.paced:
                    t = origin + played / AUDIO_RATE_HZ
                    ahead_s = (t + len(block) / AUDIO_RATE_HZ - self.clock.now()) / self.clock.speed
                    if ahead_s > 0 and self._stopping.wait(ahead_s):
                        return
                    played += len(block)
                else:  # a device: the block was captured just before it arrived
                    t = self.clock.now() - len(block) / AUDIO_RATE_HZ
                if self._stopping.is_set():
                    return
                self.samples += len(block)
                self.sink(block, t)
        # the input's end (a file): `_read` opens it again, so it plays in a loop
