"""The fixed-rate controller on a fake clock: tick times, skipped ticks, the solve budget, and the
behaviour it produces — gaze on a walking player, deictic gaze on keys, the nod, park."""

from __future__ import annotations

import asyncio
import math
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, Future, ThreadPoolExecutor

import numpy as np
import pytest

from avantsatie.clock import ManualClock
from avantsatie.config import Condition, Config, load_config
from avantsatie.errors import DeviceError
from avantsatie.messages import FACE, Expression, FaceTarget, GazeKind, GazeTarget, RobotIntent, Vec3
from avantsatie.music.keys import KeyLayout
from avantsatie.robot.controller import CPU_SAMPLE_EVERY, Controller, ControllerStats, Samples
from avantsatie.robot.synthesis import ExpressionMix, make_synthesizer

CONFIG = load_config()
PERIOD = 1.0 / CONFIG.robot.control_rate_hz
# For the loop's mechanics: no breathing, so every command is exactly the filter's answer.
STILL = CONFIG.model_copy(
    update={
        "robot": CONFIG.robot.model_copy(
            update={"breathing": CONFIG.robot.breathing.model_copy(update={"enabled": False})}
        )
    }
)


class InlineExecutor(Executor):
    """Runs each solve at once, in the loop's thread: deterministic ticks on the fake clock."""

    def submit(self, fn, /, *args, **kwargs):  # type: ignore[no-untyped-def]
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as err:  # the controller sees the synthesizer's error as it would from a thread
            future.set_exception(err)
        return future


class RecordingSink:
    """A JointSink that records each write with the clock's time."""

    def __init__(self, clock: ManualClock) -> None:
        self.clock = clock
        self.writes: list[tuple[float, list[float]]] = []

    async def write_goals(self, angles_rad: Sequence[float]) -> None:
        self.writes.append((self.clock.now(), list(angles_rad)))


class FixedSynthesizer:
    """Always the same posture (or blocks until released): for the loop's own mechanics."""

    condition = Condition.ERIK

    def __init__(self, posture_rad: Sequence[float], gate: threading.Event | None = None) -> None:
        self.posture_rad = np.asarray(posture_rad, dtype=np.float64)
        self.gate = gate
        self.calls = 0

    def synthesize(self, mix: ExpressionMix, direction: Sequence[float]) -> np.ndarray:
        self.calls += 1
        if self.gate is not None:
            assert self.gate.wait(10.0), "test never released the solver"
        return self.posture_rad


class World:
    """What the controller reads each tick: the game's latest intent and the tracked face."""

    def __init__(self) -> None:
        self.intent = RobotIntent()
        self.face: FaceTarget | None = None


def make(
    clock: ManualClock,
    synthesizer: object,
    world: World,
    config: Config = CONFIG,
    executor: Executor | None = None,
    **options: object,
) -> tuple[Controller, RecordingSink]:
    sink = RecordingSink(clock)
    controller = Controller(
        config,
        synthesizer,  # type: ignore[arg-type]
        sink,
        clock,
        lambda: world.intent,
        lambda: world.face,
        executor=executor if executor is not None else InlineExecutor(),
        **options,  # type: ignore[arg-type]
    )
    return controller, sink


async def run_for(
    clock: ManualClock, seconds: float, each_tick: Callable[[float], None] | None = None
) -> None:
    for _ in range(round(seconds / PERIOD)):
        if each_tick is not None:
            each_tick(clock.now())
        await clock.advance(PERIOD)


async def test_ticks_fall_exactly_on_the_periods_deadlines() -> None:
    clock = ManualClock(start=100.0)
    controller, sink = make(clock, FixedSynthesizer(np.zeros(5)), World())
    task = asyncio.create_task(controller.run())
    await run_for(clock, 10 * PERIOD)
    controller.stop()
    await clock.advance(PERIOD)
    await task
    times = [t for t, _ in sink.writes]
    assert times[:10] == [100.0 + k * PERIOD for k in range(10)]
    assert controller.stats.missed == 0
    assert all(len(angles) == 5 for _, angles in sink.writes)


