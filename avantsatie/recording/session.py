"""A session's recordings, started with the session and finished at its end (the app's two calls):
`servo_goals.csv` always; the video (with sound when a microphone is configured) only when
`[recording] video` is on, the run did not say `--no-video`, and the participant consented.

The camera's frames come from the rig's fan-out (the camera is opened once): every frame the camera
gives, not only those the face tracker has time for; their times, taken on the process clock, are put
on the session's clock as they arrive, so that the video's time is the time of events.jsonl.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

from avantsatie.config import Config
from avantsatie.devices.camera.feed import CameraFrame, FrameFanout, FrameSubscriber
from avantsatie.devices.servos.goal_log import SERVO_GOALS_FILE, GoalLog
from avantsatie.game.session_clock import SessionClock

if TYPE_CHECKING:
    from avantsatie.game.session import SessionLog
    from avantsatie.recording.audio import AudioInput
    from avantsatie.recording.recorder import SessionRecorder

logger = logging.getLogger(__name__)


class Rig(Protocol):
    """What a recording needs of the robot rig (`rig.RobotRig`)."""

    goals: GoalLog
    frames: FrameFanout

    def write_goals(self, path: Path) -> int: ...


@dataclass(frozen=True, slots=True)
class VideoDecision:
    """Whether this session is filmed, and why not when it is not."""

    record: bool
    reason: str


def video_decision(config: Config, no_video: bool, consent: bool | None) -> VideoDecision:
    """`consent`: the study plan's answer for this participant (None: the plan does not ask, or no plan)."""
    if not config.recording.video:
        return VideoDecision(False, "[recording] video = false")
    if no_video:
        return VideoDecision(False, "run --no-video")
    if consent is False:
        return VideoDecision(False, "no consent in the study plan")
    return VideoDecision(True, "")


class SessionRecording:
    """One session's recordings: `start` them with the session, `close` them before its log closes."""

    def __init__(self, folder: Path, clock: SessionClock, rig: Rig | None, decision: VideoDecision) -> None:
        self.folder = folder
        self.clock = clock
        self.rig = rig
        self.decision = decision
        self.recorder: SessionRecorder | None = None
        self.microphone: AudioInput | None = None
        self._subscriber: FrameSubscriber | None = None

    @classmethod
    def start(
        cls, config: Config, folder: Path, clock: SessionClock, rig: Rig | None, decision: VideoDecision
    ) -> SessionRecording:
        recording = cls(folder, clock, rig, decision)
        if rig is not None:
            rig.goals.start(clock.now)
        if decision.record and rig is not None:
            recording._start_video(config, rig)
        return recording

    def _start_video(self, config: Config, rig: Rig) -> None:
        from avantsatie.recording.audio import AudioInput, audio_spec
        from avantsatie.recording.recorder import SessionRecorder

        spec = audio_spec(config.recording)
        recorder = SessionRecorder(
            self.folder,
            config.recording,
            config.camera.fps,
            sound=spec is not None,
            expected_size=(config.camera.width, config.camera.height),
        )
        self.recorder = recorder

        def record(frame: CameraFrame | None) -> None:
            if frame is not None:
                recorder.frame(frame.bgr, self.session_time(frame.t_s))

        self._subscriber = record
        rig.frames.subscribe(record, every_frame=True)
        if spec is not None:
            self.microphone = AudioInput(
                spec, self.clock.base, lambda samples, t: recorder.sound(samples, self.session_time(t))
            )

    def session_time(self, t: float) -> float:
        """A time of the process clock (a frame's, a sound's) on the session's clock."""
        return self.clock.now() - (self.clock.base.now() - t)

    def close(self, log: SessionLog, now: float) -> None:
        """Finish the video (if any), write servo_goals.csv and the `recording` event (at session time
        `now`)."""
        if self.rig is not None and self._subscriber is not None:
            self.rig.frames.unsubscribe(self._subscriber)
        if self.microphone is not None:
            self.microphone.close()
        if self.recorder is not None:
            summary = self.recorder.close()
            log.write("recording", now, video=summary.file is not None, **summary.as_event())
        else:
            log.write("recording", now, video=False, reason=self.decision.reason)
        if self.rig is not None:
            self.rig.write_goals(self.folder / SERVO_GOALS_FILE)
