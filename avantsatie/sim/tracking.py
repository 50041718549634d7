"""How well the robot keeps a simulated player in sight: a real game through the simulated camera and the
real face detector, scored against the world's truth.

`CameraSenses` gives a simulated session (`simulate_session(senses=...)`) the installation's senses
instead of the player's true head: the simulated webcam renders the player's head with its pose
(`SimCamera`), the real detector and tracker find the face or lose it and see the body move
(`FaceTracking`, `MotionCue`), one frame per 1/fps game seconds, each result published one frame later
(the detector's time), and the robot follows the fused estimate (`PlayerEstimate`: faces, the keys
pressed, the moving body, prediction) as the installation does.
The player is the game's autoplayer (`hints`, `trial-and-error`): its walk, its steps and its gaze.

It records what a replay needs: the camera's results every frame, the keys, and at every controller
tick the game's intent, the screen and the world's truth (the player's eyes, where it looks, whether
it walks). `score(recording, ...)` runs a fresh controller over those streams, face-only or fused, and
measures each guessing tick on its joint commands: the angle between where the robot's face points
and the player's true eyes. Both modes see the same player and the same frames; only the tracking
differs. (The robot of the live game tracked fused; a face-only robot would have shown the player a
slightly different body, which only the hints player's guesses could notice.)
"""

from __future__ import annotations

import asyncio
import math
import statistics
from collections.abc import Coroutine
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from avantsatie.clock import ManualClock, Tick, ticks
from avantsatie.config import Condition, Config
from avantsatie.devices.camera.sim import SimCamera
from avantsatie.devices.camera.tracker import FaceTracking
from avantsatie.messages import BodyMotion, FaceTarget, NoteEvent, RobotIntent, ScreenKind, Vec3
from avantsatie.music.scores import Piece
from avantsatie.robot.arrays import Floats
from avantsatie.robot.chain import Chain
from avantsatie.robot.controller import Controller
from avantsatie.robot.player_estimate import PlayerEstimate
from avantsatie.sim.leaver import Leaver
from avantsatie.sim.player import Look, SimPlayer, Strategy
from avantsatie.sim.study import InlineExecutor, SessionView, run_virtual, simulate_session, study_config

WITHIN_RAD = math.radians(10.0)  # the goal: the robot's face within 10° of the player's head


@dataclass(frozen=True, slots=True)
class TickTruth:
    """One controller tick of a recorded game: the world's truth and what the robot was told."""

    t: float
    guessing: bool  # the guessing screen is up
    eyes_m: Vec3
    looks_at_keys: bool
    walking: bool
    intent: RobotIntent
    command_rad: tuple[float, ...]  # the live robot's joint commands (fused tracking)


@dataclass(frozen=True, slots=True)
class Frame:
    """One camera frame: when it was taken, what the tracker made of it, whether a face was found, and
    what moved."""

    t: float
    target: FaceTarget | None
    found: bool
    moving: BodyMotion | None = None


@dataclass
class Recording:
    """Everything a replay needs; `frame_latency_s` is how long after a frame its result arrives."""

    config: Config
    condition: Condition
    frame_latency_s: float
    ticks: list[TickTruth] = field(default_factory=list)
    frames: list[Frame] = field(default_factory=list)
    notes: list[NoteEvent] = field(default_factory=list)

    def guessing_s(self) -> float:
        period = 1.0 / self.config.robot.control_rate_hz
        return period * sum(t.guessing for t in self.ticks)

    def looks_at_keys_share(self) -> float:
        """Of guessing time, how much the player's eyes are on the keys (0..1)."""
        guessing = [t for t in self.ticks if t.guessing]
        return sum(t.looks_at_keys for t in guessing) / max(1, len(guessing))

    def found_share(self) -> float:
        """Of the frames taken while guessing, how many had the player's face found (0..1)."""
        guessing = self._guessing_frames()
        return sum(f.found for f in guessing) / max(1, len(guessing))

    def _guessing_frames(self) -> list[Frame]:
        times = [t.t for t in self.ticks]
        out = []
        for frame in self.frames:
            i = int(np.searchsorted(times, frame.t, side="right")) - 1
            if i >= 0 and self.ticks[i].guessing:
                out.append(frame)
        return out


