"""The real webcam: a device index or path, or a video file, read by its own capture thread.

A device (an index, /dev/video2, or a stable /dev/v4l/by-id/… name, which survives two cameras swapping
their indices) is opened through V4L2 and asked for MJPG at the configured size and fps, with the
configured exposure (`auto_exposure`, or a fixed `exposure`); what it really gives is read back, logged
and kept as `mode` (`negotiate` in mode.py, which the simulated camera runs too). Frames are passed on
as they are, never stretched to the configured size.
"""

from __future__ import annotations

import logging
import os
import stat
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from avantsatie.config import CameraConfig
from avantsatie.devices.camera.mode import CameraMode, negotiate, read_back

logger = logging.getLogger(__name__)

RECONNECT_S = 1.0  # how long the capture thread waits before it tries to open the camera again


def device_kind(device: int | str) -> str:
    """ "index", "device" (a path to a video device, present or not yet plugged) or "file"."""
    if isinstance(device, int) or device.isdigit():
        return "index"
    path = Path(device)
    if str(path).startswith("/dev/"):
        return "device"
    try:
        return "device" if stat.S_ISCHR(os.stat(path).st_mode) else "file"
    except OSError:
        return "file"


class OpenCVCamera:
    """A webcam (device index) or a video file, read by its own capture thread.

    The thread is the only owner of the `cv2.VideoCapture`: it reads continuously and keeps just
    the newest frame, so a slow consumer never sees stale frames. When the camera disappears
    (open or read fails) it logs the reason, waits and reopens it; a video file is reopened at its
    end, so it plays in a loop, paced at `fps` times `speed` (a webcam paces itself). Frames keep
    the size the camera gives (`mode`); the tracker models the frame it gets.
    `open_capture(source, api)` makes the `cv2.VideoCapture` (a test passes a stand-in).
    """

    def __init__(
        self,
        config: CameraConfig,
        *,
        speed: float = 1.0,
        reconnect_s: float = RECONNECT_S,
        open_capture: Callable[[Any, int], Any] = cv2.VideoCapture,
    ) -> None:
        if not speed > 0:
            raise ValueError(f"speed must be > 0, got {speed}")
        self.config = config
        self.device = config.device
        self.size = (config.width, config.height)
        self.fps = config.fps
        self.kind = device_kind(config.device)
        self.is_file = self.kind == "file"
        self.mode: CameraMode | None = None  # what the camera gives, once open
        self._open_capture = open_capture
        self._speed = speed
        self._reconnect_s = reconnect_s
        self._frame: np.ndarray | None = None
        self._fresh = False
        self._connected = False
        self._down_logged = False
        self._stopping = threading.Event()
        self._changed = threading.Condition()
        self._thread = threading.Thread(target=self._capture, name=f"camera {self.device}", daemon=True)
        self._thread.start()

    @property
    def connected(self) -> bool:
        """Whether the capture thread is delivering frames right now."""
        return self._connected

    def grab(self, timeout_s: float | None = None) -> np.ndarray | None:
        """The newest frame not yet grabbed, waiting up to `timeout_s` (two frame periods) for it.

        None when no new frame arrived in time: the camera is gone or reconnecting.
        """
        wait_s = 2.0 / self.fps if timeout_s is None else timeout_s
        with self._changed:
            if not self._fresh:
                self._changed.wait_for(lambda: self._fresh or self._stopping.is_set(), timeout=wait_s)
            if not self._fresh:
                return None
            self._fresh = False
            return self._frame

    def close(self) -> None:
        """Stop the capture thread, which releases the camera."""
        self._stopping.set()
        with self._changed:
            self._changed.notify_all()
        self._thread.join(timeout=2.0)
        if self._thread.is_alive():
            logger.warning("camera %s: capture thread did not stop within 2 s (a read is stuck)", self.device)

    def __enter__(self) -> OpenCVCamera:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _open(self) -> Any:
        if self.is_file:
            if not Path(str(self.device)).is_file():
                self._report_down("video file not found")
                return None
            capture = self._open_capture(str(self.device), cv2.CAP_ANY)
        else:
            if self.kind == "device" and not os.path.exists(str(self.device)):
                self._report_down("no such device (unplugged?)")
                return None
            source = int(self.device) if self.kind == "index" else str(self.device)
            capture = self._open_capture(source, cv2.CAP_V4L2)
        if not capture.isOpened():
            capture.release()
            self._report_down("cannot be opened (unplugged, busy, or not a camera)")
            return None
        if self.is_file:  # a file gives what it holds: nothing to ask
            self.mode = read_back(capture)
            logger.info("camera %s: gives %s", self.device, self.mode.describe())
        else:
            self.mode = negotiate(capture, self.config, str(self.device))
        return capture

    def _report_down(self, reason: str) -> None:
        if not self._down_logged:
            logger.warning("camera %s: %s; retrying every %.1f s", self.device, reason, self._reconnect_s)
            self._down_logged = True
        self._connected = False

    def _capture(self) -> None:
        while not self._stopping.is_set():
            capture = self._open()
            if capture is None:
                self._stopping.wait(self._reconnect_s)
                continue
            logger.info("camera %s: opened", self.device)
            self._down_logged = False
            period_s = 1.0 / (self.fps * self._speed)
            next_s = time.monotonic()
            try:
                while not self._stopping.is_set():
                    ok, frame = capture.read()
                    if not ok or frame is None:
                        if self.is_file:
                            logger.info("camera %s: end of video file, playing it again", self.device)
                        else:
                            self._report_down("read failed (camera disconnected?)")
                            self._stopping.wait(self._reconnect_s)
                        break
                    if frame.ndim == 2:
                        frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
                    with self._changed:
                        self._frame, self._fresh, self._connected = frame, True, True
                        self._changed.notify_all()
                    if self.is_file:
                        next_s += period_s
                        self._stopping.wait(max(0.0, next_s - time.monotonic()))
            finally:
                capture.release()
