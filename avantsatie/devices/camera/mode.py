"""What a camera really gives (size, fps, pixel format), read back once it is open, and what is wrong with it.

A webcam need not honour what was asked: a USB-2 camera serves 1280×720 as YUYV at 5–10 fps unless MJPG is
asked for, and many offer 640×480 (4:3) where 16:9 was asked. The tracker then uses the frame as it is
(its own size, the configured horizontal field of view: a webcam's sensor is 4:3 and its 16:9 modes crop
the top and bottom), never a stretched one.

`negotiate(capture, config, name)` is that exchange, on anything with OpenCV's `VideoCapture.set`/`get`:
ask (MJPG first, size, rate, exposure), read back what the device took, log it and what is wrong with it.
The real webcam (opencv.py) runs it on its `cv2.VideoCapture`; the simulated one (sim.py) on its own
device's properties, so both say and use what they give through the same code.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Protocol

import cv2

from avantsatie.config import CameraConfig

logger = logging.getLogger(__name__)

MIN_FPS = 20.0  # below this a walking player's face moves too far between frames to follow well
WANTED_FOURCC = "MJPG"
# OpenCV's V4L2 backend takes V4L2's own values for auto exposure (1 manual, 3 aperture priority); older
# builds took 0.25 and 0.75. Both are tried, and what the camera reports is logged.
AUTO_EXPOSURE_VALUES = {True: (3.0, 0.75), False: (1.0, 0.25)}


class Capture(Protocol):
    """The part of `cv2.VideoCapture` the negotiation uses: properties asked and read back."""

    def set(self, prop: int, value: float, /) -> bool: ...

    def get(self, prop: int, /) -> float: ...


@dataclass(frozen=True, slots=True)
class CameraMode:
    """The size, rate and pixel format a camera delivers."""

    width_px: int
    height_px: int
    fps: float
    fourcc: str

    def describe(self) -> str:
        return f"{self.width_px}×{self.height_px} {self.fourcc or '?'} at {self.fps:.0f} fps"


def fourcc_text(code: float) -> str:
    """OpenCV's CAP_PROP_FOURCC (a number) as its four letters ('' when the backend does not say)."""
    value = int(code)
    text = "".join(chr((value >> (8 * i)) & 0xFF) for i in range(4))
    return text if value and text.isprintable() else ""


def mode_warnings(config: CameraConfig, mode: CameraMode) -> list[str]:
    """What a technician should hear about the mode the camera gave (empty: as asked)."""
    out = []
    if (mode.width_px, mode.height_px) != (config.width, config.height):
        out.append(
            f"gives {mode.width_px}×{mode.height_px}, not the {config.width}×{config.height} asked: the"
            " tracker uses the frames as they are (aspect kept, the configured horizontal field of view)"
        )
    if mode.fps and mode.fps < MIN_FPS:
        out.append(
            f"gives {mode.fps:.0f} fps (expected at least {MIN_FPS:.0f}: a walking player's face moves too"
            " far between frames; a USB-2 camera needs MJPG for 720p at 30 fps)"
        )
    if mode.fourcc and mode.fourcc != WANTED_FOURCC:
        out.append(
            f"sends {mode.fourcc}, not the {WANTED_FOURCC} asked (uncompressed frames are slow on USB 2)"
        )
    return out


def ask(capture: Capture, config: CameraConfig) -> None:
    """MJPG first (a USB-2 camera gives its full rate only compressed), then size, rate, exposure."""
    capture.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter.fourcc(*WANTED_FOURCC))
    capture.set(cv2.CAP_PROP_FRAME_WIDTH, config.width)
    capture.set(cv2.CAP_PROP_FRAME_HEIGHT, config.height)
    capture.set(cv2.CAP_PROP_FPS, config.fps)
    capture.set(cv2.CAP_PROP_BUFFERSIZE, 1)
    auto = config.auto_exposure
    for value in AUTO_EXPOSURE_VALUES[auto]:
        if (
            capture.set(cv2.CAP_PROP_AUTO_EXPOSURE, value)
            and capture.get(cv2.CAP_PROP_AUTO_EXPOSURE) == value
        ):
            break
    if not auto and config.exposure is not None:
        capture.set(cv2.CAP_PROP_EXPOSURE, config.exposure)


def read_back(capture: Capture) -> CameraMode:
    """What the device really gives, as it reports it."""
    return CameraMode(
        int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)),
        int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT)),
        float(capture.get(cv2.CAP_PROP_FPS)),
        fourcc_text(capture.get(cv2.CAP_PROP_FOURCC)),
    )


def negotiate(capture: Capture, config: CameraConfig, name: str) -> CameraMode:
    """Ask a camera (device `name`, for the log) for the configured mode and read back what it gives;
    logged, with a warning for each thing that is not as asked."""
    ask(capture, config)
    logger.info(
        "camera %s: auto exposure %s (the camera reports %g), exposure %g",
        name,
        "on" if config.auto_exposure else "off",
        capture.get(cv2.CAP_PROP_AUTO_EXPOSURE),
        capture.get(cv2.CAP_PROP_EXPOSURE),
    )
    mode = read_back(capture)
    logger.info("camera %s: gives %s", name, mode.describe())
    for warning in mode_warnings(config, mode):
        logger.warning("camera %s: %s", name, warning)
    return mode
