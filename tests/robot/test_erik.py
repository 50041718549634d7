"""ERIK: round trips on random chains, limits, the joint model (LALUT), non-convergence, determinism."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from avantsatie.config import load_config
from avantsatie.robot import Chain, Erik, ErikParameters, Joint, Solution
from avantsatie.robot import rotations as rot

HALF_PI = math.pi / 2
Y, X, Z = (0, 1, 0), (1, 0, 0), (0, 0, 1)


def skeleton_c() -> Chain:
    """ERIK's skeleton C (the paper's Table 5–6): Y-X-X-Z-Y, ±π/2, 10/30/30/0/40."""
    lengths = (0.10, 0.30, 0.30, 0.0, 0.40)
    return Chain(
        [Joint(a, (0, s, 0), -HALF_PI, HALF_PI) for a, s in zip((Y, X, X, Z, Y), lengths, strict=True)]
    )


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return math.degrees(math.acos(max(-1.0, min(1.0, float(np.dot(a, b) / np.linalg.norm(b))))))


# ------------------------------------------------------------------------------- random chains

components = st.floats(-1.0, 1.0, allow_nan=False)
random_axes = st.one_of(
    st.sampled_from([X, Y, Z]),
    st.tuples(components, components, components).filter(lambda v: sum(c * c for c in v) > 0.05),
)
random_segments = st.one_of(
    st.builds(lambda s: (0.0, s, 0.0), st.floats(0.0, 0.3)),  # ERIK's convention: along +Y
    st.tuples(*(st.floats(-0.2, 0.2),) * 3),  # any offset
)
random_joints = st.builds(
    Joint, random_axes, random_segments, st.floats(-math.pi, -math.pi / 4), st.floats(math.pi / 4, math.pi)
)
random_chains = st.lists(random_joints, min_size=1, max_size=6).map(Chain)


def draw_angles(data: st.DataObject, chain: Chain, margin: float = 0.0) -> np.ndarray:
    return np.array([data.draw(st.floats(j.min_rad + margin, j.max_rad - margin)) for j in chain.joints])


@settings(max_examples=60, deadline=None)
@given(random_chains, st.data(), st.booleans())
def test_a_posture_that_already_looks_at_the_target_is_kept(
    chain: Chain, data: st.DataObject, quat: bool
) -> None:
    """FK → IK: aiming a posture where it already looks is solved at once, without changing it."""
    posture = draw_angles(data, chain, margin=0.05)
    pose = chain.forward(posture)
    target = pose.effector_rotation if quat else pose.effector_direction
    solution = Erik(chain).solve(posture, target)
    assert solution.converged and solution.iterations == 1
    assert solution.orientation_error < 1e-3 and solution.posture_error < 1e-3


@settings(max_examples=80, deadline=None)
@given(random_chains, st.data(), st.booleans())
def test_fk_ik_round_trip_on_random_chains(chain: Chain, data: st.DataObject, quat: bool) -> None:
    """Target = FK of random angles; posture = those angles disturbed by up to ±0.3 rad.

    The true angles are then a solution whose error is within half the threshold, so ERIK must find
    one within the threshold (its own notion of solved), inside the limits.
    """
    truth = draw_angles(data, chain)
    noise = np.array([data.draw(st.floats(-0.3, 0.3)) for _ in chain.joints])
    posture = np.clip(truth + noise, chain.min_rad, chain.max_rad)
    pose = chain.forward(truth)
    target = pose.effector_rotation if quat else pose.effector_direction
    erik = Erik(chain)
    assume(erik.evaluate(truth, posture, target)[2] <= erik.parameters.threshold / 2)
    solution = erik.solve(posture, target)
    assert solution.error <= erik.parameters.threshold, solution
    assert chain.within_limits(solution.angles_rad)
    assert solution.error == pytest.approx(erik.evaluate(solution.angles_rad, posture, target)[2])


finite_angles = st.floats(-10.0, 10.0, allow_nan=False)
any_targets = st.one_of(
    st.tuples(*(st.floats(-1.0, 1.0),) * 3).filter(lambda v: sum(c * c for c in v) > 1e-4),
    st.tuples(*(st.floats(-1.0, 1.0),) * 4)
    .filter(lambda q: sum(c * c for c in q) > 1e-2)
    .map(rot.qnormalize),
)


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(random_chains, st.data(), any_targets, st.booleans())
def test_the_result_never_leaves_the_limits_whatever_the_input(
    caplog: pytest.LogCaptureFixture,
    chain: Chain,
    data: st.DataObject,
    target: tuple[float, ...],
    symmetric: bool,
) -> None:
    caplog.clear()
    posture = np.array([data.draw(finite_angles) for _ in chain.joints])  # far outside the limits, too
    solution = Erik(chain, symmetric_endpoint=symmetric).solve(posture, target)
    assert np.all(solution.angles_rad >= chain.min_rad) and np.all(solution.angles_rad <= chain.max_rad)
    assert not [
        r for r in caplog.records if r.name == "avantsatie.robot.erik"
    ]  # not by the last-resort clamp
    assert np.all(np.isfinite(solution.angles_rad))
    assert 0.0 <= solution.orientation_error <= 1.0 and 0.0 <= solution.posture_error <= 1.0


# -------------------------------------------------------------------------- accuracy, skeleton C


def test_skeleton_c_meets_the_papers_orientation_accuracy_on_a_sample_of_its_protocol() -> None:
    """The paper's Table 9 mean orientation error is 0.0058 (≈0.94°); every joint stays in its limits."""
    chain = skeleton_c()
    erik = Erik(chain, symmetric_endpoint=True)
    rng = np.random.default_rng(9)
    sweep = np.radians(np.arange(-90, 91, 15))
    errors = []
    for _ in range(150):
        posture = np.array([0.0, *rng.choice(sweep, 3), 0.0])
        yaw, pitch, roll = rng.uniform(-math.pi, math.pi, 3)
        target = rot.qmul(
            rot.qmul(rot.qaxis_angle(Y, yaw), rot.qaxis_angle(X, pitch)), rot.qaxis_angle(Z, roll)
        )
        solution = erik.solve(posture, target)
        assert chain.within_limits(solution.angles_rad)
        errors.append(solution.orientation_error)
    assert np.mean(errors) <= 0.0058


