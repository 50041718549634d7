"""The camera's view for the console: the camera's frames, held only while someone watches, as a
small JPEG with the tracked face boxed, at most `MAX_FPS` pictures a second whatever the clients ask.

`CameraTap` subscribes to the rig's frame fan-out (`rig.frames`; it is called in the grabbing thread):
it keeps a reference to the newest frame (never a copy) only while a console client has asked for a
picture in the last `WATCH_S`, and notes whether frames come (the camera's state for /api/status).
"""

from __future__ import annotations

import asyncio
import datetime as dt
import math
import time

import cv2
import numpy as np

from avantsatie.config import CameraConfig
from avantsatie.devices.camera.faces import EYE_LINE_FRACTION
from avantsatie.devices.camera.feed import CameraFrame
from avantsatie.devices.camera.model import CameraModel
from avantsatie.messages import FaceTarget

MAX_FPS = 2.0
WATCH_S = 3.0  # a client that asked for a picture this recently is watching
WIDTH_PX = 320  # the picture's width (a phone's card)
JPEG_QUALITY = 70


class CameraTap:
    """The camera's frames as the console sees them (a `FrameSubscriber`); the state of the camera."""

    def __init__(self) -> None:
        self.frames = 0
        self.no_frames = 0  # grabs that gave nothing (camera lost or reconnecting)
        self.last_fault: tuple[str, str] | None = None  # (reason, UTC time)
        self.getting_frames: bool | None = None  # None: no grab yet
        self._frame: np.ndarray | None = None
        self._watch_until = -math.inf

    def watch(self) -> None:
        """A client asked for a picture: keep frames for the next WATCH_S."""
        self._watch_until = time.monotonic() + WATCH_S

    @property
    def watched(self) -> bool:
        return time.monotonic() < self._watch_until

    def latest(self) -> np.ndarray | None:
        """The newest frame while watched (None otherwise, or before the first)."""
        return self._frame if self.watched else None

    def __call__(self, frame: CameraFrame | None) -> None:
        """Each delivery, in the grabbing thread (assignments only: atomic for the reader)."""
        if frame is None:
            self.no_frames += 1
            if self.getting_frames is not False:
                self.last_fault = ("no frame from the camera", _utc_now())
            self.getting_frames = False
            self._frame = None
            return
        self.frames += 1
        self.getting_frames = True
        self._frame = frame.bgr if self.watched else None


class Snapshots:
    """JPEG pictures of the tap's frames, encoded off the loop, at most MAX_FPS however many ask."""

    def __init__(self, tap: CameraTap, camera: CameraConfig) -> None:
        self.tap = tap
        self.model = CameraModel.from_config(camera)
        self.face_width_m = camera.face_width_m
        self.encoded = 0
        self._jpeg: bytes | None = None
        self._at = -math.inf
        self._lock = asyncio.Lock()

    async def picture(self, face: FaceTarget | None) -> bytes | None:
        """The newest picture (None while the camera gives no frame); a new one at most every 1/MAX_FPS s."""
        self.tap.watch()
        async with self._lock:  # one encode at a time; the others get its result
            if time.monotonic() - self._at < 1.0 / MAX_FPS:
                return self._jpeg
            frame = self.tap.latest()
            if frame is None:
                return None if self.tap.getting_frames is False else self._jpeg
            box = self.face_box(face) if face is not None and face.visible else None
            self._jpeg = await asyncio.to_thread(encode, frame, box)
            self._at = time.monotonic()
            self.encoded += 1
            return self._jpeg

    def face_box(self, face: FaceTarget) -> tuple[int, int, int, int] | None:
        """The tracked face's box in the frame's pixels (x, y, w, h), from where the tracker put it."""
        uv = self.model.project(face.position_m)
        if uv is None:
            return None
        width = self.model.width_px_at(face.position_m, self.face_width_m)
        u, v = uv
        return (round(u - width / 2), round(v - EYE_LINE_FRACTION * width), round(width), round(width))


def encode(frame: np.ndarray, box: tuple[int, int, int, int] | None) -> bytes:
    """`frame` (BGR) scaled to WIDTH_PX wide, `box` drawn on it, as JPEG bytes."""
    height, width = frame.shape[:2]
    scale = WIDTH_PX / width
    small = cv2.resize(frame, (WIDTH_PX, max(1, round(height * scale))), interpolation=cv2.INTER_AREA)
    if box is not None:
        x, y, w, h = (round(c * scale) for c in box)
        cv2.rectangle(small, (x, y), (x + w, y + h), (60, 220, 60), 2)
    ok, data = cv2.imencode(".jpg", small, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    if not ok:
        raise ValueError("the camera's frame could not be encoded as JPEG")
    return data.tobytes()


def _utc_now() -> str:
    return dt.datetime.now(dt.UTC).isoformat(timespec="seconds")
