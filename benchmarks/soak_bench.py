"""Benchmark: an installation day soaked — the real program, all day, in virtual time, with faults.

One process plays `--sessions` visitors in a row (whole games, leavers, idle gaps of minutes between them)
through the real `App` on the simulated devices — game, robot controller, the servo driver and its twin
(the Dynamixel bus in process, the Adelino board over its pty), the piano's mido backend, the camera twin
and the face tracker — on an event loop whose time is virtual: when nothing is ready and no worker thread
is busy, the loop jumps to its next timer instead of sleeping, so a day takes what its work costs, and no
tick is late because this machine is busy.

Faults are injected on a schedule through the twins' own hooks: the piano unplugged mid-session and
plugged back; the camera lost and back; on the Dynamixel bus (`--protocol dynamixel`), replies dropped,
replies corrupted, and a servo gone long enough that the bus goes offline; on the Adelino board
(`--protocol adelino`: the shipped adelino.toml), the board rebooting (a brown-out: 1.82 s of silence, then
frames) and its USB cable pulled mid-session and plugged back (the port vanishes; the open resets the Uno).
Printed: sessions by outcome, faults injected vs logged, the robot back within the session, events lost,
RSS at sessions 10 / 50 / 100 (growth per session after the warm-up), open files, threads and asyncio tasks
(at the same sessions: flat), controller ticks and missed ticks.

    python benchmarks/soak_bench.py [--sessions 104] [--protocol dynamixel|adelino] [--seed 1] [--dir DIR]

The board twin talks to the real `AdelinoBoard` over its pty, as in every run: the loop waits (really, a
few milliseconds at most) for the bytes the pty's kernel side is still handing over before it jumps.
"""

from __future__ import annotations

import argparse
import asyncio
import collections
import contextlib
import ctypes
import dataclasses
import gc
import json
import os
import random
import selectors
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Coroutine, Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import Any, TypeVar, TypeVarTuple

from avantsatie import app as app_module
from avantsatie import rig as rig_module
from avantsatie.cli import load_all
from avantsatie.clock import Clock
from avantsatie.config import PACKAGE_DATA, Config, FilterConfig, JointConfig, ServosConfig
from avantsatie.devices.camera.factory import open_camera_source
from avantsatie.devices.camera.model import FrameSource
from avantsatie.devices.camera.sim import SimCamera
from avantsatie.devices.piano import sim as sim_piano
from avantsatie.devices.servos.adelino_board import AdelinoBoard
from avantsatie.devices.servos.adelino_sim import SimAdelinoBoard
from avantsatie.devices.servos.bus import ServoBus
from avantsatie.devices.servos.factory import ServoDriver, open_adelino_board
from avantsatie.devices.servos.sim import Fault, SimServoBus
from avantsatie.game.session import read_events
from avantsatie.music.scores import Piece
from avantsatie.sim.player import Strategy
from avantsatie.sim.servo_link import in_process_bus

_T = TypeVar("_T")
_Ts = TypeVarTuple("_Ts")
RESOLUTION_S = 1e-9  # the virtual clock's (as time.monotonic's)
CAMERA_FPS = 2.0
CHECKPOINTS = (10, 50, 100)
WARM_UP = 10  # sessions before the memory is taken as settled
# The day's visitors in turn: mostly people who try a few guesses and leave, some who play it all.
VISITORS = (Strategy.LEAVER, Strategy.PERFECT, Strategy.LEAVER, Strategy.LEAVER, Strategy.HINTS)
GAP_S = (60.0, 300.0)  # nobody at the piano for this long between two visitors (uniform, seeded)


@dataclasses.dataclass(frozen=True)
class Schedule:
    """Which sessions get which fault: every n-th (by session number)."""

    piano: int = 7  # unplugged 20 s into the game, back 15 s later
    camera: int = 11  # lost 10 s in, back 20 s later
    glitches: int = 5  # one dropped reply, then one corrupted reply
    offline: int = 23  # a servo silent for 10 s: the bus gives up, the robot goes offline
    reboot: int = 13  # the Adelino board browns out 15 s in
    cable: int = 17  # the board's cable pulled 25 s in, plugged back 10 s later
    gap_s: tuple[float, float] = GAP_S


# The board's day is run shorter (its twin's 50 state frames a second over a pty cost about three times the
# CPU per game second of the in-process Dynamixel bus), so its faults come more often.
ADELINO_SCHEDULE = Schedule(reboot=3, cable=4)

HANDOVER_STEP_S = 0.0005  # real seconds the loop waits at a time for bytes a pty is handing over
HANDOVER_MAX_S = 0.05  # and at most this long before its next jump (a byte never coming is a fault)


