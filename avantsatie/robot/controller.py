"""The fixed-rate robot controller: latest intent and face → one sync-write of every joint per tick.

Per tick (docs/design.md §3): the gaze arbiter picks the target and direction → the posture
synthesizer (ERIK, EBPS or Control) → the nod and breathing layers → the motion filter (which
clamps to the joint limits last) → one `write_goals` call with all joints.

Ticks fall on absolute deadlines of the injected clock (`clock.ticks`); a missed tick is skipped and
counted, and the filter is stepped once per period that passed, so motion keeps real time.

The solve runs in a worker thread. A tick waits for it until its budget (`solve_budget` of the
period after the deadline, on the same clock); a solve not done by then leaves the tick with the
last solution, and its result is used by the next tick — the loop never stalls on the solver, and
never runs two solves at once. A thread rather than a time-bounded solve because ERIK has no
deadline parameter and an interrupted iteration has no valid answer, while a finished late one does.

A solver that keeps failing (`max_solve_failures` in a row) is a fault like a bus failure: the controller
stops ticking, parks the robot at rest through the filter (no solve needed) and reports the fault to
`on_fault` (the rig takes the robot offline: torque off, "robot offline" on screen, a session event).
Statistics are bounded for an all-day run: percentiles over the latest `STATS_WINDOW` ticks, maxima and
means over the whole run.
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
from collections.abc import Awaitable, Callable, Sequence
from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from avantsatie.clock import Clock, Tick, ticks
from avantsatie.config import Condition, Config
from avantsatie.messages import FaceTarget, RobotIntent, Vec3
from avantsatie.robot import Chain
from avantsatie.robot.gaze import GazeArbiter, GazeGeometry
from avantsatie.robot.layers import (
    Breathing,
    ExpressionBlend,
    ExpressionMix,
    Nod,
    add_within_limits,
    parallel_pairs,
)
from avantsatie.robot.motion_filter import MotionFilter
from avantsatie.robot.synthesis import PostureSynthesizer, make_synthesizer

logger = logging.getLogger(__name__)

FloatArray = npt.NDArray[np.float64]

PARK_TOLERANCE_RAD = math.radians(0.2)
# Wake this early for each tick and yield to the loop until the deadline (epoll's 1 ms resolution).
PRECISE_WAKE_S = 0.0015
STATS_WINDOW = 3000  # samples (a minute at 50 Hz) behind each percentile; the whole run's memory stays flat
MAX_SOLVE_FAILURES = 25  # solves failing in a row (half a second at 50 Hz) before the robot goes offline
CPU_SAMPLE_EVERY = 8  # ticks: the CPU per tick is measured on one in this many


def _no_cpu() -> float:
    return 0.0


class JointSink(Protocol):
    """Where the joint commands go: the servo bus (one sync write per call), or a test's recorder."""

    async def write_goals(self, angles_rad: Sequence[float]) -> object: ...


class Samples:
    """Seconds measured once per tick: the latest `size` in a ring (for percentiles), and the whole run's
    count, sum and maximum — constant memory however long the installation runs."""

    def __init__(self, size: int = STATS_WINDOW) -> None:
        if size < 1:
            raise ValueError(f"window size {size} (expected at least 1)")
        self._ring = np.zeros(size, dtype=np.float64)
        self.count = 0
        self.total_s = 0.0
        self.max_s = 0.0

    def append(self, value_s: float) -> None:
        self._ring[self.count % len(self._ring)] = value_s
        self.count += 1
        self.total_s += value_s
        self.max_s = max(self.max_s, value_s)

    def __len__(self) -> int:
        """How many samples the window holds now (at most its size)."""
        return min(self.count, len(self._ring))

    def percentile_ms(self, q: float) -> float:
        """The q-th percentile of the window, in milliseconds (0 before the first sample)."""
        return float(np.percentile(self._ring[: len(self)], q)) * 1e3 if self.count else 0.0

    @property
    def mean_ms(self) -> float:
        """The whole run's mean, in milliseconds."""
        return self.total_s / self.count * 1e3 if self.count else 0.0


