"""The installation program, its composition root: builds every device from the config once, the day
(day.py: session after session) and the operator (operator.py: the F-keys' and the console's actions),
wires them together and runs them as one task group.

Start-up in order: config check (and the console's port, in cli.py) → devices (real or simulated per
config) → robot to rest → the first session's start screen. The devices, the robot and the window stay
up between sessions; the day re-checks the robot before each next one. While the start screen waits
for a player the robot breathes, tracks whoever is there and glances around (game/idle.py).
`[console]` or `run --console` serves the operator console (console/) from this process.

Shutdown in reverse on the last session's end, a window close, SIGINT or SIGTERM (a second signal
forces exit): stop the game and the player, park the robot through its filter, torque off, close
the ports, write the summary. A task that fails stops the robot safely, writes its reason to the
session and to stderr in one line, and the program exits non-zero.

Exit codes: 0 game completed (or the window closed); 1 a task failed; 2 bad config; 130 SIGINT; 143 SIGTERM.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import logging
import math
import os
import random
import signal
import socket
import sys
from typing import Any

from avantsatie.clock import MonotonicClock
from avantsatie.config import Backend, Condition, Config
from avantsatie.console.camera import CameraTap
from avantsatie.console.status import FaultBook
from avantsatie.day import Day, Outcome, RunOptions, Spawn
from avantsatie.devices.piano.factory import open_piano
from avantsatie.devices.servos.sim import SimServoBus
from avantsatie.errors import EXIT_FAILED, EXIT_OK, EXIT_SIGINT, is_disk_full
from avantsatie.game.state import ECHO_S
from avantsatie.latest import Latest
from avantsatie.messages import DeviceStatus, NoteEvent, RobotIntent, ScreenKind, ScreenState
from avantsatie.music.keys import KeyLayout
from avantsatie.music.scores import Piece
from avantsatie.operator import Operator
from avantsatie.rig import RobotRig
from avantsatie.screen.projector import Projector
from avantsatie.screen.robot_view import RobotViewState
from avantsatie.screen.sound import SoundPlayer, make_sound_player
from avantsatie.sim.world import SimWorld
from avantsatie.study.plan import PlanExhausted, StudyPlan

__all__ = ["App", "Outcome", "RobotSwitch", "RunOptions", "run_app"]

logger = logging.getLogger(__name__)


class RobotSwitch:
    """The rig as the day and the operator see it: rested, woken, checked and restarted, with the
    robot's line of the device status and its tasks kept in step."""

    def __init__(self, rig: RobotRig, status: Latest[DeviceStatus]) -> None:
        self.rig = rig
        self.status = status
        self.resting = False  # put to rest by the operator
        self.spawn: Spawn | None = None  # the app's task group, while it runs

    def set_condition(self, condition: Condition) -> None:
        self.rig.set_condition(condition)

    def controller_stats(self) -> dict[str, Any] | None:
        controller = self.rig.controller
        return controller.stats.summary() if controller is not None else None

    async def recheck(self) -> dict[str, Any]:
        return await self.rig.recheck()

    async def restart(self) -> None:
        await self.rig.rest_torque_off()
        await self._up()

    async def rest(self) -> None:
        self.resting = True
        await self.rig.rest_torque_off()
        self._set_online(False, "resting (operator)")

    async def wake(self) -> None:
        await self._up()
        self.resting = False

    async def _up(self) -> None:
        await self.rig.wake()
        assert self.spawn is not None, "the robot's tasks need the app running"
        for coro, name in self.rig.robot_tasks():
            self.spawn(coro, name)
        self._set_online(True, "")

    def _set_online(self, online: bool, detail: str) -> None:
        self.status.set(dataclasses.replace(self.status.get(), robot_online=online, detail=detail))