# ---- virtual time -----------------------------------------------------------------------------------
class _VirtualSelector(selectors.DefaultSelector):
    """Never sleeps in real time for a timer: jumps the loop's clock to it (file descriptors that are ready
    now are served first; with nothing scheduled at all it waits, really, for one)."""

    def __init__(self) -> None:
        super().__init__()
        self.loop: VirtualLoop | None = None

    def select(self, timeout: float | None = None) -> list[tuple[selectors.SelectorKey, int]]:
        ready = super().select(0)
        if ready or timeout == 0:
            return ready
        loop = self.loop
        assert loop is not None
        if timeout is None:
            return super().select(None)
        waited_s = 0.0
        while loop.in_flight() and waited_s < HANDOVER_MAX_S:  # the pty's kernel side works in real time
            ready = super().select(HANDOVER_STEP_S)
            if ready:
                return ready
            waited_s += HANDOVER_STEP_S
        loop.virtual_s += timeout
        return []


class VirtualLoop(asyncio.SelectorEventLoop):
    """An event loop whose `time()` is virtual (see `_VirtualSelector`)."""

    def __init__(self) -> None:
        selector = _VirtualSelector()
        super().__init__(selector)
        selector.loop = self
        self.virtual_s = 0.0
        self.in_flight: Callable[[], bool] = lambda: False  # bytes on their way through a pty

    def time(self) -> float:
        return self.virtual_s

    def run_in_executor(
        self, executor: Executor | None, func: Callable[[*_Ts], _T], *args: *_Ts
    ) -> asyncio.Future[_T]:
        """Runs `func` at once, in the loop's thread (as `simulate` does): in virtual time no tick has a
        deadline to miss, and a day must not depend on how this machine schedules its threads."""
        future: asyncio.Future[_T] = self.create_future()
        try:
            future.set_result(func(*args))
        except BaseException as err:
            future.set_exception(err)
        return future


async def in_process_servos(
    servos: ServosConfig,
    joints: Sequence[JointConfig],
    clock: Clock,
    port: str | None = None,
    *,
    on_offline: Callable[[str], None] | None = None,
    on_online: Callable[[str], None] | None = None,
    sim_start_rad: Sequence[float] | None = None,
    park_filter: FilterConfig | None = None,
    control_rate_hz: float = 50.0,
) -> ServoDriver:
    """`open_servo_bus`'s signature, so the rig cannot tell. Dynamixel: the real `ServoBus` and the servo
    twin's own code, packets and physics, without the pty between them (one request at a time would wait
    for a pty's hand-over). Adelino: the real board driver and its twin over their pty, the driver's stall
    guards on the loop's time (nothing stalls in virtual time)."""
    assert port is None, "the soak never drives a real servo port"
    if servos.protocol == "adelino":
        return await open_adelino_board(
            servos,
            joints,
            clock,
            on_offline=on_offline,
            on_online=on_online,
            sim_start_rad=sim_start_rad,
            park_filter=park_filter,
            control_rate_hz=control_rate_hz,
            virtual_wall=clock.now,
        )
    bus = in_process_bus(servos, joints, clock, sim_start_rad)
    return ServoBus(
        servos,
        joints,
        clock,
        bus.port,
        bus._link,
        peer=bus.peer,
        on_offline=on_offline,
        on_online=on_online,
        motion_filter=park_filter,
        control_rate_hz=control_rate_hz,
    )


class LoopClock:
    """The program's clock on the loop's (virtual) time: what `MonotonicClock(1)` is in real time."""

    speed = 1.0

    def __init__(self, speed: float = 1.0) -> None:
        self._loop = asyncio.get_running_loop()

    def now(self) -> float:
        return self._loop.time()  # a float read: safe from the worker threads too

    async def sleep_until(self, t: float) -> None:
        await self.sleep(t - self.now())

    async def sleep(self, dt: float) -> None:
        # At least the clock's resolution: a wait shorter than half a float step of the day's time would
        # wake at the same instant, and a sleeper that checks `now() >= t` would never get there.
        await asyncio.sleep(max(dt, RESOLUTION_S) if dt > 0 else 0.0)


# ---- the day ------------------------------------------------------------------------------------------
@dataclasses.dataclass
class Probe:
    """What is measured after each session closes."""

    session: int
    t_s: float
    rss_kb: int
    trimmed_rss_kb: int  # after malloc_trim: what the process still holds once the allocator gives back
    open_files: int
    threads: int
    tasks: int
    objects: int


