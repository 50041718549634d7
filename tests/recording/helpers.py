"""Decoding what the recorder wrote (PyAV), for the tests."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import av
import numpy as np


def decoded_frames(path: Path) -> list[tuple[float, np.ndarray]]:
    """Every video frame of the file: its time (s) and its BGR picture."""
    container: Any = av.open(str(path))
    try:
        return [(float(f.time), f.to_ndarray(format="bgr24")) for f in container.decode(video=0)]
    finally:
        container.close()


def decoded_sound(path: Path) -> tuple[float, np.ndarray]:
    """The sound track as mono float samples at its rate: (start time s, samples)."""
    container: Any = av.open(str(path))
    try:
        blocks, start = [], None
        resampler = av.AudioResampler(format="flt", layout="mono", rate=48_000)
        for frame in container.decode(audio=0):
            if start is None:
                start = float(frame.time)
            for out in resampler.resample(frame):
                blocks.append(out.to_ndarray().reshape(-1))
        return (start or 0.0), np.concatenate(blocks)
    finally:
        container.close()