def test_adelino_looks_exactly_at_points_around_it() -> None:
    config = load_config()
    chain = Chain.from_config(config.robot)
    erik = Erik.from_config(chain, config.robot.erik)
    posture = np.radians(config.robot.expressions.neutral_deg)
    for direction in [(0, 0.4, 1), (-1, 0.6, 1), (1, -0.3, 1), (0.3, 1.0, -0.6), (-0.5, 0.2, -1)]:
        solution = erik.solve(posture, direction)
        assert angle_deg(chain.forward(solution.angles_rad).effector_direction, np.array(direction)) < 0.5
        assert chain.within_limits(solution.angles_rad)


def test_a_turn_the_base_cannot_make_is_made_by_a_half_turn_of_the_base_and_mirrored_bends() -> None:
    """SafeTwist: looking behind a ±90° base, the base turns the other way and the bends flip sign."""
    chain = skeleton_c()
    posture = np.radians([0.0, 30.0, 20.0, 10.0, 0.0])  # leaning forwards, looking forwards and up
    behind = rot.qrotate(rot.qaxis_angle(Y, math.pi), tuple(chain.forward(posture).effector_direction))
    solution = Erik(chain).solve(posture, behind)
    assert angle_deg(chain.forward(solution.angles_rad).effector_direction, np.array(behind)) < 0.1
    assert abs(solution.angles_rad[0]) < 1e-6  # no yaw at all: a half turn folded back into the limits
    assert np.allclose(solution.angles_rad[1:4], -posture[1:4], atol=1e-6)  # the same shape, mirrored
    assert solution.posture_error < 1e-9


# ---------------------------------------------------------------------- errors and non-convergence