async def test_a_stalled_tick_skips_and_counts_the_missed_ones_and_keeps_motion_in_time() -> None:
    clock = ManualClock()
    gate = asyncio.Event()

    class StallingSink(RecordingSink):
        async def write_goals(self, angles_rad: Sequence[float]) -> None:
            await super().write_goals(angles_rad)
            if len(self.writes) == 3:
                await gate.wait()  # the bus hangs for a while on the third write

    target = np.radians([30.0, 0.0, 0.0, 0.0, 0.0])
    sink = StallingSink(clock)
    world = World()
    controller = Controller(
        STILL,
        FixedSynthesizer(target),
        sink,
        clock,
        lambda: world.intent,
        lambda: None,
        executor=InlineExecutor(),
    )
    reference, _ = make(clock, FixedSynthesizer(target), World(), config=STILL)
    task = asyncio.create_task(controller.run())
    await run_for(clock, 2 * PERIOD)  # ticks at 0, 0.02, 0.04: the third hangs
    await clock.advance(3.5 * PERIOD)  # now 0.11: ticks 0.06, 0.08, 0.10 are missed
    gate.set()
    await run_for(clock, 2 * PERIOD)
    controller.stop()
    await clock.advance(PERIOD)
    await task
    times = [round(t / PERIOD, 6) for t, _ in sink.writes]
    assert times[:3] == [0.0, 1.0, 2.0]
    assert controller.stats.missed == 2  # the tick due at 0.06 runs late at 0.11; 0.08 and 0.10 skipped
    # the joints moved as if no tick had been missed: the filter stepped once per period that passed
    steps = len(sink.writes) + controller.stats.missed
    for _ in range(steps):
        expected = reference.motion.step(target)
    assert sink.writes[-1][1] == pytest.approx(expected.tolist(), abs=1e-12)


async def test_a_solve_that_misses_its_budget_keeps_the_last_posture_and_the_loop_goes_on() -> None:
    clock = ManualClock()
    gate = threading.Event()
    target = np.radians([20.0, 0.0, 0.0, 0.0, 0.0])
    world = World()
    synthesizer = FixedSynthesizer(target, gate)
    worker = ThreadPoolExecutor(1)  # a real worker thread, as in the installation
    controller, sink = make(clock, synthesizer, world, config=STILL, executor=worker)
    task = asyncio.create_task(controller.run())
    await run_for(clock, 10 * PERIOD)  # the solver is stuck all this time
    assert len(sink.writes) >= 10  # the loop never stalled
    assert controller.stats.late_solves >= 10
    assert synthesizer.calls == 1  # never two solves at once
    assert all(angles == pytest.approx([0.0] * 5) for _, angles in sink.writes)  # the last (start) posture
    gate.set()
    for _ in range(400):  # let the worker thread finish, in wall time
        if not controller.solving:
            break
        await asyncio.sleep(0.005)
    await run_for(clock, 1.0)
    controller.stop()
    await clock.advance(PERIOD)
    await task
    worker.shutdown()
    assert sink.writes[-1][1] == pytest.approx(target.tolist(), abs=1e-6)
    assert controller.stats.missed == 0


async def test_a_failing_solver_is_logged_and_the_last_posture_kept(caplog: pytest.LogCaptureFixture) -> None:
    class Broken(FixedSynthesizer):
        def synthesize(self, mix: ExpressionMix, direction: Sequence[float]) -> np.ndarray:
            raise RuntimeError("solver exploded")

    clock = ManualClock()
    controller, sink = make(clock, Broken(np.zeros(5)), World())
    task = asyncio.create_task(controller.run())
    await run_for(clock, 5 * PERIOD)
    controller.stop()
    await clock.advance(PERIOD)
    await task
    assert controller.stats.solve_errors >= 5 and len(sink.writes) >= 5
    assert "solver exploded" in caplog.text


async def test_bus_write_errors_are_counted_and_do_not_stop_the_loop(
    caplog: pytest.LogCaptureFixture,
) -> None:
    class FailingSink:
        async def write_goals(self, angles_rad: Sequence[float]) -> None:
            raise DeviceError("servo 3", "timeout")

    clock = ManualClock()
    world = World()
    controller = Controller(
        CONFIG,
        FixedSynthesizer(np.zeros(5)),
        FailingSink(),
        clock,
        lambda: world.intent,
        lambda: None,
        executor=InlineExecutor(),
    )
    task = asyncio.create_task(controller.run())
    await run_for(clock, 5 * PERIOD)
    controller.stop()
    await clock.advance(PERIOD)
    await task
    assert controller.stats.write_errors >= 5
    assert "servo 3: timeout" in caplog.text


