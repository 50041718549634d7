"""Simulated studies through the real robot (docs/design.md §8 ◆): many simulated participants per condition.

Each session plays the real game (Game + GameRunner) and the real robot stack — the condition's
controller (ERIK / EBPS / Control posture synthesis, gaze arbiter, nod and breathing layers, motion
filter) writing through the real `ServoBus` to the simulated X-series servos (the pty twin's code and
physics, in-process: servo_link.py) — on a ManualClock (`StudyClock`, which skips idle loop turns)
that the driver advances tick by tick as fast as the CPU allows. The simulated player sees the
servos' present positions, never the game's intent.

The face the robot tracks is the player's true head (the camera and its detector are not part of a
simulated study: 30 detections a second would cost more than the rest of the session together);
`senses=` swaps that for other senses (sim/tracking.py: the simulated camera and the real detector).
Sessions run in worker processes (one per core by default) and write session folders like real ones,
with `sim_world.csv` (the player's head and gaze) and `servo_goals.csv` (the joint commands).
"""

from __future__ import annotations

import asyncio
import math
import multiprocessing
import os
import random
import selectors
import statistics
import tempfile
import threading
from collections.abc import Callable, Coroutine, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from avantsatie.clock import Clock, ManualClock
from avantsatie.config import Condition, Config
from avantsatie.devices.servos.goal_log import SERVO_GOALS_FILE, GoalLog
from avantsatie.devices.servos.sim import SimServoBus
from avantsatie.game.measures import LevelMeasures
from avantsatie.game.runner import GameRunner
from avantsatie.game.session import SessionLog
from avantsatie.game.state import Game
from avantsatie.latest import Latest
from avantsatie.messages import FaceTarget, NoteEvent, RobotIntent, ScreenKind, ScreenState
from avantsatie.music.scores import Piece
from avantsatie.robot.controller import Controller
from avantsatie.sim.player import Strategy
from avantsatie.sim.servo_link import in_process_bus
from avantsatie.sim.world import SimWorld

LIMIT_S = 4 * 3600.0  # a session still playing after this much game time is stopped (incomplete)

Progress = Callable[[int, int], None]


@dataclass(frozen=True, slots=True)
class SimulatedSession:
    condition: Condition
    participant: str
    seed: int
    levels: tuple[LevelMeasures, ...]
    folder: Path | None
    completed: bool = True
    learned: bool = False  # the player came to trust what it learned of the robot
    late_solves: int = 0

    @property
    def wrong_total(self) -> int:
        return sum(m.wrong_total for m in self.levels)