def test_a_target_the_chain_cannot_face_returns_the_best_solution_it_found() -> None:
    """Yaw + pitch (±90°) cannot look below the horizon: asked to look straight down, it bends fully."""
    chain = Chain([Joint(Y, (0, 0.1, 0)), Joint(X, (0, 0.2, 0))])
    erik = Erik(chain)
    posture = np.array([0.3, 0.2])
    down = (0.0, -1.0, 0.0)
    solution = erik.solve(posture, down)
    assert not solution.converged and solution.iterations >= 2
    assert chain.within_limits(solution.angles_rad)
    usable = [np.linspace(j.min_rad, j.max_rad, 181) for j in chain.joints]
    best = min(erik.evaluate(np.array(a), posture, down)[2] for a in itertools.product(*usable))
    assert solution.error <= best + 1e-3
    assert angle_deg(chain.forward(solution.angles_rad).effector_direction, np.array(down)) < 92.0


def test_errors_follow_the_papers_definitions() -> None:
    chain = skeleton_c()
    erik = Erik(chain, error_aggravation=1.0)
    posture = np.radians([0.0, 20.0, 30.0, 10.0, 0.0])
    pose = chain.forward(posture)
    assert erik.evaluate(posture, posture, pose.effector_rotation) == pytest.approx((0.0, 0.0, 0.0), abs=1e-7)
    # bends count, not their sign, nor twists (posture error over the swing joints only)
    mirrored = np.radians([40.0, -20.0, -30.0, -10.0, 70.0])
    assert erik.evaluate(mirrored, posture, pose.effector_direction)[1] == pytest.approx(0.0, abs=1e-12)
    # one swing joint bent from 20° to 80°: its share (1/3) of |d_Ψ − d_Θ|, d = (1 − cos)/2
    bent = np.radians([0.0, 80.0, 30.0, 10.0, 0.0])
    expected = (abs(math.cos(math.radians(20)) - math.cos(math.radians(80))) / 2) / 3
    assert erik.evaluate(bent, posture, pose.effector_direction)[1] == pytest.approx(expected)
    # the head upside down counts as no error only with the symmetric endpoint
    flipped = rot.qmul(tuple(pose.effector_rotation), rot.qaxis_angle(Y, math.pi))
    assert erik.evaluate(posture, posture, flipped)[0] == pytest.approx(1.0)
    assert Erik(chain, symmetric_endpoint=True).evaluate(posture, posture, flipped)[0] == pytest.approx(
        0.0, abs=1e-7
    )
    # combined = w_O·orientation + w_P·posture
    o, p, c = erik.evaluate(bent, posture, (0.0, 1.0, 1.0))
    assert c == pytest.approx(erik.parameters.orientation_weight * o + erik.parameters.posture_weight * p)


def test_a_direction_target_leaves_the_roll_to_the_posture() -> None:
    chain = skeleton_c()
    posture = np.radians([0.0, 20.0, 30.0, 0.0, 40.0])  # the head twisted 40°
    solution = Erik(chain).solve(posture, (0.3, 0.5, 1.0))
    assert solution.angles_rad[4] == pytest.approx(posture[4], abs=math.radians(1.0))
    assert solution.orientation_error < 1e-3


# ---------------------------------------------------------------------------- determinism, input


def test_the_same_input_gives_the_same_output() -> None:
    chain = skeleton_c()
    rng = np.random.default_rng(4)
    for _ in range(20):
        posture = rng.uniform(-2, 2, 5)
        target = rot.qnormalize(tuple(rng.normal(size=4)))
        first = Erik(chain).solve(posture, target)
        again = Erik(chain).solve(posture.copy(), np.array(target))
        assert np.array_equal(first.angles_rad, again.angles_rad)
        assert (first.orientation_error, first.posture_error, first.iterations) == (
            again.orientation_error,
            again.posture_error,
            again.iterations,
        )


def test_the_solution_is_read_only() -> None:
    solution = Erik(skeleton_c()).solve(np.zeros(5), (0.0, 1.0, 1.0))
    assert isinstance(solution, Solution)
    with pytest.raises(ValueError):
        solution.angles_rad[0] = 1.0