async def test_park_moves_to_rest_through_the_filter_and_returns_when_there() -> None:
    clock = ManualClock()
    start = np.radians([40.0, 30.0, -20.0, 10.0, 0.0])
    controller, sink = make(clock, FixedSynthesizer(start), World(), initial_rad=start)
    task = asyncio.create_task(controller.run())
    await run_for(clock, 5 * PERIOD)
    park = asyncio.create_task(controller.park())
    while not park.done():
        await clock.advance(PERIOD)
    await task
    assert park.result() is True
    rest = np.radians(CONFIG.robot.rest_deg)
    assert sink.writes[-1][1] == pytest.approx(rest.tolist(), abs=math.radians(0.2))
    angles = np.array([a for _, a in sink.writes])
    speed = np.abs(np.diff(angles, axis=0)) / PERIOD
    assert speed.max() <= math.radians(CONFIG.robot.filter.velocity_deg_s) * (1 + 1e-9)


async def test_the_installations_order_park_run_park_works_with_the_controllers_own_thread() -> None:
    """Start-up parks from the servos' present position, then the game runs, then shutdown parks."""
    clock = ManualClock()
    target = np.radians([25.0, 10.0, 0.0, 0.0, 0.0])
    synthesizer = FixedSynthesizer(target)
    sink = RecordingSink(clock)
    world = World()
    present = np.radians([-30.0, 20.0, 10.0, 0.0, 0.0])
    controller = Controller(
        STILL, synthesizer, sink, clock, lambda: world.intent, lambda: None, initial_rad=present
    )

    async def until(task: asyncio.Task) -> None:
        while not task.done():
            await clock.advance(PERIOD)
            await asyncio.sleep(0.001)  # wall time for the worker thread

    await until(asyncio.create_task(controller.park()))
    assert sink.writes[-1][1] == pytest.approx([0.0] * 5, abs=math.radians(0.2))
    run = asyncio.create_task(controller.run())
    for _ in range(100):
        await clock.advance(PERIOD)
        await asyncio.sleep(0.001)
    assert synthesizer.calls > 0
    assert sink.writes[-1][1] == pytest.approx(target.tolist(), abs=math.radians(0.5))
    await until(asyncio.create_task(controller.park()))
    await run
    assert sink.writes[-1][1] == pytest.approx([0.0] * 5, abs=math.radians(0.2))
    calls = synthesizer.calls
    run = asyncio.create_task(controller.run())  # and it can run again
    for _ in range(20):
        await clock.advance(PERIOD)
        await asyncio.sleep(0.001)
    controller.stop()
    await clock.advance(PERIOD)
    await run
    assert synthesizer.calls > calls


# ---- behaviour, with the real synthesizers -----------------------------------------------------


class WalkingPlayer:
    """A player who walks the floor piano key to key at walking speed and stands on each for a while."""

    def __init__(self, config: Config, notes: Sequence[int], stand_s: float, start_t: float = 0.0) -> None:
        keys = KeyLayout(config.piano)
        eye = config.sim.player_eye_height_m
        self.speed = config.sim.walking_speed_m_s
        x, _, z = config.sim.start_position_m
        self.legs: list[
            tuple[float, float, np.ndarray, np.ndarray, int]
        ] = []  # (t0, t_arrive, from, to, note)
        here, t = np.array([x, eye, z]), start_t
        self.stands: list[tuple[float, float, int]] = []
        for note in notes:
            cx, _, cz = keys.center_m(note)
            there = np.array([cx, eye, cz])
            arrive = t + float(np.linalg.norm(there - here)) / self.speed
            self.legs.append((t, arrive, here, there, note))
            self.stands.append((arrive, arrive + stand_s, note))
            here, t = there, arrive + stand_s
        self.end_t = t

    def face(self, t: float) -> np.ndarray:
        for t0, t1, a, b, _ in self.legs:
            if t < t0:
                return a
            if t <= t1:
                return a + (b - a) * ((t - t0) / (t1 - t0) if t1 > t0 else 1.0)
        return self.legs[-1][3]


def gaze_error_deg(controller: Controller, point: Sequence[float]) -> float:
    pose = controller.chain.forward(controller.output_rad)
    to_point = np.asarray(point) - pose.positions_m[-1]
    to_point /= np.linalg.norm(to_point)
    return math.degrees(math.acos(min(1.0, float(np.dot(to_point, pose.effector_direction)))))


