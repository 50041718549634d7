"""The camera's frames, grabbed once and handed to everyone who looks: the face tracker, the console's
camera view and the session recorder (the camera is opened once, by the rig).

`FrameFanout` is the one list of who sees the frames (subscribers added and removed by the rig's users).
`CameraFeed` is the frame source the face tracker reads. While no subscriber wants every frame, the
tracker's own grab is the camera's delivery (one frame per tracker step, as the tracker alone needs).
While one does (the recorder), `run()` captures at the camera's rate — each frame to the subscribers
at once, the newest kept — and the tracker takes the newest it has not taken when it is free: a slow
tracker skips frames, the recording does not.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from avantsatie.clock import Clock, ticks
from avantsatie.devices.camera.model import FrameSource


def frame_period_s(clock: Clock, fps: float) -> float:
    """Game seconds between the camera's frames: 1/fps, and under a sped-up clock (simulation) `speed`
    times that — as many frames a wall second as in real time, not as many as the machine can grab and
    search (a whole core, taken from the game it speeds up)."""
    return max(1.0, clock.speed) / fps


@dataclass(frozen=True, slots=True)
class CameraFrame:
    """One frame as the camera delivered it: BGR pixels (shared, never written to) and when it was
    grabbed, on the rig's clock."""

    bgr: np.ndarray
    t_s: float


FrameSubscriber = Callable[[CameraFrame | None], None]
"""Sees each delivery (None: a grab that gave no frame, the camera lost or reconnecting), in the grabbing
thread: it must only hand the frame on (a queue, a reference), never work on it there."""


class FrameFanout:
    """Who sees the camera's frames. Subscribe and unsubscribe from the event loop's thread; `deliver`
    from any thread (it reads a snapshot of the subscribers)."""

    def __init__(self) -> None:
        self._subscribers: tuple[tuple[FrameSubscriber, bool], ...] = ()
        self._every_frame = asyncio.Event()

    def subscribe(self, subscriber: FrameSubscriber, *, every_frame: bool = False) -> None:
        """`every_frame`: it needs each frame the camera gives (a recording), not only the tracker's."""
        self._subscribers = (*(s for s in self._subscribers if s[0] != subscriber), (subscriber, every_frame))
        self._changed()

    def unsubscribe(self, subscriber: FrameSubscriber) -> None:
        self._subscribers = tuple(s for s in self._subscribers if s[0] != subscriber)
        self._changed()

    @property
    def every_frame(self) -> bool:
        """Whether someone needs every frame the camera gives."""
        return self._every_frame.is_set()

    async def wait_every_frame(self) -> None:
        """Until someone needs every frame."""
        await self._every_frame.wait()

    def _changed(self) -> None:
        if any(every for _, every in self._subscribers):
            self._every_frame.set()
        else:
            self._every_frame.clear()

    def deliver(self, frame: CameraFrame | None) -> None:
        for subscriber, _ in self._subscribers:
            subscriber(frame)


class CameraFeed:
    """The face tracker's frame source over the camera's, with every grab delivered to `fanout`.

    Owns `source` (closes it). Grabs of the source are serialised: the tracker's worker thread and the
    capture's never grab at once.
    """

    def __init__(self, source: FrameSource, clock: Clock, fps: float, fanout: FrameFanout) -> None:
        if not fps > 0:
            raise ValueError(f"camera fps must be > 0, got {fps}")
        self.source = source
        self.clock = clock
        self.fps = fps
        self.fanout = fanout
        self.captured = 0  # frames the capture delivered (while someone wanted every frame)
        self._grab_lock = threading.Lock()
        self._newest = threading.Condition()
        self._frame: np.ndarray | None = None
        self._fresh = False  # the newest captured frame is not yet taken by the tracker

    def grab(self) -> np.ndarray | None:
        """The tracker's frame (from its worker thread): grabbed now while no one wants every frame; else
        the newest captured and not yet taken, waiting up to two frame periods for one."""
        if not self.fanout.every_frame:
            return self._grab()
        wait_s = 2.0 * frame_period_s(self.clock, self.fps) / self.clock.speed
        with self._newest:
            if not self._fresh:
                self._newest.wait_for(lambda: self._fresh, timeout=wait_s)
            if not self._fresh:
                return None
            self._fresh = False
            return self._frame

    def capture(self) -> None:
        """One frame at the camera's rate (a worker thread): to the subscribers, and kept for the tracker."""
        frame = self._grab()
        if frame is None:
            return
        self.captured += 1
        with self._newest:
            self._frame, self._fresh = frame, True
            self._newest.notify_all()

    async def run(self) -> None:
        """Capture one frame per camera period (`frame_period_s`) while a subscriber wants every frame (a
        late capture skips its period, never queues it); idle otherwise. Until cancelled."""
        while True:
            await self.fanout.wait_every_frame()
            async for _tick in ticks(self.clock, frame_period_s(self.clock, self.fps)):
                if not self.fanout.every_frame:
                    break
                await asyncio.to_thread(self.capture)
            with self._newest:  # capturing ended: a frame of then is no frame for the tracker later
                self._frame, self._fresh = None, False

    def close(self) -> None:
        self.source.close()

    def _grab(self) -> np.ndarray | None:
        with self._grab_lock:  # delivered in the order grabbed
            frame = self.source.grab()
            self.fanout.deliver(CameraFrame(frame, self.clock.now()) if frame is not None else None)
        return frame