@pytest.mark.parametrize(
    ("posture", "target", "message"),
    [
        ([0.0] * 4, (0, 1, 0), "posture_rad has shape"),
        ([0.0, math.nan, 0.0, 0.0, 0.0], (0, 1, 0), "finite"),
        ([0.0, math.inf, 0.0, 0.0, 0.0], (0, 1, 0), "finite"),
        ([0.0] * 5, (0, 1), "target has shape"),
        ([0.0] * 5, (1, 0, 0, 0, 0), "target has shape"),
        ([0.0] * 5, (0, math.nan, 0), "finite"),
        ([0.0] * 5, (0, 0, 0), "zero vector"),
        ([0.0] * 5, (2.0, 0, 0, 0), "norm 2"),
        ([0.0] * 5, "up", "expected a unit quaternion"),
    ],
)
def test_bad_input_is_refused_with_a_clear_error(posture: object, target: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Erik(skeleton_c()).solve(posture, target)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"threshold": 0.0},
        {"threshold": math.nan},
        {"posture_weight": -1.0},
        {"max_ccd_iterations": 0},
        {"max_ccd_iterations": 2.5},
        {"ccd_precision": -1},
    ],
)
def test_bad_hyperparameters_are_refused(kwargs: dict[str, float]) -> None:
    with pytest.raises(ValueError, match="expected"):
        Erik(skeleton_c(), **kwargs)


def test_from_config_takes_the_configured_hyperparameters() -> None:
    config = load_config()
    erik = Erik.from_config(Chain.from_config(config.robot), config.robot.erik)
    assert erik.parameters == config.robot.erik  # one list of parameters: [robot.erik] is ErikParameters
    assert (erik.parameters.orientation_weight, erik.parameters.posture_weight) == (1.0, 0.2)


# ------------------------------------------------------------------ full orientations: the polish


def rolled_frames(count: int) -> list[tuple[float, float, float, float]]:
    """Full orientations around the play area, each direction with a roll of up to ±150°."""
    frames = []
    for i in range(count):
        azimuth, elevation = math.radians(-60 + 5 * i), math.radians(-20 + (i % 5) * 10)
        direction = (
            math.sin(azimuth) * math.cos(elevation),
            math.sin(elevation),
            math.cos(azimuth) * math.cos(elevation),
        )
        roll = math.radians(-150 + (i * 97) % 300)
        frames.append(rot.qmul(rot.qfrom_to(rot.Y_AXIS, direction), rot.qaxis_angle(rot.Y_AXIS, roll)))
    return frames


def expression_postures() -> list[np.ndarray]:
    expressions = load_config().robot.expressions
    return [np.radians(p) for p in (expressions.neutral_deg, expressions.warm_deg, expressions.cold_deg)]


def test_the_slide_keeps_more_of_the_posture_on_full_orientation_targets_without_losing_the_aim() -> None:
    """The slide and the polish against the search alone: a quarter less posture error, no worse aim.

    Measured: 0.74 of the search's posture error over the three expressions (0.81, 0.79, 0.59 each).
    """
    chain = Chain.from_config(load_config().robot)
    slid, searched = Erik(chain), Erik(chain, polish=False)
    with_slide, without = [], []
    for posture in expression_postures():
        for frame in rolled_frames(24):
            a, b = slid.solve(posture, frame), searched.solve(posture, frame)
            assert a.orientation_error <= max(b.orientation_error, 3e-4)
            assert chain.within_limits(a.angles_rad)
            with_slide.append(a.posture_error)
            without.append(b.posture_error)
    assert np.mean(with_slide) <= 0.85 * np.mean(without)


def test_a_posture_and_its_mirror_image_are_one_request_on_full_orientations() -> None:
    """Every pitch joint negated: the same bends, so the same posture error, and as much of it kept.

    The slide starts from both; from the posture alone, 29 of these 144 pairs differed by more than
    0.01 (up to 0.21, 0.018 on average: targets the body reaches best leaning the other way).
    """
    chain = Chain.from_config(load_config().robot)
    erik = Erik(chain)
    gaps = []
    for posture in expression_postures():
        mirror = -posture  # Adelino's swing joints all bend ⟂ their axes: the mirror is −θ
        assert erik.evaluate(mirror, posture, (0.0, 1.0, 0.0))[1] == pytest.approx(0.0, abs=1e-12)
        for frame in rolled_frames(48):
            a, b = erik.solve(posture, frame), erik.solve(mirror, frame)
            gaps.append(abs(a.posture_error - b.posture_error))
    assert np.mean(gaps) <= 0.005