@pytest.mark.parametrize("condition", ["erik", "control", "ebps"])
async def test_gaze_settles_on_the_face_of_a_player_walking_from_key_to_key(condition: str) -> None:
    clock = ManualClock()
    world = World()
    controller, _ = make(clock, make_synthesizer(condition, CONFIG), world)
    player = WalkingPlayer(CONFIG, [60, 67, 62, 84, 61, 72, 65], stand_s=CONFIG.sim.think_s)
    settled: list[float] = []
    walking: list[float] = []

    def see(now: float) -> None:
        world.face = FaceTarget(tuple(player.face(now)), now, True)

    task = asyncio.create_task(controller.run())
    for arrive, leave, _ in player.stands:
        await run_for(
            clock,
            arrive - clock.now(),
            lambda now: (see(now), walking.append(gaze_error_deg(controller, player.face(now)))),
        )
        await run_for(clock, leave - clock.now(), see)
        settled.append(gaze_error_deg(controller, player.face(clock.now())))
    controller.stop()
    await clock.advance(PERIOD)
    await task
    assert max(settled) <= 3.0, settled
    assert float(np.median(walking[100:])) <= 3.0  # and it keeps up while the player walks


def key_looked_at(controller: Controller, keys: KeyLayout) -> int:
    """The key whose centre is nearest the robot's gaze ray, by angle as seen from the robot's face."""
    pose = controller.chain.forward(controller.output_rad)
    face, ray = pose.positions_m[-1], pose.effector_direction

    def off_ray(note: int) -> float:
        to_key = np.asarray(keys.center_m(note)) - face
        return math.acos(min(1.0, float(np.dot(ray, to_key / np.linalg.norm(to_key)))))

    return min(keys.notes, key=off_ray)


@pytest.mark.parametrize("condition", ["erik", "control", "ebps"])
async def test_deictic_gaze_points_at_the_right_key_for_each_note(condition: str) -> None:
    """During a replay the robot looks at each key in turn, within the note's time: of all the keys,
    its gaze ray passes nearest the one being played.

    EBPS's table (as in the paper) spans elevations 0° … 80° only, so it cannot look below the
    horizon: there only the ray's heading is compared, the key it would pass over.
    """
    clock = ManualClock()
    world = World()
    controller, _ = make(clock, make_synthesizer(condition, CONFIG), world)
    keys = KeyLayout(CONFIG.piano)
    player = FaceTarget((0.0, CONFIG.sim.player_eye_height_m, 2.2), 0.0, True)
    task = asyncio.create_task(controller.run())
    # the replay follows a part: the robot was looking at the player
    await run_for(clock, 2.0, lambda now: setattr(world, "face", FaceTarget(player.position_m, now, True)))
    for note in [64, 62, 60, 62, 64, 64, 64, 66, 71, 78, 84, 72, 61]:  # melodies move by small steps
        world.intent = RobotIntent(gaze=GazeTarget(GazeKind.KEY, note))
        await run_for(clock, 0.6)
        if condition == "ebps":
            pose = controller.chain.forward(controller.output_rad)
            origin, ray = pose.positions_m[-1], pose.effector_direction
            _, _, key_z = keys.center_m(note)
            hit = origin + ray * ((key_z - origin[2]) / ray[2])
            assert keys.nearest_note((float(hit[0]), 0.0, float(hit[2]))) == note, (note, hit)
        else:
            assert key_looked_at(controller, keys) == note
    controller.stop()
    await clock.advance(PERIOD)
    await task


