"""The session recorder: camera frames and sound in, one video file and `video_frames.csv` out, written by
its own thread so that the event loop (and the face tracker's worker) never waits for the encoder or
the disk.

`frame()` and `sound()` only queue (a full queue drops the frame and counts it: the capture is never
held up). A writer that falls behind (more than `THIN_BEHIND_S` of frames waiting: the CPU is short)
encodes at most `THIN_FPS` frames a second of session time until it catches up, counting the others as
`thinned`: it gives the CPU back rather than filling its queue. The thread opens the file at the first
frame's size — what the camera gives, whatever was asked — and encodes each frame at its session time,
one `frame,t_s` row per frame of the file in the CSV (the black lead frame at 0 s included, when the
camera's first frame came later). Every second it checks the disk: below `min_free_mb` it stops the
recording first (one log line; the file stays playable, the session goes on), as it does when a write
fails (a full disk, a removed drive).
"""

from __future__ import annotations

import csv
import logging
import math
import queue
import shutil
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import av
import cv2
import numpy as np

from avantsatie.config import RecordingConfig
from avantsatie.recording.encoder import VideoFile, video_name

logger = logging.getLogger(__name__)

FRAMES_FILE = "video_frames.csv"
QUEUE_S = 2.0  # frames waiting for the encoder, in seconds of camera time, before new ones are dropped
THIN_BEHIND_S = 0.5  # this much waiting, in seconds of camera time: the writer is behind…
THIN_FPS = 12.0  # …and encodes at most this many frames a session second (≥ 10) until it catches up
DISK_CHECK_S = 1.0  # session seconds between free-space checks
_STOP = None


def thinned(waiting: int, behind_at: float, t_s: float, due_s: float) -> tuple[bool, float]:
    """Whether the writer skips the frame of `t_s` — `waiting` items are queued behind it; from `behind_at`
    on it is behind, and keeps a frame only once `due_s` has come — and the next frame's due time (one
    THIN_FPS period on, with at most one period of credit)."""
    step_s = 1.0 / THIN_FPS
    if waiting >= behind_at and t_s < due_s - 1e-9:
        return True, due_s
    return False, max(due_s, t_s - step_s) + step_s


def free_bytes(path: Path) -> int:
    """Free space on the disk holding `path`."""
    return shutil.disk_usage(path).free


@dataclass(frozen=True, slots=True)
class RecordingSummary:
    """What a session's recording holds (the `recording` event): frames, drops, and why it stopped early."""

    file: str | None
    frames: int
    dropped: int  # the queue was full
    thinned: int  # the writer was behind
    size_px: tuple[int, int] | None
    duration_s: float
    sound: bool
    stopped: str | None  # None: recorded to the session's end

    def as_event(self) -> dict[str, Any]:
        return {
            "file": self.file,
            "frames": self.frames,
            "dropped": self.dropped,
            "thinned": self.thinned,
            "size_px": list(self.size_px) if self.size_px else None,
            "duration_s": round(self.duration_s, 3),
            "sound": self.sound,
            "stopped": self.stopped,
        }