class App:
    """The installation's one process: builds the clock, the devices, the day and the operator, and wires
    them; runs them as one task group and stops them in reverse."""

    def __init__(
        self,
        config: Config,
        pieces: tuple[Piece, ...],
        options: RunOptions,
        console_sock: socket.socket | None = None,
    ) -> None:
        self.config = config
        self.pieces = pieces
        self.options = options
        self.clock = MonotonicClock(options.speed)
        self.rng = random.Random(options.seed)
        self.screen: Latest[ScreenState] = Latest(ScreenState(ScreenKind.START))
        self.intent: Latest[RobotIntent] = Latest(RobotIntent())  # the game's; the robot reads the day's
        self.status: Latest[DeviceStatus] = Latest(DeviceStatus())
        self.layout = KeyLayout(config.piano)
        self.sound: SoundPlayer | None = None
        self.rest_rad = tuple(math.radians(a) for a in config.robot.rest_deg)
        self.world: SimWorld | None = None
        self.console_sock = console_sock  # bound by `run` (a port in use stopped it there)
        self.camera = CameraTap()
        self.device_faults = FaultBook()
        if config.piano.backend is Backend.SIM:
            self.world = SimWorld(config, pieces, self.clock, self.rng, self.screen.get, options.autoplay)
        self.rig = RobotRig(
            config,
            options.condition,
            self.clock,
            self._robot_intent,
            self.world.head_pose if self.world is not None else lambda: None,
            servo_port=options.servo_port,
            on_offline=self._robot_offline,
            on_online=self._robot_online,
            on_camera=self._camera_status,
            seed=options.seed or 0,
        )
        if console_sock is not None:
            self.rig.frames.subscribe(self.camera)  # the console's camera view
        self.robot = RobotSwitch(self.rig, self.status)
        self.day = Day(
            config,
            pieces,
            options,
            self.clock,
            self.screen,
            self.intent,
            self.robot,
            play_note=self._play_note,
            stop=self.request_stop,
            world=self.world,
            plan=StudyPlan.open(options.study_dir) if options.study_dir is not None else None,
            recording_rig=self.rig,
        )
        self.operator = Operator(self.day, self.robot, keys_enabled=config.operator.enabled)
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
            unconfirmed = self.rig.emergency_stop()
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
        outcome = Outcome(EXIT_FAILED, "ended without a reason")
        self.sound = make_sound_player(self.config.sound)
        # The screen outlives the other tasks: it stays up (and says why) while the robot parks.
        projector = asyncio.ensure_future(self._projector().run())
        projector.add_done_callback(self._task_done)
        try:
            try:
                self.day.open_session(0)  # before the devices, so a start-up failure is in a session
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

                self.robot.spawn = self.operator.spawn = start
                if self.console_sock is not None:
                    start(self._console(self.console_sock), "console")
                await self._start_robot()
                peer = self.rig.bus.peer if self.rig.bus is not None else None
                if self.world is not None and isinstance(peer, SimServoBus):
                    self.world.attach_servos(peer)  # the player sees the simulated arm
                for coro, name in self.rig.tasks():
                    start(coro, name)
                piano = open_piano(self.config.piano, self.clock, self._on_note, self._piano_status)
                start(piano.run(), "piano")
                start(self.day.run(start), "sessions")
                outcome = await self._stop
                for task in reversed(tasks):
                    task.cancel()
        except* Exception as group:  # start-up or a task failed: the robot goes safe, the reason is recorded
            reasons = "; ".join(f"{type(e).__name__}: {e}" for e in group.exceptions)
            full = next((self._out_of_order() for e in group.exceptions if is_disk_full(e)), None)
            outcome = Outcome(EXIT_FAILED, self._failure or full or reasons)
            logger.debug("task failure", exc_info=group)
        finally:
            self.robot.spawn = self.operator.spawn = None
            try:
                await self._stop_robot()
                if self.day.current is not None:
                    self.day.close_session(self.day.current, outcome)
            except OSError as err:  # a full disk: what is left to write is lost, the stopping goes on
                if not is_disk_full(err):
                    raise
                outcome = Outcome(EXIT_FAILED, self._out_of_order())
            finally:
                projector.cancel()
                await asyncio.gather(projector, return_exceptions=True)
            self.sound.close()
            logger.warning("%s", self.day.summary_line())
            for signum in (signal.SIGINT, signal.SIGTERM):  # a second signal may force the exit until here
                loop.remove_signal_handler(signum)
        if outcome.code != EXIT_OK:
            print(f"avantsatie: stopped: {outcome.reason}", file=sys.stderr, flush=True)
        return outcome.code

    # ---- the operator's console -------------------------------------------------------------
    async def _console(self, sock: socket.socket) -> None:
        """Serve the console (its link on stdout); a console that fails is logged, the day goes on."""
        from avantsatie.console.camera import Snapshots
        from avantsatie.console.server import Console, console_url, serve
        from avantsatie.console.status import Sources, StatusReport

        sources = Sources(
            config=self.config,
            day=self.day,
            operator=self.operator,
            device_status=self.status.get,
            screen=self.screen.get,
            bus=lambda: self.rig.bus,
            controller=lambda: self.rig.controller,
            camera=self.camera,
            faults=self.device_faults,
            sessions_folder=self.config.output_path(self.options.session_root),
        )
        console = Console(
            StatusReport(sources),
            Snapshots(self.camera, self.config.camera),
            self.rig.face.get,
            self.operator,
        )
        host = self.options.console[0] if self.options.console is not None else self.config.console.host
        print(f"console: {console_url(sock, host, console)}", flush=True)
        try:
            await serve(console, sock)
        except Exception as err:  # the installation plays on without its console
            logger.error("console: stopped: %s: %s", type(err).__name__, err, exc_info=True)

    # ---- the robot -------------------------------------------------------------------------
    def _robot_intent(self) -> RobotIntent:
        return self.day.robot_intent()

    async def _start_robot(self) -> None:
        """Devices up and the robot at rest before the game starts (a missing servo stops here)."""
        await self.rig.start()
        bus = self.rig.bus
        assert bus is not None
        self.day.log_device_event(
            "robot_ready",
            port=bus.port,
            baud=bus.baud,
            servos=list(bus.servo_ids),
            simulated=bus.peer is not None,
            condition=self.rig.condition.value,
        )

    async def _stop_robot(self) -> None:
        """Rest pose through the filter, then torque off: on every path out of run()."""
        rig = self.rig
        current = self.day.current
        try:
            await asyncio.shield(rig.shutdown())
        finally:
            bus = rig.bus
            if bus is not None:
                self.day.faults += sum(f.serious for f in bus.faults.values())
            if current is not None and bus is not None:
                current.log.write(
                    "robot_stopped",
                    current.clock.now(),  # parked by now: events written meanwhile come before it
                    parked=rig.parked,
                    torque_off_unconfirmed=list(bus.torque_off_unconfirmed),
                    faults={str(i): dataclasses.asdict(f) for i, f in bus.faults.items()},
                )

    def _robot_offline(self, reason: str) -> None:
        status = self.status.get()
        self.status.set(dataclasses.replace(status, robot_online=False, detail=reason))
        self.day.faults += 1
        self.device_faults.record("servos", reason)
        current = self.day.current
        if current is not None:
            current.log.write("robot_offline", current.clock.now(), reason=reason)

    def _robot_online(self, detail: str) -> None:
        """The servos or the board came back within the session (through the motion filter)."""
        status = self.status.get()
        self.status.set(dataclasses.replace(status, robot_online=True, detail=detail))
        current = self.day.current
        if current is not None:
            current.log.write("robot_online", current.clock.now(), detail=detail)

    # ---- devices' glue ---------------------------------------------------------------------
    def _on_note(self, event: NoteEvent) -> None:
        if self.world is not None:
            self.world.note_heard(event)
        self.rig.note_heard(event)  # each key says where the player stands (fused tracking)
        self.day.note(event)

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
        keys = self.config.operator.enabled
        return Projector(
            self.config,
            self.screen.get,
            self.status.get,
            robot_view=self._robot_view_state if world is not None else None,
            headless=self.options.headless,
            record_dir=self.options.record_dir,
            language=self.options.language,
            on_quit=lambda: self.request_stop(EXIT_OK, "window closed"),
            on_operator=self.operator.key if keys else None,
            operator_view=self.operator.view if keys else None,
            on_key_note=world.keyboard_note if world is not None else None,
            on_player_move=world.move_player if world is not None and not world.autoplayed else None,
        )

    def _robot_view_state(self) -> RobotViewState:
        assert self.world is not None
        return self.world.robot_view(
            self.rig.joint_angles_rad,
            self.rig.gaze_target_m,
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

    def _play_note(self, note: int, duration_s: float) -> None:
        if self.sound is not None:
            self.sound.play(note, duration_s)

    def _camera_status(self, connected: bool, detail: str) -> None:
        """The webcam delivers frames again, or stopped (the overlay's banner, and the session says so)."""
        status = self.status.get()
        self.status.set(dataclasses.replace(status, camera_connected=connected, camera_detail=detail))
        if not connected:
            self.device_faults.record("camera", detail)
        self.day.log_device_event("camera_connected" if connected else "camera_disconnected", detail=detail)

    def _piano_status(self, connected: bool, detail: str) -> None:
        self.status.set(dataclasses.replace(self.status.get(), piano_connected=connected, detail=detail))
        if not connected:
            self.device_faults.record("piano", detail)
        self.day.log_device_event("piano_connected" if connected else "piano_disconnected", detail=detail)


def run_app(
    config: Config, pieces: tuple[Piece, ...], options: RunOptions, console_sock: socket.socket | None = None
) -> int:
    """Run the game to its end; returns the exit code. `console_sock`: where to serve the console."""
    app = App(config, pieces, options, console_sock)
    with contextlib.suppress(KeyboardInterrupt):
        return asyncio.run(app.run())
    return EXIT_SIGINT