@dataclasses.dataclass
class Injected:
    piano_unplugs: int = 0
    camera_losses: int = 0
    dropped_replies: int = 0
    corrupt_replies: int = 0
    bus_offline: int = 0
    board_reboots: int = 0
    cable_pulls: int = 0


def rss_kb() -> int:
    with open("/proc/self/statm", encoding="ascii") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024


def trimmed_rss_kb() -> int:
    """RSS after glibc's malloc_trim(0) hands freed heap pages back to the system. RSS alone cannot tell a
    leak from memory freed but kept by the allocator for reuse (it grows after bursts, then plateaus)."""
    with contextlib.suppress(OSError, AttributeError):  # not glibc: the plain RSS
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    return rss_kb()


def open_files() -> int:
    return len(os.listdir("/proc/self/fd"))


def day_config(protocol: str) -> Path | None:
    """The shipped config for the servo protocol (None: the default, Dynamixel)."""
    return PACKAGE_DATA / "adelino.toml" if protocol == "adelino" else None


def soak_config(config: Config) -> Config:
    """The shipped config on the simulated devices, the camera at 2 frames a second of 320 × 180 (a day
    of 30 fps face detection at 1280 × 720 would cost the benchmark hours; the tracker's path is the same)."""
    config = config.all_sim()
    camera = config.camera.model_copy(update={"fps": CAMERA_FPS, "width": 320, "height": 180})
    return config.model_copy(update={"camera": camera})


