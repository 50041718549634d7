"""The installation's day: sessions played one after another in one process.

Each session is its own folder, participant and Game on its own clock (game seconds since the session
began); between two sessions the robot is checked (every servo pinged; an offline robot started again),
and the next participant is the study plan's next row or the counter. A session ends at the closing
screen, when the player leaves (`game.abandon_after_s` without a note), or on the operator's word. The
day's line (sessions by outcome, faults) is logged at the end.

The day knows nothing of devices: the robot is what `DayRobot` says, the notes come in through `note()`,
the tasks it starts (a simulated visitor) go to the app's task group through `spawn`.
"""

from __future__ import annotations

import asyncio
import collections
import dataclasses
import logging
import random
from collections.abc import Callable, Coroutine
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from avantsatie.clock import Clock
from avantsatie.config import Condition, Config
from avantsatie.errors import EXIT_FAILED, EXIT_OK
from avantsatie.game.idle import IdleGlances
from avantsatie.game.progress import progress_line
from avantsatie.game.runner import GameRunner
from avantsatie.game.session import SessionLog
from avantsatie.game.session_clock import SessionClock
from avantsatie.game.state import Game, Log
from avantsatie.latest import Latest
from avantsatie.messages import REST, NoteEvent, RobotIntent, ScreenState
from avantsatie.music.keys import KeyLayout
from avantsatie.music.scores import Piece
from avantsatie.recording.session import Rig as RecordingRig
from avantsatie.recording.session import SessionRecording, video_decision
from avantsatie.sim.player import Strategy
from avantsatie.study.plan import PlanExhausted, Row, Status, StudyPlan

if TYPE_CHECKING:
    from avantsatie.sim.world import SimWorld

logger = logging.getLogger(__name__)

Spawn = Callable[[Coroutine[Any, Any, Any], str], "asyncio.Task[Any]"]


@dataclass(frozen=True)
class RunOptions:
    """What `python -m avantsatie run` was asked for."""

    condition: Condition
    participant: str = "anon"
    headless: bool = False
    autoplay: Strategy | None = None
    seed: int | None = None
    session_root: Path = Path("sessions")
    speed: float = 1.0
    record_dir: Path | None = None
    servo_port: str | None = None
    language: str | None = None
    sessions: int = 1  # 0: until stopped
    study_dir: Path | None = None
    visitors: tuple[Strategy, ...] = ()  # autoplay per session, in turn (default: `autoplay` every time)
    console: tuple[str, int] | None = None  # `--console [HOST:]PORT`: serve the operator console there
    no_video: bool = False  # `--no-video`: no session of this run is filmed, whatever [recording] says


@dataclass(frozen=True, slots=True)
class Outcome:
    """How a run ended: the exit code and why (the first reason asked for wins)."""

    code: int
    reason: str


@dataclass
class Session:
    """One player's session: its folder, game, runner and clock, and the study row it took."""

    index: int
    participant: str
    condition: Condition
    log: SessionLog
    game: Game
    runner: GameRunner
    clock: SessionClock
    row: Row | None
    end: Outcome | None = None  # set when the game itself ended it (completed / abandoned / operator)
    status: Status | None = None
    recording: SessionRecording | None = None  # servo_goals.csv, and the video when filmed


class DayRobot(Protocol):
    """What the day asks of the robot between sessions."""

    @property
    def resting(self) -> bool:
        """Put to rest by the operator (not checked until woken)."""
        ...

    def set_condition(self, condition: Condition) -> None:
        """The next session's condition (its posture synthesizer)."""
        ...

    def controller_stats(self) -> dict[str, Any] | None:
        """The controller's tick statistics, for the session's `controller_stats` event."""
        ...

    async def recheck(self) -> dict[str, Any]:
        """Every servo pinged: `online`, `answered`, `missing`."""
        ...

    async def restart(self) -> None:
        """An offline robot started again (rest, torque off, bus up, controller from where it is)."""
        ...


def plan_status(session_status: Status | None, started: bool, code: int) -> Status:
    """The study row's outcome: what ended the session, else how the run stopped (never `unused` again)."""
    if session_status is not None:
        return session_status
    if not started:
        return Status.NOT_STARTED
    return Status.FAILED if code == EXIT_FAILED else Status.INTERRUPTED


