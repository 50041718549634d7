"""The recording takes every frame the camera gives, not only those the face tracker has time for: the
camera twin behind the rig's feed, a busy tracker, a session's recorder on the rig's fan-out, on a
ManualClock and an event loop that runs the worker-thread calls at once (counted frames, no wall clock)."""

from __future__ import annotations

import asyncio
import csv
import time
from collections.abc import Callable, Coroutine
from concurrent.futures import Executor
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from avantsatie.cli import load_all
from avantsatie.clock import ManualClock
from avantsatie.config import Config
from avantsatie.devices.camera.feed import CameraFeed, CameraFrame, FrameFanout
from avantsatie.devices.camera.sim import SimCamera
from avantsatie.devices.servos.goal_log import GoalLog
from avantsatie.game.session_clock import SessionClock
from avantsatie.recording.recorder import FRAMES_FILE
from avantsatie.recording.session import SessionRecording, VideoDecision

T = TypeVar("T")
FPS = 15.0
PERIODS = 60  # 4 s of camera time
TRACKER_EVERY = 3  # the tracker is free every third camera period (a loaded CPU)


class InlineLoop(asyncio.SelectorEventLoop):
    """Worker-thread calls run at once, in the loop's thread: what happens is counted, not timed."""

    def run_in_executor(self, executor: Executor | None, func: Callable[..., T], *args: Any) -> Any:
        future: asyncio.Future[T] = self.create_future()
        future.set_result(func(*args))
        return future


def run(main: Coroutine[Any, Any, T]) -> T:
    with asyncio.Runner(loop_factory=InlineLoop) as runner:
        return runner.run(main)


class RigDouble:
    """What a session's recording needs of the rig: its joint log and its frame fan-out."""

    def __init__(self, clock: ManualClock, joints: list[str]) -> None:
        self.joints = joints
        self.goals = GoalLog(clock.now, len(joints))
        self.frames = FrameFanout()

    def write_goals(self, path: Path) -> int:
        return self.goals.write(path, self.joints)


class Counted:
    """The camera twin, its frames counted as it gives them."""

    def __init__(self, camera: SimCamera) -> None:
        self.camera = camera
        self.given = 0

    def grab(self) -> np.ndarray | None:
        frame = self.camera.grab()
        self.given += frame is not None
        return frame

    def close(self) -> None:
        self.camera.close()


class LogDouble:
    def __init__(self) -> None:
        self.events: list[tuple[str, float, dict[str, Any]]] = []

    def write(self, kind: str, t: float, **fields: Any) -> None:
        self.events.append((kind, t, fields))


def small_camera(config: Config, frame_loss: float) -> Config:
    sim = config.camera.sim.model_copy(update={"frame_loss": frame_loss})
    camera = config.camera.model_copy(update={"width": 160, "height": 120, "fps": FPS, "sim": sim})
    recording = config.recording.model_copy(update={"video": True})
    return config.model_copy(update={"camera": camera, "recording": recording})


async def filmed(
    folder: Path, frame_loss: float
) -> tuple[int, list[float], list[float], list[tuple[int, float]]]:
    """(how many frames the camera twin gave while filmed, the times of the frames the fan-out delivered,
    of those the tracker took, video_frames.csv rows), times on the session's clock."""
    loaded, _ = load_all(None)
    config = small_camera(loaded.all_sim(), frame_loss)
    clock = ManualClock(10.0)
    rig = RigDouble(clock, [j.name for j in config.robot.joints])
    camera = Counted(SimCamera(config.camera, lambda: (0.0, 1.6, 1.6), seed=4))
    feed = CameraFeed(camera, clock, FPS, rig.frames)
    delivered: list[float] = []  # on the rig's clock
    rig.frames.subscribe(lambda frame: delivered.append(frame.t_s) if frame is not None else None)
    capture = asyncio.create_task(feed.run())
    await clock.advance(0.5)  # the session starts a while after the camera
    session = SessionClock(clock)
    recording = SessionRecording.start(config, folder, session, rig, VideoDecision(True, ""))
    given = -camera.given
    tracked: list[float] = []
    assert recording.recorder is not None
    for k in range(PERIODS):
        await clock.advance(1.0 / FPS)
        while recording.recorder.waiting:  # faster than real time: the encoder is let keep up (none dropped)
            time.sleep(0.001)
        if k % TRACKER_EVERY == 0 and (picture := await asyncio.to_thread(feed.grab)) is not None:
            assert isinstance(picture, np.ndarray)
            tracked.append(session.now())
    given += camera.given
    log = LogDouble()
    recording.close(log, session.now())  # type: ignore[arg-type]
    ((kind, _, summary),) = log.events
    assert kind == "recording" and summary["dropped"] == 0
    during = [session.at(t) for t in delivered if session.at(t) >= 0.0]
    captured = feed.captured
    await clock.advance(5 / FPS)
    assert feed.captured == captured  # the recording unsubscribed: the camera is grabbed for the tracker only
    capture.cancel()
    await asyncio.gather(capture, return_exceptions=True)
    with open(folder / FRAMES_FILE, encoding="utf-8") as f:
        rows = [(int(i), float(t)) for i, t in list(csv.reader(f))[1:]]
    assert summary["frames"] == len(rows)
    return given, during, tracked, rows


def test_frames_the_tracker_skipped_are_in_the_video(tmp_path: Path) -> None:
    given, delivered, tracked, rows = run(filmed(tmp_path, frame_loss=0.1))
    times = [round(t, 4) for t in delivered]
    lead = [0.0] if times[0] > 0.0 else []  # the black lead frame, when the first came after 0 s
    assert len(rows) == len(lead) + given  # every frame the camera gave while filmed
    assert PERIODS * 0.7 < given <= PERIODS + 1  # one a period, less those the twin lost (as a webcam does)
    assert len(tracked) <= PERIODS // TRACKER_EVERY + 1  # the tracker took a third of them
    assert [t for _, t in rows] == lead + times  # each at its time, in order
    assert [i for i, _ in rows] == list(range(len(rows)))


def test_while_nobody_records_the_camera_is_grabbed_only_for_the_tracker(tmp_path: Path) -> None:
    async def main() -> tuple[int, int, int]:
        loaded, _ = load_all(None)
        config = small_camera(loaded.all_sim(), frame_loss=0.0)
        clock = ManualClock()
        fanout = FrameFanout()
        camera = SimCamera(config.camera, lambda: None)
        feed = CameraFeed(camera, clock, FPS, fanout)
        seen: list[CameraFrame | None] = []
        fanout.subscribe(seen.append)  # the console's view: not every frame
        capture = asyncio.create_task(feed.run())
        taken = 0
        for k in range(30):
            await clock.advance(1.0 / FPS)
            if k % TRACKER_EVERY == 0:
                taken += (await asyncio.to_thread(feed.grab)) is not None
        capture.cancel()
        await asyncio.gather(capture, return_exceptions=True)
        return taken, len(seen), feed.captured

    taken, seen, captured = run(main())
    assert taken == seen == 30 // TRACKER_EVERY and captured == 0
