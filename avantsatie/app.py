"""The installation program: builds every device from the config once, then plays session after session.

Start-up in order: config check → devices (real or simulated per config) → robot to rest → the
first session's start screen. Each session is its own folder, participant and Game on its own
clock (game seconds since the session began); the devices, the robot and the window stay up
between sessions, and the robot is re-checked (every servo pinged) before the next one. While the
start screen waits for a player the robot breathes, tracks whoever is there and glances around
(game/idle.py). A session ends at the closing screen, when the player leaves (`game.abandon_after_s`
without a note), or on the operator's word; then the next one starts, until `sessions` are played.

Shutdown in reverse on the last session's end, a window close, SIGINT or SIGTERM (a second signal
forces exit): stop the game and the player, park the robot through its filter, torque off, close
the ports, write the summary. A task that fails stops the robot safely, writes its reason to the
session and to stderr in one line, and the program exits non-zero.

Exit codes: 0 game completed (or the window closed); 1 a task failed; 2 bad config; 130 SIGINT; 143 SIGTERM.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import dataclasses
import logging
import math
import os
import random
import signal
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from avantsatie.clock import MonotonicClock
from avantsatie.config import Backend, Condition, Config
from avantsatie.devices.piano.factory import open_piano
from avantsatie.devices.servos.sim import SimServoBus
from avantsatie.errors import EXIT_FAILED, EXIT_OK, EXIT_SIGINT, is_disk_full
from avantsatie.game.idle import IdleGlances
from avantsatie.game.progress import progress_line
from avantsatie.game.runner import GameRunner
from avantsatie.game.session import SessionLog
from avantsatie.game.session_clock import SessionClock
from avantsatie.game.state import ECHO_S, Game, Log
from avantsatie.latest import Latest
from avantsatie.messages import REST, DeviceStatus, NoteEvent, RobotIntent, ScreenKind, ScreenState
from avantsatie.music.keys import KeyLayout
from avantsatie.music.scores import Piece
from avantsatie.rig import RobotRig
from avantsatie.screen.operator import OperatorView
from avantsatie.screen.projector import Projector
from avantsatie.screen.robot_view import RobotViewState
from avantsatie.screen.sound import SoundPlayer, make_sound_player
from avantsatie.sim.player import Strategy
from avantsatie.sim.world import SimWorld
from avantsatie.study.plan import PlanExhausted, Row, Status, StudyPlan

logger = logging.getLogger(__name__)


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


@dataclass(frozen=True, slots=True)
class Outcome:
    """How a run ended: the exit code and why (the first reason asked for wins)."""

    code: int
    reason: str


@dataclass
class _Session:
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


def plan_status(session_status: Status | None, started: bool, code: int) -> Status:
    """The study row's outcome: what ended the session, else how the run stopped (never `unused` again)."""
    if session_status is not None:
        return session_status
    if not started:
        return Status.NOT_STARTED
    return Status.FAILED if code == EXIT_FAILED else Status.INTERRUPTED