class Day:
    """Runs the day and injects its faults; `probes` and `injected` are what it measured and did."""

    def __init__(
        self,
        config: Config,
        sessions: int,
        seed: int,
        root: Path,
        schedule: Schedule = Schedule(),
        visitors: tuple[Strategy, ...] = VISITORS,
    ) -> None:
        self.schedule = schedule
        self.visitors = visitors
        self.config = config
        self.sessions = sessions
        self.rng = random.Random(seed)
        self.root = root
        self.seed = seed
        self.probes: list[Probe] = []
        self.injected = Injected()
        self.app: app_module.App | None = None
        self.camera: FrameSource | None = None
        self._faults: asyncio.Task[None] | None = None
        self._running: set[asyncio.Task[None]] = set()

    def run(self, pieces: tuple[Piece, ...]) -> int:
        config = self.config
        options = app_module.RunOptions(
            condition=config.study.condition,
            participant="visitor",
            headless=True,
            autoplay=self.visitors[0],
            visitors=self.visitors,
            seed=self.seed,
            session_root=self.root,
            sessions=self.sessions,
        )
        real = app_module.MonotonicClock, rig_module.open_camera_source, rig_module.open_servo_bus
        app_module.MonotonicClock = LoopClock  # type: ignore[misc,assignment]
        rig_module.open_camera_source = self._camera_kept  # the rig's own source, kept to unplug it
        rig_module.open_servo_bus = in_process_servos
        try:
            with asyncio.Runner(loop_factory=VirtualLoop) as runner:
                loop = runner.get_loop()
                assert isinstance(loop, VirtualLoop)
                loop.in_flight = self._bytes_in_flight
                return runner.run(self._main(config, pieces, options))
        finally:
            app_module.MonotonicClock, rig_module.open_camera_source, rig_module.open_servo_bus = real  # type: ignore[misc]

    def _bytes_in_flight(self) -> bool:
        """Whether the board's pty is still handing over bytes, either way (the driver's port open)."""
        board = self._board_driver()
        link = board._link if board is not None else None
        sim = board.peer if board is not None else None
        if link is None or not link.alive or not isinstance(sim, SimAdelinoBoard) or not sim.pty.is_open:
            return False
        return sim.pty.in_flight() > 0 or link.bytes_read < sim.pty.bytes_sent

    def _board_driver(self) -> AdelinoBoard | None:
        app = self.app
        bus = app.rig.bus if app is not None and app.rig is not None else None
        return bus if isinstance(bus, AdelinoBoard) else None

    def _camera_kept(self, *args: Any, **kwargs: Any) -> FrameSource:
        self.camera = open_camera_source(*args, **kwargs)
        return self.camera

    async def _main(self, config: Config, pieces: Any, options: app_module.RunOptions) -> int:
        app = app_module.App(config, pieces, options)
        self.app = app
        self._patch(app)
        self._faults = asyncio.create_task(self._inject_forever(app), name="soak-faults")
        try:
            return await app.run()
        finally:
            self._faults.cancel()
            for task in self._running:
                task.cancel()

    def _patch(self, app: app_module.App) -> None:
        """Idle gaps before each visitor (the world's hook), and a probe after each session."""
        world = app.world
        assert world is not None
        new_visitor = world.new_visitor
        rng = self.rng

        def after_a_gap(strategy: Strategy) -> Coroutine[Any, Any, None]:
            gap_s = rng.uniform(*self.schedule.gap_s)

            async def arrive() -> None:
                await app.clock.sleep(gap_s)
                await new_visitor(strategy)

            return arrive()

        world.new_visitor = after_a_gap  # type: ignore[method-assign]
        close = app.day.close_session

        def close_and_probe(current: Any, outcome: Any) -> None:
            close(current, outcome)
            gc.collect()
            self.probes.append(
                Probe(
                    len(self.probes) + 1,
                    app.clock.now(),
                    rss_kb(),
                    trimmed_rss_kb(),
                    open_files(),
                    threading.active_count(),
                    len(asyncio.all_tasks()),
                    len(gc.get_objects()),
                )
            )

        app.day.close_session = close_and_probe  # type: ignore[method-assign]

    async def _inject_forever(self, app: app_module.App) -> None:
        """Per session, by its index: what goes wrong, and when (game seconds into the session)."""
        seen = -1
        while True:
            await asyncio.sleep(1.0)
            current = app.day.current
            if current is None or current.index == seen or not current.game.started:
                continue
            seen = current.index
            n = current.index + 1
            plan = self.schedule
            for every, fault in (
                (plan.piano, self._unplug_piano),
                (plan.camera, self._lose_camera),
                (plan.glitches, self._bus_glitches),
                (plan.offline, self._bus_offline),
                (plan.reboot, self._reboot_board),
                (plan.cable, self._pull_board_cable),
            ):
                if n % every == 0:  # each on its own clock, all within the session's first minute
                    self._running.add(task := asyncio.create_task(fault(app), name="soak-fault"))
                    task.add_done_callback(self._running.discard)

    def _servos(self, app: app_module.App) -> SimServoBus | None:
        bus = app.rig.bus if app.rig is not None else None
        peer = bus.peer if bus is not None else None
        return peer if isinstance(peer, SimServoBus) else None

    async def _unplug_piano(self, app: app_module.App) -> None:
        await asyncio.sleep(20.0)
        sim_piano.unplug()
        self.injected.piano_unplugs += 1
        await asyncio.sleep(15.0)
        sim_piano.plug()

    async def _lose_camera(self, app: app_module.App) -> None:
        source = self.camera
        if not isinstance(source, SimCamera):
            return
        await asyncio.sleep(10.0)
        source.unplug()
        self.injected.camera_losses += 1
        await asyncio.sleep(20.0)
        source.plug()

    async def _bus_glitches(self, app: app_module.App) -> None:
        servos = self._servos(app)
        if servos is None:
            return
        servo_id = servos.servos[self.rng.randrange(len(servos.servos))].servo_id
        servos.inject_fault(servo_id, Fault.NO_REPLY, count=1)
        self.injected.dropped_replies += 1
        await asyncio.sleep(2.0)
        servos.inject_fault(servo_id, Fault.BAD_CRC, count=1)
        self.injected.corrupt_replies += 1

    async def _bus_offline(self, app: app_module.App) -> None:
        servos = self._servos(app)
        if servos is None:
            return
        await asyncio.sleep(5.0)
        servos.inject_fault(servos.servos[0].servo_id, Fault.NO_REPLY)  # until cleared: the bus gives up
        self.injected.bus_offline += 1
        await asyncio.sleep(10.0)
        servos.clear_faults()

    def _board(self) -> SimAdelinoBoard | None:
        board = self._board_driver()
        peer = board.peer if board is not None else None
        return peer if isinstance(peer, SimAdelinoBoard) else None

    async def _reboot_board(self, app: app_module.App) -> None:
        board = self._board()
        if board is None:
            return
        await asyncio.sleep(15.0)
        board.reboot()
        self.injected.board_reboots += 1

    async def _pull_board_cable(self, app: app_module.App) -> None:
        board = self._board()
        if board is None:
            return
        await asyncio.sleep(25.0)
        board.unplug()
        self.injected.cable_pulls += 1
        await asyncio.sleep(10.0)
        board.plug()


def back_within(sessions: list[list[dict[str, Any]]]) -> tuple[int, int]:
    """(robot_offline events, those followed by robot_online in the same session)."""
    offline = back = 0
    for events in sessions:
        types = [e["type"] for e in events]
        for i, kind in enumerate(types):
            if kind == "robot_offline":
                offline += 1
                back += "robot_online" in types[i:]
    return offline, back


# ---- the table -----------------------------------------------------------------------------------------
def day_events(root: Path) -> list[list[dict[str, Any]]]:
    return [read_events(p.parent) for p in sorted(root.glob("*/events.jsonl"))]