class CameraSenses:
    """The installation's senses in a simulated session: camera → detector → tracker (→ fused estimate)."""

    def __init__(
        self, view: SessionView, recording: Recording, *, seed: int, until_guessing_s: float
    ) -> None:
        config = recording.config
        self.view = view
        self.recording = recording
        self.until_guessing_s = until_guessing_s
        self.camera = SimCamera(config.camera, view.world.head_pose, seed=seed)
        self.tracking = FaceTracking(config.camera)
        self.estimate = PlayerEstimate.from_config(config)
        self._period_s = 1.0 / config.robot.control_rate_hz
        self._guessing_ticks = 0
        self._stop_after: tuple[int, int, int] | None = None  # … once enough guessing was recorded

    def face(self) -> FaceTarget | None:
        return self.estimate.at(self.view.clock.now())

    def note(self, event: NoteEvent) -> None:
        self.estimate.note(event)
        self.recording.notes.append(event)

    def tasks(self) -> list[tuple[Coroutine[Any, Any, None], str]]:
        return [(self._frames(), "sim-camera-tracking")]

    async def _frames(self) -> None:
        """One frame per 1/fps: render, detect, track; publish the result at the next frame."""
        pending: Frame | None = None
        async for tick in ticks(self.view.clock, self.recording.frame_latency_s):
            if pending is not None:
                _deliver(pending, self.estimate)
            t = tick.deadline
            tracker = self.tracking.tracker
            target = self.tracking.track(self.camera.render(self.view.world.head_pose()), t)
            found = tracker.tracked is not None and tracker.seen_t == t
            pending = Frame(t, target, found, self.tracking.moving)
            self.recording.frames.append(pending)

    def tick(self, controller: Controller) -> None:
        world = self.view.world
        player = _sim_player(world.player)
        eyes = world.head_m()
        if player is None or eyes is None:
            return
        screen = self.view.screen()
        guessing = screen.kind is ScreenKind.GUESSING
        if guessing:
            self._guessing_ticks += 1
            if self._stop_after is None and self._guessing_ticks * self._period_s >= self.until_guessing_s:
                self._stop_after = (screen.level, screen.part, screen.note_number)
        self.recording.ticks.append(
            TickTruth(
                self.view.clock.now(),
                guessing,
                eyes,
                player.look is Look.KEY,
                player.state.walking,
                self.view.intent(),
                tuple(float(a) for a in controller.output_rad),
            )
        )

    @property
    def done(self) -> bool:
        """Enough guessing recorded, and the note then being guessed has been found (a whole phase)."""
        if self._stop_after is None:
            return False
        screen = self.view.screen()
        guessing = screen.kind is ScreenKind.GUESSING
        return not guessing or (screen.level, screen.part, screen.note_number) != self._stop_after


def _deliver(frame: Frame, estimate: PlayerEstimate) -> None:
    """A frame's results reach the player estimate as the rig's tracking task publishes them."""
    if frame.target is not None:
        estimate.face(frame.target)
    if frame.moving is not None:
        estimate.motion(frame.moving)


def _sim_player(player: SimPlayer | Leaver | None) -> SimPlayer | None:
    return player.player if isinstance(player, Leaver) else player


def tracking_config(config: Config) -> Config:
    """The installation's controller rate in a simulated session (a study runs a slower one)."""
    sim = config.sim.model_copy(update={"study_control_rate_hz": config.robot.control_rate_hz})
    return study_config(config.model_copy(update={"sim": sim}))