class SessionRecorder:
    """Owns one session's video file, its frames CSV and the thread that writes both."""

    def __init__(
        self,
        folder: Path,
        config: RecordingConfig,
        fps: float,
        *,
        sound: bool = False,
        expected_size: tuple[int, int] | None = None,
        disk_free: Callable[[Path], int] = free_bytes,
        queue_s: float = QUEUE_S,
        behind_s: float = THIN_BEHIND_S,
    ) -> None:
        self.folder = folder
        self.config = config
        self.fps = fps
        self.sound_wanted = sound
        self.expected_size = expected_size
        self.path = folder / video_name(config.codec)
        self.dropped = 0
        self.thinned = 0
        self._behind_at: float = max(2, round(fps * behind_s)) if math.isfinite(behind_s) else math.inf
        self._due_s = -math.inf
        self.stopped: str | None = None
        self._disk_free = disk_free
        self._queue: queue.Queue[tuple[str, np.ndarray, float] | None] = queue.Queue(
            maxsize=max(4, round(fps * queue_s))
        )
        self._file: VideoFile | None = None
        self._csv: IO[str] | None = None
        self._early_sound: list[tuple[np.ndarray, float]] = []
        self._next_check_s = 0.0
        self._done = False
        self._thread = threading.Thread(target=self._write, name=f"recorder {folder.name}", daemon=True)
        self._thread.start()

    # ---- producers (any thread) -----------------------------------------------------------------
    def frame(self, bgr: np.ndarray, t_s: float) -> None:
        """A camera frame taken at session time `t_s` (queued; dropped and counted when the queue is full)."""
        self._put(("v", bgr, t_s))

    def sound(self, samples: np.ndarray, t_s: float) -> None:
        """Mono samples (the encoder's rate) that began at session time `t_s`."""
        if self.sound_wanted:
            self._put(("a", samples, t_s))

    def _put(self, item: tuple[str, np.ndarray, float]) -> None:
        if self.stopped is not None or self._done:
            return
        try:
            self._queue.put_nowait(item)
        except queue.Full:
            self.dropped += item[0] == "v"

    @property
    def waiting(self) -> int:
        """Frames and sound blocks queued for the writer thread."""
        return self._queue.qsize()

    def close(self) -> RecordingSummary:
        """Write what is queued, finish the file, end the thread; what was recorded."""
        if not self._done:
            self._done = True
            self._queue.put(_STOP)
            self._thread.join()
        file = self._file
        return RecordingSummary(
            file=self.path.name if file is not None else None,
            frames=file.frames if file is not None else 0,
            dropped=self.dropped,
            thinned=self.thinned,
            size_px=file.size if file is not None else None,
            duration_s=file.duration_s if file is not None else 0.0,
            sound=file is not None and file.has_sound,
            stopped=self.stopped,
        )

    # ---- the writer thread ------------------------------------------------------------------------
    def _write(self) -> None:
        try:
            while (item := self._queue.get()) is not _STOP:
                if self.stopped is None:
                    try:
                        self._handle(*item)
                    except Exception as err:  # whatever it is, the session goes on without its video
                        self._stop(f"the encoder failed: {type(err).__name__}: {err}")
        finally:
            self._finish()

    def _handle(self, kind: str, data: np.ndarray, t_s: float) -> None:
        try:
            if kind == "a":
                if self._file is None:
                    self._early_sound.append((data, t_s))
                else:
                    self._file.sound(data, t_s)
                return
            if t_s >= self._next_check_s:
                self._next_check_s = t_s + DISK_CHECK_S
                free_mb = self._disk_free(self.folder) / 1e6
                if free_mb < self.config.min_free_mb:
                    self._stop(
                        f"the disk has {free_mb:.0f} MB free (under [recording] min_free_mb ="
                        f" {self.config.min_free_mb:g})"
                    )
                    return
            if self._file is None:
                self._open(data)
            skip, self._due_s = thinned(self._queue.qsize(), self._behind_at, t_s, self._due_s)
            if skip:
                self.thinned += 1
                return
            self._add(data, t_s)
        except (OSError, ValueError, av.FFmpegError) as err:  # a full disk is an OSError (ENOSPC)
            self._stop(f"writing {self.path.name} failed: {err}")

    def _open(self, first: np.ndarray) -> None:
        height, width = first.shape[:2]
        if self.expected_size is not None and (width, height) != self.expected_size:
            logger.warning(
                "recording: the camera gives %d×%d frames (asked for %d×%d): recording those",
                width, height, *self.expected_size,
            )  # fmt: skip
        self._file = VideoFile(
            self.path,
            self.config.codec,
            (width, height),
            fps=self.fps,
            quality=self.config.quality,
            audio=self.sound_wanted,
        )
        self._csv = open(self.folder / FRAMES_FILE, "w", encoding="utf-8", newline="")  # noqa: SIM115
        csv.writer(self._csv, lineterminator="\n").writerow(["frame", "t_s"])
        logger.info("recording %s at %d×%d", self.path, *self._file.size)
        for samples, t in self._early_sound:
            self._file.sound(samples, t)
        self._early_sound.clear()

    def _add(self, bgr: np.ndarray, t_s: float) -> None:
        file, rows = self._file, self._csv
        assert file is not None and rows is not None
        width, height = file.size
        if (
            bgr.shape[1] < width
            or bgr.shape[0] < height
            or bgr.shape[1] > width + 1
            or bgr.shape[0] > height + 1
        ):
            bgr = cv2.resize(bgr, (width, height), interpolation=cv2.INTER_AREA)  # the camera changed size
        before = file.frames
        if file.frame(bgr, t_s):
            if file.frames - before == 2:  # the black lead frame at 0 s came first: a row of its own
                rows.write("0,0.0000\n")
            rows.write(f"{file.frames - 1},{t_s:.4f}\n")

    def _stop(self, reason: str) -> None:
        self.stopped = reason
        logger.error("recording stopped (the session goes on): %s", reason)
        self._finish()

    def _finish(self) -> None:
        for close in (self._file.close if self._file is not None else None, self._csv_close):
            if close is None:
                continue
            try:
                close()
            except (OSError, ValueError, av.FFmpegError) as err:
                logger.warning("recording: closing %s: %s", self.path.name, err)

    def _csv_close(self) -> None:
        if self._csv is not None:
            self._csv.close()