class App:
    """The installation's one process: owns the clock, the devices, and the sessions played in turn."""

    def __init__(self, config: Config, pieces: tuple[Piece, ...], options: RunOptions) -> None:
        self.config = config
        self.pieces = pieces
        self.options = options
        self.clock = MonotonicClock(options.speed)
        self.rng = random.Random(options.seed)
        self.screen: Latest[ScreenState] = Latest(ScreenState(ScreenKind.START))
        self.intent: Latest[RobotIntent] = Latest(RobotIntent())  # the game's; the robot reads robot_intent()
        self.status: Latest[DeviceStatus] = Latest(DeviceStatus())
        self.layout = KeyLayout(config.piano)
        self.session: SessionLog | None = None
        self.current: _Session | None = None
        self.last_folder: Path | None = None
        self.sound: SoundPlayer | None = None
        self.rest_rad = tuple(math.radians(a) for a in config.robot.rest_deg)
        self.rig: RobotRig | None = None
        self.world: SimWorld | None = None
        if config.piano.backend is Backend.SIM:
            self.world = SimWorld(config, pieces, self.clock, self.rng, self.screen.get, options.autoplay)
        self.plan = StudyPlan.open(options.study_dir) if options.study_dir is not None else None
        self.idle = IdleGlances(random.Random(options.seed), self.layout.notes)
        self.view = OperatorView(enabled=config.operator.enabled)
        self.outcomes: collections.Counter[str] = collections.Counter()
        self.faults = 0
        self._robot_ready: dict[str, Any] = {}
        self._spawn: Any = None
        self._visitor_task: asyncio.Task[Any] | None = None
        self._operator_busy = False
        self._stop: asyncio.Future[Outcome] | None = None
        self._signals = 0
        self._failure: str | None = None

    # ---- signals ---------------------------------------------------------------------------
    def request_stop(self, code: int, reason: str) -> None:
        """Ask the run to end (idempotent: the first reason wins)."""
        if self._stop is not None and not self._stop.done():
            self._stop.set_result(Outcome(code, reason))

    def _on_signal(self, signum: int) -> None:
        self._signals += 1
        name = signal.Signals(signum).name
        if self._signals > 1:
            print(
                f"avantsatie: second {name}: forced exit (torque off, no parking)",
                file=sys.stderr,
                flush=True,
            )
            unconfirmed = self.rig.emergency_stop() if self.rig is not None else ()
            if unconfirmed:
                print(
                    f"avantsatie: torque off not confirmed by servo id(s) {list(unconfirmed)}:"
                    " switch the servo power off",
                    file=sys.stderr,
                    flush=True,
                )
            os._exit(128 + signum)
        logger.warning("%s received: stopping (send it again to force exit)", name)
        self.request_stop(128 + signum, f"{name} received")

    # ---- the run ---------------------------------------------------------------------------
    async def run(self) -> int:
        loop = asyncio.get_running_loop()
        self._stop = loop.create_future()
        for signum in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(signum, self._on_signal, signum)
        opts = self.options
        outcome = Outcome(EXIT_FAILED, "ended without a reason")
        self.sound = make_sound_player(self.config.sound)
        self.rig = RobotRig(
            self.config,
            opts.condition,
            self.clock,
            self.robot_intent,
            self.world.head_pose if self.world is not None else lambda: None,
            servo_port=opts.servo_port,
            on_offline=self._robot_offline,
            seed=opts.seed or 0,
        )
        # The screen outlives the other tasks: it stays up (and says why) while the robot parks.
        projector = asyncio.ensure_future(self._projector().run())
        projector.add_done_callback(self._task_done)
        try:
            try:
                self._open_session(0)  # before the devices, so a start-up failure is in a session
            except PlanExhausted as err:
                print(f"avantsatie: {err}", file=sys.stderr, flush=True)
                return EXIT_OK
            await asyncio.to_thread(self.sound.prepare, self._tones())
            async with asyncio.TaskGroup() as tg:
                tasks: list[asyncio.Task[Any]] = []

                def start(coro: Any, name: str) -> asyncio.Task[Any]:
                    task = tg.create_task(coro, name=name)
                    task.add_done_callback(self._task_done)
                    tasks.append(task)
                    task.add_done_callback(tasks.remove)  # an ended task (each visitor's) is not kept all day
                    return task

                self._spawn = start
                await self._start_robot()
                peer = self.rig.bus.peer if self.rig.bus is not None else None
                if self.world is not None and isinstance(peer, SimServoBus):
                    self.world.attach_servos(peer)  # the player sees the simulated arm
                for coro, name in self.rig.tasks():
                    start(coro, name)
                piano = open_piano(self.config.piano, self.clock, self._on_note, self._piano_status)
                start(piano.run(), "piano")
                start(self._sessions(), "sessions")
                outcome = await self._stop
                for task in reversed(tasks):
                    task.cancel()
        except* Exception as group:  # start-up or a task failed: the robot goes safe, the reason is recorded
            reasons = "; ".join(f"{type(e).__name__}: {e}" for e in group.exceptions)
            full = next((self._out_of_order() for e in group.exceptions if is_disk_full(e)), None)
            outcome = Outcome(EXIT_FAILED, self._failure or full or reasons)
            logger.debug("task failure", exc_info=group)
        finally:
            self._spawn = None
            try:
                await self._stop_robot()
                if self.current is not None:
                    self._close_session(self.current, outcome)
            except OSError as err:  # a full disk: what is left to write is lost, the stopping goes on
                if not is_disk_full(err):
                    raise
                outcome = Outcome(EXIT_FAILED, self._out_of_order())
            finally:
                projector.cancel()
                await asyncio.gather(projector, return_exceptions=True)
            self.sound.close()
            self._day_summary()
            for signum in (signal.SIGINT, signal.SIGTERM):  # a second signal may force the exit until here
                loop.remove_signal_handler(signum)
        if outcome.code != EXIT_OK:
            print(f"avantsatie: stopped: {outcome.reason}", file=sys.stderr, flush=True)
        return outcome.code

    # ---- sessions ------------------------------------------------------------------------------
    def _open_session(self, index: int) -> _Session:
        """The next session: its participant (the study's next row, or the counter), folder, game, clock."""
        opts = self.options
        row = self.plan.take_next() if self.plan is not None else None
        if row is not None:
            participant, condition = row.participant, row.condition
        else:
            participant = opts.participant if opts.sessions == 1 else f"{opts.participant}-{index + 1:03d}"
            condition = opts.condition
        if self.rig is not None:
            self.rig.set_condition(condition)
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
            self._play_note,
            on_log=self._print_progress if opts.headless else None,
        )
        self.current = _Session(index, participant, condition, log, game, runner, clock, row)
        if self.world is not None:
            self.world.start_recording(clock.now)  # sim_world.csv in this session's time
        self.session = log
        self.view = dataclasses.replace(
            self.view, paused=False, participant=participant, condition=condition.value, session=index + 1
        )
        self.idle.reset(self.clock.now())
        return self.current

    async def _sessions(self) -> None:
        """Play sessions one after another until `sessions` are played (0: until stopped)."""
        limit = self.options.sessions
        index = 0
        while True:
            current = self.current
            assert current is not None
            if index > 0 and self._spawn is not None:
                await self._recheck_robot(current)
            self._start_visitor(index)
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
                self.request_stop(current.end.code, current.end.reason)  # run() closes it after parking
                return
            if self.plan is not None and not self.plan.has_unused():
                print(f"avantsatie: {self.plan.path}: every participant has been handed out", flush=True)
                self.request_stop(current.end.code, current.end.reason)  # the last one: parked, then closed
                return
            self._stop_visitor()
            self._close_session(current, current.end)
            index += 1
            try:
                self._open_session(index)
            except PlanExhausted as err:
                print(f"avantsatie: {err}", flush=True)
                self.request_stop(EXIT_OK, "study plan complete")
                return

    def _close_session(self, current: _Session, outcome: Outcome) -> None:
        """session_end, summary.json, the study row's outcome; the session is then closed."""
        log, game = current.log, current.game
        status = plan_status(current.status, game.started, outcome.code)
        completed = game.is_over and not game.abandoned
        now = current.clock.now()
        if self.rig is not None and self.rig.controller is not None:
            log.write("controller_stats", now, **self.rig.controller.stats.summary())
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
            if self.rig is not None and self._spawn is not None:  # between sessions (the last: _stop_robot)
                self.rig.write_sim_goals(log.folder / "sim_servo_goals.csv")
        finally:  # a full disk: the session is still closed and its row still gets its outcome
            log.close()
            self.outcomes[outcome_name] += 1
            self.last_folder = log.folder
            self.current = None
            if self.plan is not None and current.row is not None:
                self.plan.finish(current.participant, status)
        print(f"avantsatie: session written to {summary.parent}", flush=True)

    def _start_visitor(self, index: int) -> None:
        """The simulated player of this session walks in (autoplay only)."""
        if self.world is None or self.options.autoplay is None or self._spawn is None:
            return
        visitors = self.options.visitors or (self.options.autoplay,)
        if index == 0 and visitors[0] is self.options.autoplay:
            coros = self.world.tasks()
        else:
            coros = [(self.world.new_visitor(visitors[index % len(visitors)]), "sim-player")]
        for coro, name in coros:
            self._visitor_task = self._spawn(coro, name)

    def _stop_visitor(self) -> None:
        if self._visitor_task is not None:
            self._visitor_task.cancel()
            self._visitor_task = None

    async def _recheck_robot(self, current: _Session) -> None:
        """Between sessions: every servo pinged; a robot that went offline is started again."""
        rig = self.rig
        assert rig is not None
        if self.view.robot_resting:
            current.log.write("robot_check", current.clock.now(), online=False, detail="resting (operator)")
            return
        check = await rig.recheck()
        if not check["online"]:
            self.faults += 1
            try:
                await rig.rest_torque_off()
                await rig.wake()
                self._start_robot_tasks()
                self.status.set(dataclasses.replace(self.status.get(), robot_online=True, detail=""))
                check["restarted"] = True
            except OSError as err:
                check["restarted"] = False
                check["detail"] = str(err)
        current.log.write("robot_check", current.clock.now(), **check)

    def _start_robot_tasks(self) -> None:
        assert self.rig is not None and self._spawn is not None
        for coro, name in self.rig.robot_tasks():
            self._spawn(coro, name)

    # ---- the robot's intent ----------------------------------------------------------------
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

    # ---- operator ------------------------------------------------------------------------------
    def operator(self, action: str) -> None:
        """An operator key (projector window, `[operator] enabled`): each is logged as an `operator` event."""
        current = self.current
        detail = ""
        if action == "help":
            self.view = dataclasses.replace(self.view, help=not self.view.help)
            return
        if action == "pause" and current is not None:
            if current.clock.paused:
                current.clock.resume()
                detail = "resumed"
            else:
                current.clock.pause()
                detail = "paused"
            self.view = dataclasses.replace(self.view, paused=current.clock.paused)
        elif action == "robot":
            if self._operator_busy or self._spawn is None:
                detail = "busy"
            else:
                detail = "waking" if self.view.robot_resting else "resting, torque off"
                self._operator_busy = True
                self._spawn(self._toggle_robot(), "operator-robot")
        elif action in ("abort", "next") and current is not None:
            over = current.game.is_over
            if action == "next" and (over or current.game.screen.kind is ScreenKind.CLOSING):
                current.end, current.status = Outcome(EXIT_OK, "game completed"), Status.COMPLETED
                detail = "next participant"
            elif action == "next" and not current.game.started:
                detail = "already waiting for the next participant"
            else:
                current.end = Outcome(EXIT_OK, "aborted by the operator")
                current.status = Status.ABORTED
                detail = "session aborted"
            if detail != "already waiting for the next participant":
                current.runner.stop()
        else:
            detail = "nothing to do"
        logger.info("operator: %s (%s)", action, detail)
        if current is not None:
            current.log.write("operator", current.clock.now(), action=action, detail=detail)

    async def _toggle_robot(self) -> None:
        rig = self.rig
        assert rig is not None
        try:
            if self.view.robot_resting:
                await rig.wake()
                self._start_robot_tasks()
                self.view = dataclasses.replace(self.view, robot_resting=False)
                self.status.set(dataclasses.replace(self.status.get(), robot_online=True, detail=""))
            else:
                self.view = dataclasses.replace(self.view, robot_resting=True)
                await rig.rest_torque_off()
                self.status.set(
                    dataclasses.replace(self.status.get(), robot_online=False, detail="resting (operator)")
                )
        finally:
            self._operator_busy = False
        if self.current is not None:
            state = "resting, torque off" if self.view.robot_resting else "awake"
            self.current.log.write("operator", self.current.clock.now(), action="robot", detail=state)

    def _day_summary(self) -> None:
        played = sum(self.outcomes.values())
        parts = ", ".join(f"{n} {k}" for k, n in sorted(self.outcomes.items()))
        logger.warning("day: %d sessions (%s), %d faults", played, parts or "none", self.faults)

    async def _start_robot(self) -> None:
        """Devices up and the robot at rest before the game starts (a missing servo stops here)."""
        assert self.rig is not None and self.session is not None
        await self.rig.start()
        bus = self.rig.bus
        assert bus is not None
        self.session.write(
            "robot_ready",
            self.clock.now(),
            port=bus.port,
            baud=bus.baud,
            servos=list(bus.servo_ids),
            simulated=bus.peer is not None,
            condition=self.rig.condition.value,
        )

    async def _stop_robot(self) -> None:
        """Rest pose through the filter, then torque off: on every path out of run()."""
        rig = self.rig
        if rig is None:
            return
        session = self.current.log if self.current is not None else None
        now = self.current.clock.now() if self.current is not None else 0.0
        try:
            await asyncio.shield(rig.shutdown())
        finally:
            bus = rig.bus
            if bus is not None:
                self.faults += sum(f.serious for f in bus.faults.values())
            if session is not None and bus is not None:
                session.write(
                    "robot_stopped",
                    now,
                    parked=rig.parked,
                    torque_off_unconfirmed=list(bus.torque_off_unconfirmed),
                    faults={str(i): dataclasses.asdict(f) for i, f in bus.faults.items()},
                )
            folder = session.folder if session is not None else self.last_folder
            if bus is not None and bus.peer is not None and folder is not None:
                rig.write_sim_goals(folder / "sim_servo_goals.csv")

    def _robot_offline(self, reason: str) -> None:
        status = self.status.get()
        self.status.set(dataclasses.replace(status, robot_online=False, detail=reason))
        self.faults += 1
        if self.current is not None:
            self.current.log.write("robot_offline", self.current.clock.now(), reason=reason)

    def _on_note(self, event: NoteEvent) -> None:
        if self.world is not None:
            self.world.note_heard(event)
        if self.rig is not None:
            self.rig.note_heard(event)  # each key says where the player stands (fused tracking)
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

    def _tones(self) -> list[tuple[int, float]]:
        """Every tone the game can play, synthesised once at start-up rather than on the loop."""
        tones = [
            (n, d)
            for p in self.pieces
            for part in p.parts
            for n, d in zip(part.notes, part.durations_s, strict=True)
        ]
        if self.config.sound.echo_player_notes:
            tones += [(n, ECHO_S) for n in self.layout.notes]
        return tones

    def _projector(self) -> Projector:
        world = self.world
        return Projector(
            self.config,
            self.screen.get,
            self.status.get,
            robot_view=self._robot_view_state if world is not None else None,
            headless=self.options.headless,
            record_dir=self.options.record_dir,
            language=self.options.language,
            on_quit=lambda: self.request_stop(EXIT_OK, "window closed"),
            on_operator=self.operator if self.config.operator.enabled else None,
            operator_view=(lambda: self.view) if self.config.operator.enabled else None,
            on_key_note=world.keyboard_note if world is not None else None,
            on_player_move=world.move_player if world is not None and not world.autoplayed else None,
        )

    def _robot_view_state(self) -> RobotViewState:
        assert self.world is not None
        rig = self.rig
        return self.world.robot_view(
            rig.joint_angles_rad if rig is not None else self.rest_rad,
            rig.gaze_target_m if rig is not None else None,
            self.intent.get().expression,
            self.options.condition.value,
        )

    def _task_done(self, task: asyncio.Task[Any]) -> None:
        if task.cancelled():
            return
        error = task.exception()
        if error is not None and self._failure is None:
            self._failure = f"task {task.get_name()} failed: {type(error).__name__}: {error}"
            if is_disk_full(error):
                self._failure = self._out_of_order()
            self.request_stop(EXIT_FAILED, self._failure)

    def _out_of_order(self) -> str:
        """The sessions folder is full: the screen says the installation is out of order; the line printed."""
        self.status.set(dataclasses.replace(self.status.get(), out_of_order=True))
        root = self.config.output_path(self.options.session_root)
        return f"the sessions folder {root} is full (no space left on device): installation out of order"

    def _print_progress(self, log: Log) -> None:
        line = progress_line(log.type, log.t, log.fields)
        if line is not None:
            print(line, flush=True)

    def _play_note(self, note: int, duration_s: float) -> None:
        if self.sound is not None:
            self.sound.play(note, duration_s)

    def _piano_status(self, connected: bool, detail: str) -> None:
        self.status.set(dataclasses.replace(self.status.get(), piano_connected=connected, detail=detail))
        if self.session is not None:
            self.session.write(
                "piano_connected" if connected else "piano_disconnected", self.clock.now(), detail=detail
            )


def run_app(config: Config, pieces: tuple[Piece, ...], options: RunOptions) -> int:
    """Run the game to its end; returns the exit code."""
    app = App(config, pieces, options)
    with contextlib.suppress(KeyboardInterrupt):
        return asyncio.run(app.run())
    return EXIT_SIGINT