def record_game(
    config: Config,
    pieces: tuple[Piece, ...],
    strategy: Strategy,
    seed: int,
    *,
    guessing_s: float,
    condition: Condition = Condition.ERIK,
    limit_s: float = 3600.0,
) -> Recording:
    """Play a game (virtual time) until `guessing_s` of guessing is recorded and the note then guessed is
    found, or the game ends."""
    config = tracking_config(config)
    recording = Recording(config, condition, 1.0 / config.camera.fps)

    def senses(view: SessionView) -> CameraSenses:
        return CameraSenses(view, recording, seed=seed, until_guessing_s=guessing_s)

    run_virtual(
        simulate_session(
            config, pieces, condition, strategy, seed, "sim-tracking", None, limit_s, senses=senses
        )
    )
    return recording


@dataclass(frozen=True, slots=True)
class Score:
    """Per guessing tick: the angle from the robot's face to the player's eyes, and whether it walked."""

    errors_deg: tuple[float, ...]
    walking: tuple[bool, ...]

    def share_within(self, walking: bool | None = None) -> float:
        """Share (0..1) of guessing ticks within 10°, all or only walking / standing ones."""
        picked = self._pick(walking)
        return sum(e <= math.degrees(WITHIN_RAD) for e in picked) / max(1, len(picked))

    def median_deg(self, walking: bool | None = None) -> float:
        picked = self._pick(walking)
        return statistics.median(picked) if picked else math.nan

    def _pick(self, walking: bool | None) -> list[float]:
        return [
            e for e, w in zip(self.errors_deg, self.walking, strict=True) if walking is None or w == walking
        ]


class _NullSink:
    async def write_goals(self, angles_rad: Floats) -> None:
        return None


def _error_deg(chain: Chain, angles_rad: Floats, eyes_m: Vec3) -> float:
    pose = chain.forward(np.asarray(angles_rad, dtype=float))
    to_eyes = np.subtract(eyes_m, pose.positions_m[-1])
    cos = float(np.dot(pose.effector_direction, to_eyes / np.linalg.norm(to_eyes)))
    return math.degrees(math.acos(max(-1.0, min(1.0, cos))))


def score_live(recording: Recording) -> Score:
    """The live game's robot (fused tracking), measured on the joint commands it was sent."""
    chain = Chain.from_config(recording.config.robot)
    picked = [t for t in recording.ticks if t.guessing]
    return Score(
        tuple(_error_deg(chain, t.command_rad, t.eyes_m) for t in picked), tuple(t.walking for t in picked)
    )


async def _replay(recording: Recording, fused: bool, config: Config) -> Score:
    estimate = PlayerEstimate.from_config(config)
    now = [0.0]
    intent = [RobotIntent()]
    latest: list[FaceTarget | None] = [None]

    def face() -> FaceTarget | None:
        return estimate.at(now[0]) if fused else latest[0]

    controller = Controller.for_condition(
        config,
        recording.condition,
        _NullSink(),
        ManualClock(),
        lambda: intent[0],
        face,
        executor=InlineExecutor(),
    )
    chain = controller.chain
    frames, notes = recording.frames, recording.notes
    fi = ni = 0
    errors: list[float] = []
    walking: list[bool] = []
    for index, truth in enumerate(recording.ticks):
        now[0], intent[0] = truth.t, truth.intent
        while fi < len(frames) and frames[fi].t + recording.frame_latency_s <= truth.t + 1e-9:
            if frames[fi].target is not None:
                latest[0] = frames[fi].target
            _deliver(frames[fi], estimate)
            fi += 1
        while ni < len(notes) and notes[ni].t <= truth.t + 1e-9:
            estimate.note(notes[ni])
            ni += 1
        angles = await controller.step(Tick(index, truth.t, 0.0, 0))
        if truth.guessing:
            errors.append(_error_deg(chain, angles, truth.eyes_m))
            walking.append(truth.walking)
    return Score(tuple(errors), tuple(walking))


def score(recording: Recording, *, fused: bool, config: Config | None = None) -> Score:
    """Replay the recorded game through a fresh controller that follows the tracker's face (face-only)
    or the fused estimate; `config` (the recording's, changed) may change the replay's `[tracking]`."""
    return asyncio.run(_replay(recording, fused, config if config is not None else recording.config))