@dataclass
class ControllerStats:
    """What the controller measured: ticks, skipped ticks, lateness (jitter), solve and CPU time per tick."""

    period_s: float
    ticks: int = 0
    missed: int = 0
    late_solves: int = 0
    solve_errors: int = 0
    write_errors: int = 0
    lateness_s: Samples = field(default_factory=Samples)
    solve_s: Samples = field(default_factory=Samples)
    cpu_s: Samples = field(default_factory=Samples)

    def summary(self) -> dict[str, float | int]:
        """Numbers for the log and the session (milliseconds, rounded): p50/p99 of the latest window,
        max and mean of the whole run."""
        cpu_mean_ms = self.cpu_s.mean_ms
        return {
            "ticks": self.ticks,
            "missed_ticks": self.missed,
            "late_solves": self.late_solves,
            "solve_errors": self.solve_errors,
            "write_errors": self.write_errors,
            "jitter_p50_ms": round(self.lateness_s.percentile_ms(50), 3),
            "jitter_p99_ms": round(self.lateness_s.percentile_ms(99), 3),
            "jitter_max_ms": round(self.lateness_s.max_s * 1e3, 3),
            "solve_p50_ms": round(self.solve_s.percentile_ms(50), 3),
            "solve_p99_ms": round(self.solve_s.percentile_ms(99), 3),
            "solve_max_ms": round(self.solve_s.max_s * 1e3, 3),
            "cpu_mean_ms": round(cpu_mean_ms, 3),
            "cpu_p99_ms": round(self.cpu_s.percentile_ms(99), 3),
            "cpu_share_of_period": round(cpu_mean_ms / (self.period_s * 1e3), 4),
        }

    def log_line(self) -> str:
        s = self.summary()
        return (
            f"{s['ticks']} ticks, {s['missed_ticks']} missed, {s['late_solves']} late solves;"
            f" jitter p99 {s['jitter_p99_ms']:.2f} ms, solve p99 {s['solve_p99_ms']:.2f} ms,"
            f" CPU {s['cpu_mean_ms']:.2f} ms/tick ({100 * s['cpu_share_of_period']:.1f}% of the period)"
        )


@dataclass(frozen=True, slots=True)
class _Solved:
    angles_rad: FloatArray
    wall_s: float
    cpu_s: float