def report(day: Day, wall_s: float, code: int) -> str:
    sessions = day_events(day.root)
    summaries = [json.loads(p.read_text()) for p in sorted(day.root.glob("*/summary.json"))]
    outcomes = collections.Counter(s["outcome"] for s in summaries)
    types = collections.Counter(e["type"] for events in sessions for e in events)
    stats = [e for events in sessions for e in events if e["type"] == "controller_stats"]
    stopped = [e for events in sessions for e in events if e["type"] == "robot_stopped"]
    checks = [e for events in sessions for e in events if e["type"] == "robot_check"]
    missed = max((s["missed_ticks"] for s in stats), default=0)
    bus = stopped[-1]["faults"] if stopped else {}
    timeouts = sum(f.get("timeouts", 0) for f in bus.values())
    corrupt = sum(f.get("corrupt_replies", 0) for f in bus.values())
    lost = sum(1 for events in sessions if not events or events[-1]["type"] != "session_end")
    offline, back = back_within(sessions)
    virtual_h = day.probes[-1].t_s / 3600 if day.probes else 0.0
    inj = day.injected
    lines = [
        f"soak ({day.config.servos.protocol}): {len(sessions)} sessions, {virtual_h:.1f} h of virtual time"
        f" in {wall_s / 60:.1f} min"
        f" (exit {code})",
        "",
        "| what | figure |",
        "|---|---|",
        "| sessions by outcome | " + ", ".join(f"{n} {k}" for k, n in sorted(outcomes.items())) + " |",
        f"| piano unplugged (injected / logged) | {inj.piano_unplugs} / {types['piano_disconnected']} |",
        f"| camera lost (injected / logged) | {inj.camera_losses} / {types['camera_disconnected']} |",
        f"| servo replies dropped (injected / timeouts) | {inj.dropped_replies} / {timeouts} |",
        f"| servo replies corrupted (injected / counted) | {inj.corrupt_replies} / {corrupt} |",
        f"| servo bus offline (injected) | {inj.bus_offline} |",
        f"| Adelino board rebooted / cable pulled (injected) | {inj.board_reboots} / {inj.cable_pulls} |",
        f"| robot offline (logged / back within the same session) | {offline} / {back} |",
        f"| robot checks between sessions (restarted) | {types['robot_check']}"
        f" ({sum(1 for e in checks if e.get('restarted'))}) |",
        f"| sessions without their session_end (events lost) | {lost} |",
        f"| controller ticks / missed (cumulative, last controller) | {stats[-1]['ticks'] if stats else 0}"
        f" / {missed} |",
    ]
    by = {p.session: p for p in day.probes}
    lines += [
        "",
        "| after session | game time (h) | RSS (MB) | RSS trimmed (MB) | open files | threads | asyncio tasks"
        " | objects |",
    ]
    lines += ["|---|---|---|---|---|---|---|---|"]
    for n in (1, *CHECKPOINTS, len(day.probes)):
        p = by.get(n)
        if p is not None:
            lines.append(
                f"| {n} | {p.t_s / 3600:.2f} | {p.rss_kb / 1024:.1f} | {p.trimmed_rss_kb / 1024:.1f}"
                f" | {p.open_files} | {p.threads}"
                f" | {p.tasks}"
                f" | {p.objects} |"
            )
    settled = [p for p in day.probes if p.session >= WARM_UP]
    if len(settled) >= 2:
        span = settled[-1].session - settled[0].session
        lines.append("")
        for name, grown_kb in (
            ("RSS", settled[-1].rss_kb - settled[0].rss_kb),
            ("RSS trimmed", settled[-1].trimmed_rss_kb - settled[0].trimmed_rss_kb),
        ):
            lines.append(
                f"{name} growth after session {WARM_UP}: {grown_kb} KB over {span} sessions"
                f" ({grown_kb / span:.1f} KB/session)"
            )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--sessions", type=int, default=104)
    parser.add_argument(
        "--protocol", choices=("dynamixel", "adelino"), default="dynamixel", help="the robot's servo protocol"
    )
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--dir", type=Path, default=None, help="where the day's session folders go")
    args = parser.parse_args(argv)
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    config, pieces = load_all(day_config(args.protocol))
    with tempfile.TemporaryDirectory(prefix="soak-") as tmp:
        root = args.dir or Path(tmp) / "sessions"
        schedule = ADELINO_SCHEDULE if args.protocol == "adelino" else Schedule()
        day = Day(soak_config(config), args.sessions, args.seed, root, schedule)
        start = time.monotonic()
        code = day.run(pieces)
        print(report(day, time.monotonic() - start, code))
    return 0 if code == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