def test_parallel_pitch_joints_share_their_bend_the_cheaper_way() -> None:
    """Skeleton C's two X joints can trade bend exactly (θ1 + t, θ2 − t keeps every frame beyond).

    The target is met by a pose with nearly the posture's bends, the shoulder bent the other way
    (89° for −90°); landing from the posture bends the shoulder back to 30° instead (posture ε 0.091
    without the exchange). ERIK must find a pose at least as good as the one the target came from.
    """
    chain = skeleton_c()
    erik = Erik(chain, symmetric_endpoint=True)
    posture = np.radians([0.0, -90.0, -30.0, -60.0, 0.0])
    source = np.radians([-28.0, 89.0, -29.0, 60.0, -16.0])
    frame = tuple(chain.forward(source).effector_rotation)
    solution = erik.solve(posture, frame)
    assert solution.orientation_error <= 3e-4
    assert solution.posture_error <= erik.evaluate(source, posture, frame)[1] + 1e-3


def test_the_polish_slides_the_landed_pose_along_the_self_motion() -> None:
    """Targets made from poses near the posture: ERIK keeps well under their posture error.

    Measured: 0.146 together against the sources' 0.248; the landing alone (no polish) 0.213.
    """
    chain = skeleton_c()
    erik = Erik(chain, symmetric_endpoint=True)
    kept, sources = 0.0, 0.0
    for posture_deg, source_deg in [
        ([0.0, -75.0, -15.0, 45.0, 0.0], [-9.0, -69.0, -67.0, 12.0, 13.0]),
        ([0.0, -75.0, 30.0, -75.0, 0.0], [-14.0, -62.0, 16.0, -86.0, 29.0]),
    ]:
        posture, source = np.radians(posture_deg), np.radians(source_deg)
        frame = tuple(chain.forward(source).effector_rotation)
        solution = erik.solve(posture, frame)
        assert solution.orientation_error <= 3e-4
        kept += solution.posture_error
        sources += erik.evaluate(source, posture, frame)[1]
    assert kept <= 0.7 * sources


def test_the_polish_leaves_direction_targets_alone() -> None:
    chain = skeleton_c()
    posture = np.radians([0.0, 30.0, 50.0, 20.0, 0.0])
    for direction in [(0.3, 0.5, 1.0), (-1.0, 0.2, 0.4), (0.0, -0.3, 1.0)]:
        a = Erik(chain).solve(posture, direction)
        b = Erik(chain, polish=False).solve(posture, direction)
        assert np.array_equal(a.angles_rad, b.angles_rad)


# -------------------------------------------------------------------- the paper's Alg. 6 metric


def test_the_literal_alg6_metric_drops_a_zero_length_link_and_otherwise_agrees() -> None:
    """Skeleton C's Z joint has a zero-length segment: Alg. 6 (position differences) cannot see its bend."""
    chain = skeleton_c()
    erik = Erik(chain, error_aggravation=1.0)
    posture = np.radians([0.0, 20.0, 30.0, 10.0, 0.0])
    only_z = np.radians([0.0, 20.0, 30.0, 70.0, 0.0])
    assert erik.paper_posture_error(only_z, posture) == pytest.approx(0.0, abs=1e-12)
    assert erik.evaluate(only_z, posture, (0.0, 1.0, 0.0))[1] > 0.01
    # a pitch bend is seen by both, with the same weight (the normalisation is over all 3 swing joints)
    pitched = np.radians([0.0, 80.0, 30.0, 10.0, 0.0])
    assert erik.paper_posture_error(pitched, posture) == pytest.approx(
        erik.evaluate(pitched, posture, (0.0, 1.0, 0.0))[1]
    )
    # with every segment along +Y and of non-zero length the two metrics are one (not Adelino as
    # built: its 3-D offsets zig-zag about the pointing axis ERIK bends)
    lengths = (0.10, 0.30, 0.30, 0.05, 0.40)
    straight = Chain([Joint(a, (0, s, 0)) for a, s in zip((Y, X, X, Z, Y), lengths, strict=True)])
    other = Erik(straight)
    rng = np.random.default_rng(3)
    for _ in range(10):
        a, b = rng.uniform(-1.5, 1.5, 5), rng.uniform(-1.5, 1.5, 5)
        assert other.paper_posture_error(a, b) == pytest.approx(other.evaluate(a, b, (0.0, 1.0, 0.0))[1])


