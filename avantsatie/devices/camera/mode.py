"""What a camera really gives (size, fps, pixel format), read back once it is open, and what is wrong with it.

A webcam need not honour what was asked: a USB-2 camera serves 1280×720 as YUYV at 5–10 fps unless MJPG is
asked for, and many offer 640×480 (4:3) where 16:9 was asked. The tracker then uses the frame as it is
(its own size, the configured horizontal field of view: a webcam's sensor is 4:3 and its 16:9 modes crop
the top and bottom), never a stretched one.
"""

from __future__ import annotations

from dataclasses import dataclass

from avantsatie.config import CameraConfig

MIN_FPS = 20.0  # below this a walking player's face moves too far between frames to follow well
WANTED_FOURCC = "MJPG"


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