async def test_the_nod_shows_in_the_commands_and_the_posture_returns() -> None:
    clock = ManualClock()
    world = World()
    world.face = FaceTarget((0.3, 1.6, 2.0), 0.0, True)
    controller, sink = make(clock, make_synthesizer("erik", CONFIG), world)

    def keep_seeing(now: float) -> None:
        world.face = FaceTarget((0.3, 1.6, 2.0), now, True)

    task = asyncio.create_task(controller.run())
    await run_for(clock, 2.0, keep_seeing)
    before = gaze_error_deg(controller, (0.3, 1.6, 2.0))
    settled = np.array(sink.writes[-1][1])
    world.intent = RobotIntent(nod_seq=1)
    start = len(sink.writes)
    await run_for(clock, 2.0, keep_seeing)
    controller.stop()
    await clock.advance(PERIOD)
    await task

    def lean_deg(angles: Sequence[float]) -> float:
        """How far the face leans forward from the vertical, in the plane the base faces."""
        d = controller.chain.forward(angles).effector_direction
        return math.degrees(math.atan2(d[0] * math.sin(angles[0]) + d[2] * math.cos(angles[0]), d[1]))

    during = [lean_deg(a) - lean_deg(settled) for _, a in sink.writes[start : start + 50]]
    assert max(during) > 10.0  # a clear pitch excursion: the face dips
    assert min(during) > -3.0  # and does not toss back
    assert np.abs(np.degrees(np.array(sink.writes[-1][1]) - settled)).max() < 2.0  # back (breathing aside)
    assert before < 3.0 and gaze_error_deg(controller, (0.3, 1.6, 2.0)) < 3.0


async def test_the_hint_persists_while_the_gaze_moves_to_a_key_and_back() -> None:
    from avantsatie.robot.expressions import Expressions, classify_expression

    clock = ManualClock()
    world = World()
    face = (0.5, 1.6, 2.0)
    world.face = FaceTarget(face, 0.0, True)
    controller, _ = make(clock, make_synthesizer("erik", CONFIG), world)
    references = Expressions.from_config(CONFIG.robot)

    def keep_seeing(now: float) -> None:
        world.face = FaceTarget(face, now, True)

    task = asyncio.create_task(controller.run())
    world.intent = RobotIntent(gaze=FACE, expression=Expression.COLD)
    await run_for(clock, 2.0, keep_seeing)
    assert classify_expression(controller.output_rad, references) is Expression.COLD
    world.intent = RobotIntent(gaze=GazeTarget(GazeKind.KEY, 72), expression=Expression.COLD)
    await run_for(clock, 1.0, keep_seeing)
    assert controller.gaze.aim.kind is GazeKind.KEY
    assert classify_expression(controller.output_rad, references) is Expression.COLD
    controller.stop()
    await clock.advance(PERIOD)
    await task


@pytest.mark.parametrize(
    ("condition", "shown"),
    [
        ("erik", {Expression.WARM: Expression.WARM, Expression.COLD: Expression.COLD}),
        ("ebps", {Expression.WARM: Expression.WARM, Expression.COLD: Expression.COLD}),
        ("control", {Expression.WARM: Expression.NEUTRAL, Expression.COLD: Expression.NEUTRAL}),
    ],
)
async def test_after_a_hot_or_cold_guess_the_posture_shows_the_hint_through_the_whole_pipeline(
    condition: str, shown: dict[Expression, Expression]
) -> None:
    """Through arbiter, blend, layers and filter, at a few places the player can stand, within 1.5 s.

    This also catches postures that make the base swing to ERIK's other mirror image on a hint change
    (a base yaw past its ±90° limit): the swing takes over a second, with the hint unreadable.
    """
    from avantsatie.robot.expressions import Expressions, classify_expression

    clock = ManualClock()
    world = World()
    controller, _ = make(clock, make_synthesizer(condition, CONFIG), world)
    references = Expressions.from_config(CONFIG.robot)
    keys = KeyLayout(CONFIG.piano)
    task = asyncio.create_task(controller.run())
    for note in (60, 66, 72, 77, 84):
        cx, _, cz = keys.center_m(note)
        face: Vec3 = (cx, CONFIG.sim.player_eye_height_m, cz)
        for hint, expected in shown.items():
            world.intent = RobotIntent(expression=Expression.NEUTRAL)
            await run_for(clock, 0.6, lambda now, f=face: setattr(world, "face", FaceTarget(f, now, True)))
            world.intent = RobotIntent(expression=hint)
            await run_for(clock, 1.5, lambda now, f=face: setattr(world, "face", FaceTarget(f, now, True)))
            assert classify_expression(controller.output_rad, references) is expected, (note, hint)
    controller.stop()
    await clock.advance(PERIOD)
    await task


