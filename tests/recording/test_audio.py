"""The microphone's input code, fed by its twin: a WAV file and generated tones, paced on a fast clock."""

from __future__ import annotations

import itertools
import threading
import wave
from pathlib import Path

import numpy as np

from avantsatie.clock import MonotonicClock
from avantsatie.config import Backend, RecordingConfig
from avantsatie.recording.audio import AudioInput, audio_spec
from avantsatie.recording.encoder import AUDIO_RATE_HZ


def collect(spec_config: RecordingConfig, seconds: float) -> list[tuple[np.ndarray, float]]:
    spec = audio_spec(spec_config)
    assert spec is not None
    blocks: list[tuple[np.ndarray, float]] = []
    enough = threading.Event()

    def sink(samples: np.ndarray, t: float) -> None:
        if enough.is_set():  # what comes after (a file played again from its start) is not this test's
            return
        blocks.append((samples.copy(), t))
        if sum(len(b) for b, _ in blocks) >= seconds * AUDIO_RATE_HZ:
            enough.set()

    microphone = AudioInput(spec, MonotonicClock(speed=50.0), sink)
    try:
        assert enough.wait(timeout=60), "the simulated microphone delivered too little"
    finally:
        microphone.close()
    return blocks


def joined(blocks: list[tuple[np.ndarray, float]]) -> np.ndarray:
    for (a, ta), (_, tb) in itertools.pairwise(blocks):
        assert abs(tb - ta - len(a) / AUDIO_RATE_HZ) < 1e-6  # each block begins where the last ended
    return np.concatenate([b for b, _ in blocks])


def test_no_microphone_unless_one_is_configured() -> None:
    assert audio_spec(RecordingConfig()) is None
    spec = audio_spec(RecordingConfig(audio_device="hw:1,0"))
    assert spec is not None and (spec.url, spec.format, spec.paced) == ("hw:1,0", "alsa", False)


def test_the_twin_plays_a_wav_file_through_the_same_input(tmp_path: Path) -> None:
    rate = 16_000  # another rate than the recording's: resampled to it
    t = np.arange(rate) / rate
    tone = (0.5 * np.sin(2 * np.pi * 300 * t) * (t < 0.5) * 32767).astype("<i2")
    path = tmp_path / "room.wav"
    with wave.open(str(path), "wb") as f:
        f.setnchannels(1)
        f.setsampwidth(2)
        f.setframerate(rate)
        f.writeframes(tone.tobytes())
    config = RecordingConfig(audio_device="default", audio_backend=Backend.SIM, sim_audio_file=str(path))
    sound = joined(collect(config, 0.9))
    level = lambda a, b: float(np.sqrt(np.mean(sound[int(a * AUDIO_RATE_HZ) : int(b * AUDIO_RATE_HZ)] ** 2)))  # noqa: E731
    assert 0.3 < level(0.05, 0.45) < 0.4  # the tone (RMS of 0.5 sin: 0.354), then silence
    assert level(0.55, 0.9) < 0.01


def test_the_twin_without_a_file_plays_a_beep_each_second() -> None:
    config = RecordingConfig(audio_device="default", audio_backend=Backend.SIM)
    sound = joined(collect(config, 2.0))
    loud = np.abs(sound[: 2 * AUDIO_RATE_HZ]) > 0.1
    seconds = np.arange(len(loud)) / AUDIO_RATE_HZ % 1.0
    assert loud[seconds < 0.2].mean() > 0.5 and not loud[seconds > 0.21].any()