# ----------------------------------------------------------------------------- hyperparameters


def test_hyperparameters_are_read_only() -> None:
    erik = Erik(skeleton_c(), threshold=0.05)
    with pytest.raises(AttributeError):
        erik.parameters = ErikParameters()  # type: ignore[misc]
    with pytest.raises(ValidationError):
        erik.parameters.polish = False
    assert erik.parameters.threshold == 0.05


def test_an_unknown_hyperparameter_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown hyperparameter 'treshold'"):
        Erik(skeleton_c(), treshold=0.05)


# ------------------------------------------------------------------- direction targets: branches


def random_adelino_pairs(count: int, seed: int) -> tuple[Chain, np.ndarray, list[np.ndarray]]:
    """Random Adelino-like postures (±60°) and directions over the front half-space, not the game's."""
    chain = Chain.from_config(load_config().robot)
    rng = np.random.default_rng(seed)
    postures = rng.uniform(-math.radians(60), math.radians(60), (count, len(chain)))
    directions = []
    for azimuth, elevation in zip(rng.uniform(-1.4, 1.4, count), rng.uniform(-0.5, 0.7, count), strict=True):
        directions.append(
            np.array(
                [
                    math.sin(azimuth) * math.cos(elevation),
                    math.sin(elevation),
                    math.cos(azimuth) * math.cos(elevation),
                ]
            )
        )
    return chain, postures, directions


def test_the_other_branches_never_cost_posture_and_often_save_much() -> None:
    """A swing joint bent the other way keeps its bend: the search from those starts is free to try,
    and on postures the game never uses it finds far less posture change (the benchmark: 1.45× the
    least possible without it, 1.13× with it, on random sets)."""
    chain, postures, directions = random_adelino_pairs(30, seed=19)
    with_branches, without = Erik(chain), Erik(chain, branches=False)
    gains = []
    for posture, direction in zip(postures, directions, strict=True):
        a, b = with_branches.solve(posture, direction), without.solve(posture, direction)
        assert a.error <= b.error + 1e-12 and chain.within_limits(a.angles_rad)
        assert angle_deg(chain.forward(a.angles_rad).effector_direction, direction) <= 0.5
        gains.append(b.posture_error - a.posture_error)
    assert np.mean(gains) > 0.01 and max(gains) > 0.1


def test_the_games_config_keeps_to_the_postures_branch() -> None:
    """The game's gaze follows a moving target: its config turns the branch search off (continuity)."""
    config = load_config()
    assert config.robot.erik.branches is False
    assert Erik.from_config(Chain.from_config(config.robot), config.robot.erik).parameters.branches is False


def test_edge_avoidance_keeps_every_answer_its_margin_inside_the_limits() -> None:
    """The game's config turns Ξ_AvoidEdges on: no servo goal sits on its limit, even for a posture on one."""
    chain, postures, directions = random_adelino_pairs(20, seed=5)
    erik = Erik(chain, avoid_edges=True, edge_margin_deg=2.0)
    margin = math.radians(2.0) - 1e-12
    for posture, direction in zip(postures, directions, strict=True):
        posture[1] = chain.max_rad[1]  # one joint exactly on its limit
        angles = erik.solve(posture, direction).angles_rad
        assert np.all(angles >= chain.min_rad + margin) and np.all(angles <= chain.max_rad - margin)
    assert load_config().robot.erik.avoid_edges is True