class Controller:
    """Drives the robot at `config.robot.control_rate_hz` until stopped; `park()` then brings it to rest.

    `intent_source` and `face_source` return the latest values (e.g. `Latest.get`); they are read once
    per tick and never block. `initial_rad` is where the joints are now (the bus's present position),
    so the first commands start from there; default: the rest posture. `on_fault(reason)` is awaited
    after the robot has parked because the solver kept failing (`fault` says why; None until then).
    """

    def __init__(
        self,
        config: Config,
        synthesizer: PostureSynthesizer,
        sink: JointSink,
        clock: Clock,
        intent_source: Callable[[], RobotIntent],
        face_source: Callable[[], FaceTarget | None],
        *,
        initial_rad: Sequence[float] | None = None,
        solve_budget: float = 0.6,
        stats_every_s: float = 5.0,
        executor: Executor | None = None,
        max_solve_failures: int = MAX_SOLVE_FAILURES,
        on_fault: Callable[[str], Awaitable[None]] | None = None,
        park_timeout_s: float = 5.0,
    ) -> None:
        if not 0.0 < solve_budget <= 1.0:
            raise ValueError(
                f"solve_budget is {solve_budget!r} (expected a fraction of the period, 0 < b ≤ 1)"
            )
        robot = config.robot
        self.chain = Chain.from_config(robot)
        self.synthesizer = synthesizer
        self.sink = sink
        self.clock = clock
        self.period_s = 1.0 / robot.control_rate_hz
        self.solve_budget = solve_budget
        self.stats_every_s = stats_every_s
        self.rest_rad = np.radians(np.asarray(robot.rest_deg, dtype=np.float64))
        start = self.rest_rad if initial_rad is None else self.chain.clamp(initial_rad)
        self.motion = MotionFilter.from_config(
            robot.filter, self.chain.min_rad, self.chain.max_rad, robot.control_rate_hz, start
        )
        self.gaze = GazeArbiter(GazeGeometry.from_config(config), robot.gaze)
        self.blend = ExpressionBlend(robot.gaze.expression_blend_s)
        self.nod = Nod.from_config(robot.nod)
        self.breathing = Breathing.from_config(robot.breathing)
        self._parallel = parallel_pairs([j.axis for j in self.chain.joints])
        self.stats = ControllerStats(self.period_s)
        self.output_rad: FloatArray = np.array(start, dtype=np.float64)
        self.mix: ExpressionMix = self.blend.mix(0.0)
        self._intent_source = intent_source
        self._face_source = face_source
        self._solution = np.array(start, dtype=np.float64)
        self._pending: asyncio.Future[_Solved] | None = None
        self._cpu_now: Callable[[], float] = time.thread_time  # this tick's CPU clock (`step`)
        self._own_executor = executor is None  # then one worker thread per run(), shut down when it ends
        self._executor: Executor | None = executor
        self._eye_m: Vec3 = self._face_position(self.output_rad)
        self._stop = asyncio.Event()
        self._idle = asyncio.Event()
        self._idle.set()
        self._next_log = -math.inf
        self.max_solve_failures = max_solve_failures
        self.fault: str | None = None
        self._failures_in_a_row = 0
        self._on_fault = on_fault
        self._park_timeout_s = park_timeout_s
        self._parking = asyncio.Lock()

    @classmethod
    def for_condition(
        cls,
        config: Config,
        condition: Condition | str,
        sink: JointSink,
        clock: Clock,
        intent_source: Callable[[], RobotIntent],
        face_source: Callable[[], FaceTarget | None],
        **options: object,
    ) -> Controller:
        """A controller with the condition's synthesizer (`make_synthesizer`)."""
        synthesizer = make_synthesizer(condition, config)
        return cls(config, synthesizer, sink, clock, intent_source, face_source, **options)  # type: ignore[arg-type]

    async def run(self) -> None:
        """Tick until `stop()` (or cancellation), or until the solver keeps failing: then park, `on_fault`."""
        if self.fault is not None:
            return  # a faulted controller stays stopped: the robot is offline
        self._stop.clear()
        self._idle.clear()
        try:
            async for tick in ticks(self.clock, self.period_s, precise_s=PRECISE_WAKE_S):
                if self._stop.is_set() or self.fault is not None:
                    break
                await self.step(tick)
        finally:
            if self._own_executor and self._executor is not None:
                self._executor.shutdown(wait=False, cancel_futures=True)
                self._executor = None
                self._pending = None
            self._idle.set()
            logger.info("controller stopped: %s", self.stats.log_line())
        if self.fault is not None:
            logger.error("robot offline: %s; parking at rest", self.fault)
            await self.park(self._park_timeout_s)
            if self._on_fault is not None:
                await self._on_fault(self.fault)

    def stop(self) -> None:
        self._stop.set()

    @property
    def solving(self) -> bool:
        """Whether a solve is still running in the worker (it missed its tick's budget)."""
        return self._pending is not None and not self._pending.done()

    async def step(self, tick: Tick) -> FloatArray:
        """One tick: arbiter → synthesizer → layers → filter → one write. Returns the joints commanded."""
        # The CPU a tick takes, on every CPU_SAMPLE_EVERY-th tick: reading a thread's CPU time is a system
        # call (tens of µs under load, six per tick), the wall clock is not.
        self._cpu_now = time.thread_time if tick.index % CPU_SAMPLE_EVERY == 0 else _no_cpu
        cpu_start = self._cpu_now()
        now = tick.deadline
        intent = self._intent_source()
        face = self._face_source()
        self.nod.follow(intent.nod_seq, now)
        self.mix = self.blend.update(intent.expression, now)
        direction = self.gaze.update(now, intent.gaze, face, self._eye_m)
        cpu = self._cpu_now() - cpu_start
        posture, solve_cpu = await self._solve(
            self.mix, direction, tick.deadline + self.solve_budget * self.period_s
        )
        cpu_start = self._cpu_now()
        lo, hi = self.chain.min_rad, self.chain.max_rad
        nodded = add_within_limits(posture, self.nod.offsets(now), lo, hi, self._parallel)
        setpoint = np.minimum(np.maximum(nodded + self.breathing.offsets(now), lo), hi)  # np.clip, cheaper
        for _ in range(tick.skipped + 1):  # a skipped tick's period still passed for the joints
            self.output_rad = self.motion.step(setpoint)
        self._eye_m = self._face_position(self.output_rad)
        cpu += self._cpu_now() - cpu_start
        await self._write(self.output_rad)
        self._record(tick, cpu + solve_cpu if self._cpu_now is not _no_cpu else None)
        return self.output_rad

    async def park(self, timeout_s: float = 5.0) -> bool:
        """Stop ticking, then move to the rest posture through the filter; True once there and still.

        Gives up after `timeout_s` (game seconds), logging where the joints were, and returns False.
        One park at a time (a fault's and the shutdown's may overlap).
        """
        self.stop()
        await self._idle.wait()
        async with self._parking:
            return await self._park(timeout_s)

    async def _park(self, timeout_s: float) -> bool:
        start = self.clock.now()
        async for tick in ticks(self.clock, self.period_s):
            for _ in range(tick.skipped + 1):
                self.output_rad = self.motion.step(self.rest_rad)
            self._eye_m = self._face_position(self.output_rad)
            await self._write(self.output_rad)
            if self.motion.at_rest_on(self.rest_rad, PARK_TOLERANCE_RAD):
                logger.info("robot parked at rest")
                return True
            if self.clock.now() - start > timeout_s:
                logger.warning(
                    "robot not at rest after %.1f s (joints at %s deg); leaving it there",
                    timeout_s,
                    np.round(np.degrees(self.output_rad), 1).tolist(),
                )
                return False
        return False  # pragma: no cover - ticks() never ends

    async def _solve(
        self, mix: ExpressionMix, direction: Vec3, budget_deadline: float
    ) -> tuple[FloatArray, float]:
        """The posture for this tick and the solve's CPU seconds (0 when the last solution is kept)."""
        if self._pending is None:
            if self._executor is None:
                self._executor = ThreadPoolExecutor(1, "posture-solve")
            loop = asyncio.get_running_loop()
            self._pending = loop.run_in_executor(self._executor, self._timed_solve, dict(mix), direction)
        if not self._pending.done():
            budget: asyncio.Future[Any] = asyncio.ensure_future(self.clock.sleep_until(budget_deadline))
            try:
                await asyncio.wait({self._pending, budget}, return_when=asyncio.FIRST_COMPLETED)
            finally:
                budget.cancel()
        if not self._pending.done():
            self.stats.late_solves += 1
            return self._solution, 0.0
        pending, self._pending = self._pending, None
        try:
            solved = pending.result()
        except Exception as err:
            self.stats.solve_errors += 1
            self._failures_in_a_row += 1
            run = self._failures_in_a_row
            errors = self.stats.solve_errors
            if errors == 1 or errors % 500 == 0:
                logger.exception("posture synthesis failed (%d so far); keeping the last posture", errors)
            if run >= self.max_solve_failures and self.fault is None:
                last = f"{type(err).__name__}: {err}"
                self.fault = f"posture synthesis failed {run} times in a row, last: {last}"
            return self._solution, 0.0
        self._failures_in_a_row = 0
        self._solution = solved.angles_rad
        self.stats.solve_s.append(solved.wall_s)
        return self._solution, solved.cpu_s

    def _timed_solve(self, mix: ExpressionMix, direction: Vec3) -> _Solved:
        cpu_now = self._cpu_now
        wall, cpu = time.perf_counter(), cpu_now()
        angles = self.chain.clamp(self.synthesizer.synthesize(mix, direction))
        return _Solved(angles, time.perf_counter() - wall, cpu_now() - cpu)

    async def _write(self, angles_rad: FloatArray) -> None:
        try:
            await self.sink.write_goals([float(a) for a in angles_rad])
        except OSError as err:  # DeviceError included: the bus logs and handles its own faults
            self.stats.write_errors += 1
            if self.stats.write_errors == 1 or self.stats.write_errors % 500 == 0:
                logger.warning("servo write failed (%d so far): %s", self.stats.write_errors, err)

    def _record(self, tick: Tick, cpu_s: float | None) -> None:
        stats = self.stats
        stats.ticks += 1
        stats.missed += tick.skipped
        stats.lateness_s.append(tick.lateness_s)
        if cpu_s is not None:
            stats.cpu_s.append(cpu_s)
        if tick.deadline >= self._next_log:
            if stats.ticks > 1 and logger.isEnabledFor(logging.INFO):  # the line takes six percentiles
                logger.info("controller: %s", stats.log_line())
            self._next_log = tick.deadline + self.stats_every_s

    def _face_position(self, angles_rad: FloatArray) -> Vec3:
        """Where the face is at these joint angles (the filter's output: finite, so no validation)."""
        return self.chain.tip_position_of(angles_rad.tolist())