class Day:
    """Sessions one after another: opens, plays and closes each; the robot's check between them."""

    def __init__(
        self,
        config: Config,
        pieces: tuple[Piece, ...],
        options: RunOptions,
        clock: Clock,
        screen: Latest[ScreenState],
        intent: Latest[RobotIntent],
        robot: DayRobot,
        *,
        play_note: Callable[[int, float], None],
        stop: Callable[[int, str], None],
        world: SimWorld | None = None,
        plan: StudyPlan | None = None,
        recording_rig: RecordingRig | None = None,
    ) -> None:
        self.config = config
        self.pieces = pieces
        self.options = options
        self.clock = clock
        self.screen = screen
        self.intent = intent  # the game's; the robot reads robot_intent()
        self.robot = robot
        self.play_note = play_note
        self.stop = stop
        self.world = world
        self.plan = plan
        self.recording_rig = recording_rig  # the robot rig, for each session's recordings
        self.idle = IdleGlances(random.Random(options.seed), KeyLayout(config.piano).notes)
        self.current: Session | None = None
        self.latest_log: SessionLog | None = None  # the last session opened (device events go there)
        self._latest_clock: SessionClock | None = None  # … and its clock: a session's events are in its time
        self.last_folder: Path | None = None
        self.outcomes: collections.Counter[str] = collections.Counter()
        self.faults = 0
        self._visitor: asyncio.Task[Any] | None = None

    # ---- one session -------------------------------------------------------------------------
    def log_device_event(self, type_: str, **fields: Any) -> None:
        """A device's event (ready, connected, lost) in the latest session's log, on that session's clock
        (between sessions: the last one's, which goes on)."""
        if self.latest_log is not None and self._latest_clock is not None:
            self.latest_log.write(type_, self._latest_clock.now(), **fields)

    def open_session(self, index: int) -> Session:
        """The next session: its participant (the study's next row, or the counter), folder, game, clock.
        Raises PlanExhausted when the study has no row left."""
        opts = self.options
        row = self.plan.take_next() if self.plan is not None else None
        if row is not None:
            participant, condition = row.participant, row.condition
        else:
            participant = opts.participant if opts.sessions == 1 else f"{opts.participant}-{index + 1:03d}"
            condition = opts.condition
        self.robot.set_condition(condition)
        log = SessionLog.create(
            self.config.output_path(opts.session_root),
            participant,
            condition.value,
            opts.seed,
            self.config.digest,
        )
        clock = SessionClock(self.clock)
        study = str(self.plan.folder.resolve()) if self.plan is not None else None
        log.write(
            "session_start",
            0.0,
            participant=participant,
            condition=condition.value,
            seed=opts.seed,
            speed=opts.speed,
            study=study,
            session_index=index + 1,
            started_utc=log.started.isoformat(timespec="seconds"),
            config=str(self.config.source),
            config_digest=self.config.digest,
            backends={
                "piano": self.config.piano.backend.value,
                "servos": self.config.servos.backend.value,
                "camera": self.config.camera.backend.value,
            },
        )
        print(f"avantsatie: session {log.folder}", flush=True)
        game = Game(
            self.pieces,
            self.config.game,
            self.config.piano,
            condition,
            echo_player_notes=self.config.sound.echo_player_notes,
        )
        runner = GameRunner(
            game,
            clock,
            log,
            self.screen,
            self.intent,
            self.play_note,
            on_log=_print_progress if opts.headless else None,
        )
        self.current = Session(index, participant, condition, log, game, runner, clock, row)
        decision = video_decision(self.config, opts.no_video, row.video_consent if row is not None else None)
        self.current.recording = SessionRecording.start(
            self.config, log.folder, clock, self.recording_rig, decision
        )
        if self.world is not None:
            self.world.start_recording(clock.now)  # sim_world.csv in this session's time
        self.latest_log, self._latest_clock = log, clock
        self.idle.reset(self.clock.now())
        return self.current

    def close_session(self, current: Session, outcome: Outcome) -> None:
        """session_end, summary.json, the study row's outcome; the session is then closed."""
        log, game = current.log, current.game
        status = plan_status(current.status, game.started, outcome.code)
        completed = game.is_over and not game.abandoned
        now = current.clock.now()
        if current.recording is not None:
            current.recording.close(log, now)  # the video, servo_goals.csv and the `recording` event
        stats = self.robot.controller_stats()
        if stats is not None:
            log.write("controller_stats", now, **stats)
        log.write("session_end", now, reason=outcome.reason, exit_code=outcome.code, completed=completed)
        outcome_name = status.value
        try:
            summary = log.write_summary(
                game.measures,
                completed=completed,
                exit_reason=outcome.reason,
                outcome=outcome_name,
                study=str(self.plan.folder.resolve()) if self.plan is not None else None,
                session_index=current.index + 1,
            )
            if self.world is not None:
                self.world.write_csv(log.folder / "sim_world.csv")
        finally:  # a full disk: the session is still closed and its row still gets its outcome
            log.close()
            self.outcomes[outcome_name] += 1
            self.last_folder = log.folder
            self.current = None
            if self.plan is not None and current.row is not None:
                self.plan.finish(current.participant, status)
        print(f"avantsatie: session written to {summary.parent}", flush=True)

    # ---- the day -----------------------------------------------------------------------------
    async def run(self, spawn: Spawn) -> None:
        """Play sessions one after another until `sessions` are played (0: until stopped); the first is
        open already. The last one is left open: the app closes it after parking the robot."""
        limit = self.options.sessions
        index = 0
        while True:
            current = self.current
            assert current is not None
            if index > 0:
                await self._check_robot(current)
            self._start_visitor(index, spawn)
            play = asyncio.ensure_future(current.runner.run())
            try:
                await play
            finally:
                play.cancel()
            if current.end is None:
                abandoned = current.runner.abandoned
                current.end = Outcome(
                    EXIT_OK,
                    f"abandoned: no note for {self.config.game.abandon_after_s:g} s"
                    if abandoned
                    else "game completed",
                )
                current.status = Status.ABANDONED if abandoned else Status.COMPLETED
            if limit and index + 1 >= limit:
                self.stop(current.end.code, current.end.reason)
                return
            if self.plan is not None and not self.plan.has_unused():
                print(f"avantsatie: {self.plan.path}: every participant has been handed out", flush=True)
                self.stop(current.end.code, current.end.reason)  # the last one: parked, then closed
                return
            self._stop_visitor()
            self.close_session(current, current.end)
            index += 1
            try:
                self.open_session(index)
            except PlanExhausted as err:
                print(f"avantsatie: {err}", flush=True)
                self.stop(EXIT_OK, "study plan complete")
                return

    def summary_line(self) -> str:
        """The day's line: sessions by outcome, faults."""
        played = sum(self.outcomes.values())
        parts = ", ".join(f"{n} {k}" for k, n in sorted(self.outcomes.items()))
        return f"day: {played} sessions ({parts or 'none'}), {self.faults} faults"

    async def _check_robot(self, current: Session) -> None:
        """Between sessions: every servo pinged; a robot that went offline is started again."""
        if self.robot.resting:
            current.log.write("robot_check", current.clock.now(), online=False, detail="resting (operator)")
            return
        check = await self.robot.recheck()
        if not check["online"]:
            self.faults += 1
            try:
                await self.robot.restart()
                check["restarted"] = True
            except OSError as err:
                check["restarted"] = False
                check["detail"] = str(err)
        current.log.write("robot_check", current.clock.now(), **check)

    def _start_visitor(self, index: int, spawn: Spawn) -> None:
        """The simulated player of this session walks in (autoplay only)."""
        if self.world is None or self.options.autoplay is None:
            return
        visitors = self.options.visitors or (self.options.autoplay,)
        if index == 0 and visitors[0] is self.options.autoplay:
            coros = self.world.tasks()
        else:
            coros = [(self.world.new_visitor(visitors[index % len(visitors)]), "sim-player")]
        for coro, name in coros:
            self._visitor = spawn(coro, name)

    def _stop_visitor(self) -> None:
        if self._visitor is not None:
            self._visitor.cancel()
            self._visitor = None

    # ---- what the session is asked, while it plays ----------------------------------------------
    def robot_intent(self) -> RobotIntent:
        """What the robot is asked for: the game's, at rest while paused, with glances while idle."""
        game = self.intent.get()
        current = self.current
        if current is None:
            return dataclasses.replace(game, gaze=REST)
        if current.clock.paused:
            return RobotIntent(gaze=REST, nod_seq=game.nod_seq)
        if not current.game.started:
            return self.idle.intent(self.clock.now(), game)
        return game

    def note(self, event: NoteEvent) -> None:
        """A key of the piano, to the session playing (ignored, and logged, while paused)."""
        current = self.current
        if current is None:
            logger.info("note %d between sessions: no session to log it in", event.note)
            return
        if current.clock.paused:
            if event.on:
                current.log.write(
                    "note_ignored",
                    current.clock.now(),
                    note=event.note,
                    channel=event.channel,
                    reason="paused",
                )
            return
        current.runner.note(event)


def _print_progress(log: Log) -> None:
    line = progress_line(log.type, log.t, log.fields)
    if line is not None:
        print(line, flush=True)