class InlineExecutor(Executor):
    """Runs the controller's posture solve at once, in the loop's thread: in virtual time no tick has a
    deadline to miss, and the session must not depend on how threads happen to be scheduled."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        future: Future[Any] = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as err:
            future.set_exception(err)
        return future


async def _settle(rounds: int = 5) -> None:
    """Up to `rounds` loop turns, fewer once nothing else is ready (see `StudyClock`)."""
    ready = asyncio.get_running_loop()._ready  # type: ignore[attr-defined]
    for _ in range(rounds):
        if not ready:
            return
        await asyncio.sleep(0)


class StudyClock(ManualClock):
    """A `ManualClock` that stops settling as soon as nothing else is ready to run.

    `ManualClock.advance` yields five loop turns before and after waking each sleeper, so that the
    woken task reaches its next await first; most of those turns find nothing to run. This one ends
    a settle early when the loop has no other callback ready (so the remaining turns could only
    have run this task again), and never yields more turns: the same callbacks run in the same
    order, in a third of the loop turns. Reads the loop's ready queue (CPython's `_ready`).
    """

    _settle = staticmethod(_settle)


@dataclass(frozen=True, slots=True)
class SessionView:
    """What a simulated session shows its senses: the room, the game clock, the screen, the intent."""

    world: SimWorld
    clock: Clock
    screen: Callable[[], ScreenState]
    intent: Callable[[], RobotIntent]


class Senses(Protocol):
    """What the robot senses of the player in a simulated session, and what watches it tick by tick."""

    def face(self) -> FaceTarget | None:
        """What the controller follows when it face-tracks (read once per tick)."""
        ...

    def note(self, event: NoteEvent) -> None:
        """A key of the floor piano, as the game hears it."""
        ...

    def tasks(self) -> list[tuple[Coroutine[Any, Any, None], str]]:
        """Coroutines to run beside the robot (a camera, for instance)."""
        ...

    def tick(self, controller: Controller) -> None:
        """Called after each controller period, once its commands are out."""
        ...

    @property
    def done(self) -> bool:
        """True to end the session before the game does (it is then incomplete)."""
        ...


class TrueHead:
    """The study's senses: the player's true eyes, every tick, and nothing else."""

    def __init__(self, view: SessionView) -> None:
        self.view = view

    def face(self) -> FaceTarget | None:
        head = self.view.world.head_m()
        return FaceTarget(head, self.view.clock.now()) if head is not None else None

    def note(self, event: NoteEvent) -> None:
        return None

    def tasks(self) -> list[tuple[Coroutine[Any, Any, None], str]]:
        return []

    def tick(self, controller: Controller) -> None:
        return None

    @property
    def done(self) -> bool:
        return False


def study_config(config: Config) -> Config:
    """The config a simulated study runs: the controller at `sim.study_control_rate_hz`."""
    robot = config.robot.model_copy(update={"control_rate_hz": config.sim.study_control_rate_hz})
    return config.model_copy(update={"robot": robot})


def participant_id(condition: Condition, index: int) -> str:
    """Unique across conditions: `sim-erik-001`."""
    return f"sim-{condition.value}-{index + 1:03d}"


async def simulate_session(
    config: Config,
    pieces: tuple[Piece, ...],
    condition: Condition,
    strategy: Strategy,
    seed: int,
    participant: str,
    session_root: Path | None,
    limit_s: float = LIMIT_S,
    senses: Callable[[SessionView], Senses] = TrueHead,
) -> SimulatedSession:
    """One whole game through the robot in virtual time; the folder is kept only with `session_root`.

    `senses` builds what the robot senses of the player (default: its true head, `TrueHead`)."""
    config = study_config(config)
    clock = StudyClock()
    screen: Latest[ScreenState] = Latest(ScreenState(ScreenKind.START))
    intent: Latest[RobotIntent] = Latest(RobotIntent())
    with tempfile.TemporaryDirectory() as scratch:
        root = session_root if session_root is not None else Path(scratch)
        session = SessionLog.create(root, participant, condition.value, seed, config.digest, durable=False)
        session.write(
            "session_start",
            0.0,
            participant=participant,
            condition=condition.value,
            seed=seed,
            strategy=strategy.value,
            simulated_study=True,
            control_rate_hz=config.robot.control_rate_hz,
            servo_step_s=config.sim.study_servo_step_s,
            config=str(config.source),
            config_digest=config.digest,
        )
        game = Game(pieces, config.game, config.piano, condition)
        runner = GameRunner(game, clock, session, screen, intent, lambda note, duration: None)

        def press(note: int, on: bool) -> None:
            event = NoteEvent(note, 100 if on else 0, 1, on, clock.now())
            runner.note(event)
            sensed.note(event)

        world = SimWorld(config, pieces, clock, random.Random(seed), screen.get, strategy, press_key=press)
        sensed = senses(SessionView(world, clock, screen.get, intent.get))
        rest = [math.radians(a) for a in config.robot.rest_deg]
        bus = in_process_bus(
            config.servos, config.robot.joints, clock, start_rad=rest, step_s=config.sim.study_servo_step_s
        )
        await bus.start()
        servos = bus.peer
        assert isinstance(servos, SimServoBus)
        world.attach_servos(servos)
        goals = GoalLog(clock.now, len(config.robot.joints))

        controller = Controller.for_condition(
            config,
            condition,
            goals.sink(bus),
            clock,
            intent.get,
            sensed.face,
            initial_rad=bus.present_rad,
            executor=InlineExecutor(),
        )
        game_task = asyncio.create_task(runner.run(), name="game")
        others = [
            asyncio.create_task(controller.run(), name="controller"),
            asyncio.create_task(bus.run_status_polls(), name="servo-status"),
            *(asyncio.create_task(coro, name=name) for coro, name in world.tasks()),
            *(asyncio.create_task(coro, name=name) for coro, name in sensed.tasks()),
        ]
        period = 1.0 / config.robot.control_rate_hz
        try:
            while not game_task.done() and clock.now() < limit_s and not sensed.done:
                await clock.advance(period)
                sensed.tick(controller)
                for task in others:  # a failing robot task fails the session, as it fails the app
                    failure = task.exception() if task.done() and not task.cancelled() else None
                    if failure is not None:
                        raise failure
        finally:
            for task in others:
                task.cancel()
            await asyncio.gather(*others, return_exceptions=True)
            if not game_task.done():
                game_task.cancel()
            await asyncio.gather(game_task, return_exceptions=True)
            await bus.close()
            goals.torque_off([i in set(bus.torque_off_unconfirmed) for i in bus.servo_ids])
            session.write("controller_stats", clock.now(), **controller.stats.summary())
            player = world.player
            learned = player is not None and player.reads_robot and player.learner.trusted
            session.write_summary(
                game.measures,
                completed=game.is_over,
                strategy=strategy.value,
                exit_reason="game completed" if game.is_over else f"stopped at {clock.now():.0f} s",
                player_reads_robot=player is not None and player.reads_robot,
                player_learned_hints=learned,
            )
            world.write_csv(session.folder / "sim_world.csv")
            goals.write(session.folder / SERVO_GOALS_FILE, [j.name for j in config.robot.joints])
            session.close()
        return SimulatedSession(
            condition,
            participant,
            seed,
            tuple(game.measures),
            session.folder if session_root is not None else None,
            completed=game.is_over,
            learned=learned,
            late_solves=controller.stats.late_solves,
        )


@dataclass(frozen=True, slots=True)
class _Job:
    condition: Condition
    index: int
    seed: int

    @property
    def participant(self) -> str:
        return participant_id(self.condition, self.index)


class VirtualTimeSelector(selectors.DefaultSelector):
    """The selector of a session's event loop: no system call when the loop asks without waiting.

    The loop polls its selector with a zero timeout whenever callbacks are ready, which in virtual
    time is every one of the ~35 loop turns per controller tick; a simulated session has no file
    descriptor but the loop's own wake-up pipe, so those polls can only return nothing. A wait with
    a timeout (nothing ready) still goes to the real selector.
    """

    def select(self, timeout: float | None = None) -> list[tuple[selectors.SelectorKey, int]]:
        if timeout is not None and timeout <= 0:
            return []
        return super().select(timeout)


class VirtualTimeLoop(asyncio.SelectorEventLoop):
    """A session's event loop: the `VirtualTimeSelector`, and no wake-up byte from the loop's own thread.

    `call_soon_threadsafe` writes a byte to the loop's self-pipe so that a loop blocked in `select` wakes
    up. The posture solve's future (`InlineExecutor`, through `run_in_executor`) completes that way every
    controller tick, from the loop's own thread, while the loop runs: nothing is blocked, the callback is
    queued either way, and the byte (one `send` system call) only fills a pipe that the zero-timeout
    polls never read. Writes from any other thread still go through. Reads CPython's `_thread_id`.
    """

    def __init__(self) -> None:
        super().__init__(VirtualTimeSelector())

    def _write_to_self(self) -> None:
        if self._thread_id == threading.get_ident():  # type: ignore[attr-defined]
            return
        super()._write_to_self()  # type: ignore[misc]


def run_virtual(main: Coroutine[Any, Any, SimulatedSession]) -> SimulatedSession:
    """`asyncio.run` on a `VirtualTimeLoop`."""
    with asyncio.Runner(loop_factory=VirtualTimeLoop) as runner:
        return runner.run(main)


def _run_job(
    config: Config, pieces: tuple[Piece, ...], strategy: Strategy, job: _Job, session_root: Path | None
) -> SimulatedSession:
    """One session in a worker process (its own event loop)."""
    return run_virtual(
        simulate_session(config, pieces, job.condition, strategy, job.seed, job.participant, session_root)
    )


def simulate_study(
    config: Config,
    pieces: tuple[Piece, ...],
    conditions: Sequence[Condition],
    participants: int,
    strategy: Strategy,
    seed: int,
    session_root: Path | None = None,
    progress: Progress | None = None,
    jobs: int | None = None,
) -> list[SimulatedSession]:
    """`participants` sessions per condition (participant i uses seed + i in every condition), on `jobs`
    worker processes (default: one per core; 1 runs them here, one after another). Results in job order."""
    plan = [_Job(c, i, seed + i) for c in conditions for i in range(participants)]
    workers = min(len(plan), jobs if jobs is not None else (os.cpu_count() or 1))
    results: dict[_Job, SimulatedSession] = {}
    if workers <= 1:
        for job in plan:
            results[job] = _run_job(config, pieces, strategy, job, session_root)
            if progress is not None:
                progress(len(results), len(plan))
        return [results[job] for job in plan]
    context = multiprocessing.get_context("spawn")  # no fork of a process that may hold threads
    with ProcessPoolExecutor(workers, mp_context=context) as pool:
        futures = {pool.submit(_run_job, config, pieces, strategy, job, session_root): job for job in plan}
        for future in as_completed(futures):
            results[futures[future]] = future.result()
            if progress is not None:
                progress(len(results), len(plan))
    return [results[job] for job in plan]


def study_table(results: Sequence[SimulatedSession]) -> str:
    """Mean ± SD of each measure per condition and level, as a Markdown table."""

    def cell(values: list[float], digits: int) -> str:
        mean = statistics.fmean(values)
        sd = statistics.stdev(values) if len(values) > 1 else 0.0
        return f"{mean:.{digits}f} ± {sd:.{digits}f}"

    rows = [
        "| condition | level | n | time_s (mean ± SD) | wrong_hot (mean ± SD) | wrong_cold (mean ± SD)"
        " | wrong_total (mean ± SD) |",
        "|---|---|---|---|---|---|---|",
    ]
    conditions = list(dict.fromkeys(r.condition for r in results))
    for condition in conditions:
        group = [r for r in results if r.condition is condition]
        for level in range(len(group[0].levels)):
            ms = [r.levels[level] for r in group if len(r.levels) > level]
            rows.append(
                f"| {condition.value} | {level + 1} | {len(ms)} | {cell([m.time_s for m in ms], 1)} |"
                f" {cell([m.wrong_hot for m in ms], 1)} | {cell([m.wrong_cold for m in ms], 1)} |"
                f" {cell([m.wrong_total for m in ms], 1)} |"
            )
    return "\n".join(rows)


@dataclass(frozen=True, slots=True)
class Comparison:
    """A two-sided Mann–Whitney U test of wrong_total (summed over levels) between two conditions."""

    first: Condition
    second: Condition
    u: float
    p: float
    first_median: float
    second_median: float


def compare_wrong_totals(results: Sequence[SimulatedSession]) -> list[Comparison]:
    """Every pair of the conditions present, in the order erik–control, ebps–control, erik–ebps."""
    from scipy.stats import mannwhitneyu  # the `study` extra

    groups = {c: [r.wrong_total for r in results if r.condition is c] for c in Condition}
    pairs = [
        (Condition.ERIK, Condition.CONTROL),
        (Condition.EBPS, Condition.CONTROL),
        (Condition.ERIK, Condition.EBPS),
    ]
    out = []
    for a, b in pairs:
        if len(groups[a]) > 0 and len(groups[b]) > 0:
            test = mannwhitneyu(groups[a], groups[b], alternative="two-sided")
            out.append(
                Comparison(
                    a,
                    b,
                    float(test.statistic),
                    float(test.pvalue),
                    statistics.median(groups[a]),
                    statistics.median(groups[b]),
                )
            )
    return out


def comparison_table(comparisons: Sequence[Comparison]) -> str:
    """wrong_total's median per condition (a column each, headed by the condition), then one row per
    test, the pair named in the row: no header that says "median" without saying whose."""
    medians: dict[Condition, float] = {}
    for c in comparisons:
        medians.setdefault(c.first, c.first_median)
        medians.setdefault(c.second, c.second_median)
    shown = [c for c in Condition if c in medians]
    rows = [
        "| wrong_total per session | " + " | ".join(f"{c.value}" for c in shown) + " |",
        "|---" * (len(shown) + 1) + "|",
        "| median | " + " | ".join(f"{medians[c]:.1f}" for c in shown) + " |",
        "",
        "| Mann–Whitney U of wrong_total (two-sided) | U | p |",
        "|---|---|---|",
    ]
    rows += [f"| {c.first.value} vs {c.second.value} | {c.u:.1f} | {c.p:.4f} |" for c in comparisons]
    return "\n".join(rows)


SIMULATE_CSV_HEADER = (
    "participant",
    "condition",
    "seed",
    "completed",
    "level",
    "time_s",
    "wrong_hot",
    "wrong_cold",
    "wrong_total",
)


def study_csv(results: Sequence[SimulatedSession]) -> str:
    """`simulate --csv`: one row per simulated session and level, full precision, for machines."""
    import csv
    import io

    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(SIMULATE_CSV_HEADER)
    for r in results:
        for m in r.levels:
            writer.writerow(
                (
                    r.participant,
                    r.condition.value,
                    r.seed,
                    r.completed,
                    m.level,
                    round(m.time_s, 6),
                    m.wrong_hot,
                    m.wrong_cold,
                    m.wrong_total,
                )
            )
    return buffer.getvalue()