class FlakySynthesizer(FixedSynthesizer):
    """Fails whenever `failing(call number)` says so, else returns its posture."""

    def __init__(self, posture_rad: Sequence[float], failing: Callable[[int], bool]) -> None:
        super().__init__(posture_rad)
        self.failing = failing

    def synthesize(self, mix: ExpressionMix, direction: Sequence[float]) -> np.ndarray:
        posture = super().synthesize(mix, direction)
        if self.failing(self.calls):
            raise RuntimeError("solver exploded")
        return posture


async def test_a_solver_that_keeps_failing_parks_the_robot_and_reports_the_fault() -> None:
    clock = ManualClock()
    faults: list[str] = []

    async def on_fault(reason: str) -> None:
        faults.append(reason)

    start = [0.4, 0.3, -0.2, 0.1, 0.2]
    synthesizer = FlakySynthesizer(np.zeros(5), lambda call: True)
    controller, sink = make(
        clock, synthesizer, World(), STILL, initial_rad=start, max_solve_failures=10, on_fault=on_fault
    )
    task = asyncio.create_task(controller.run())
    await run_for(clock, 3.0)  # no stop(): the controller ends by itself
    assert task.done()
    await task
    assert synthesizer.calls == 10  # no solve after the fault
    assert faults == [controller.fault]
    assert faults[0] == "posture synthesis failed 10 times in a row, last: RuntimeError: solver exploded"
    assert sink.writes[-1][1] == pytest.approx([0.0] * 5, abs=math.radians(0.2))  # parked at rest
    assert sink.writes[9][1] == pytest.approx(start, abs=1e-9)  # until then it held the last posture
    before = len(sink.writes)
    await controller.run()  # a faulted controller stays stopped
    assert len(sink.writes) == before


async def test_failures_that_do_not_persist_never_take_the_robot_offline() -> None:
    clock = ManualClock()
    faults: list[str] = []

    async def on_fault(reason: str) -> None:
        faults.append(reason)

    synthesizer = FlakySynthesizer(np.zeros(5), lambda call: call % 10 != 0)  # 9 failures, 1 success, …
    controller, _ = make(clock, synthesizer, World(), max_solve_failures=10, on_fault=on_fault)
    task = asyncio.create_task(controller.run())
    await run_for(clock, 100 * PERIOD)
    controller.stop()
    await clock.advance(PERIOD)
    await task
    calls = synthesizer.calls
    assert calls >= 100 and controller.stats.solve_errors == calls - calls // 10
    assert faults == [] and controller.fault is None


def test_statistics_keep_a_bounded_window_and_whole_run_aggregates() -> None:
    samples = Samples(size=4)
    for value in [0.010, 0.002, 0.001, 0.003, 0.004, 0.001]:
        samples.append(value)
    assert len(samples) == 4 and samples.count == 6
    assert samples.max_s == 0.010  # the maximum of the whole run, though it left the window
    assert samples.mean_ms == pytest.approx(3.5)
    assert samples.percentile_ms(100) == pytest.approx(4.0)  # percentiles: the latest window only


async def test_an_all_day_run_keeps_the_controller_statistics_bounded() -> None:
    clock = ManualClock()
    controller, _ = make(clock, FixedSynthesizer(np.zeros(5)), World())
    controller.stats = ControllerStats(controller.period_s, **{k: Samples(50) for k in STAT_SERIES})
    task = asyncio.create_task(controller.run())
    await run_for(clock, 120 * PERIOD)
    controller.stop()
    await clock.advance(PERIOD)
    await task
    stats = controller.stats
    assert stats.ticks >= 120
    assert len(stats.lateness_s) == 50 and stats.lateness_s.count == stats.ticks  # one sample per tick
    # the CPU on one tick in CPU_SAMPLE_EVERY (ticks 0, 8, 16, …): its window fills as slowly
    assert stats.cpu_s.count == -(-stats.ticks // CPU_SAMPLE_EVERY) and len(stats.cpu_s) == min(
        50, stats.cpu_s.count
    )
    assert set(stats.summary()) == SUMMARY_KEYS


STAT_SERIES = ("lateness_s", "solve_s", "cpu_s")
SUMMARY_KEYS = {
    "ticks",
    "missed_ticks",
    "late_solves",
    "solve_errors",
    "write_errors",
    "jitter_p50_ms",
    "jitter_p99_ms",
    "jitter_max_ms",
    "solve_p50_ms",
    "solve_p99_ms",
    "solve_max_ms",
    "cpu_mean_ms",
    "cpu_p99_ms",
    "cpu_share_of_period",
}
