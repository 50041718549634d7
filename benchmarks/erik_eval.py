"""ERIK evaluation: the paper's protocol on skeleton C, Adelino's game set, least-possible oracles, ikpy.

Run: `.venv/bin/python benchmarks/erik_eval.py [--quick | --full] [--ablate] [--pairs N] [--ikpy-pairs M]
[--oracle-pairs K]` (part of `make bench`). The default takes a few minutes; `--full` gives the
figures over the large sets; `--ablate` prints only the ablation table (each phase off in turn, on the
four sets).

The solver (`avantsatie/robot/erik/`) is an ERIK-style shape-aware descent with ERIK's error
function, joint limit model and CCD trick, not the paper's Alg. 3; a full orientation first gets the
slide (the posture and its mirror image landed on the orientation, the better one polished along the
self-motion). See docs/robot.md.

Skeleton C (the paper's Table 5–6: 5 DoF Y-X-X-Z-Y, ±π/2, lengths 10/30/30/0/40 from its DH table, here
in centimetres): postures sweep the three non-twister joints over ±90° in 15° steps (13³ = 2197; the
paper does not say its step, it had 3789), targets are every Y·X·Z yaw/pitch/roll combination on an
18° grid over [−π, π) (8000, upside-down and axis-aligned ones included), and a deterministic
sample of the 17.6 M (posture, target) pairs is solved. The game's working set is Adelino from
config.toml, its three expressions, aimed at faces over the play area, every white key and the
screen (`game_gaze_points_m`), as directions, and as full orientations: the same directions with
a roll spread over the whole turn (`rolled`). Times are the process's CPU time per solve (the
development machine is shared; wall time there mostly measures the other jobs), ikpy's likewise.

ikpy (scipy least squares) solves the same targets orientation-only from the posture as its start;
both are scored with ERIK's own error function (`Erik.evaluate`). Two bounds, neither a solver:
- the grid oracle (skeleton C): the lowest posture error any pose meeting the orientation exactly
  can have (a 1° grid over the bends, skeleton C's aim depending only on cos(θ2+θ3)·cos θ4), under
  the project's metric and under the literal Alg. 6 (`Erik.paper_posture_error`);
- the SLSQP oracle (both chains, both target kinds): scipy's SLSQP minimising the posture error
  within the limits, the orientation held within 0.5°, from the posture, the zero pose and four
  spread starts (either way up with the symmetric head); the least of them.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from avantsatie.config import load_config
from avantsatie.messages import Expression
from avantsatie.robot import Chain, Erik, Expressions, Joint
from avantsatie.robot import rotations as rot
from avantsatie.robot.expressions import game_gaze_points_m
from avantsatie.robot.rotations import Quat

HALF_PI = math.pi / 2
SEED = 20191118  # the arXiv version's date


def skeleton_c() -> Chain:
    """ERIK's skeleton C (Table 5/6): Y-X-X-Z-Y, ±π/2, segments 10, 30, 30, 0, 40 (cm) along +Y."""
    lengths = (0.10, 0.30, 0.30, 0.0, 0.40)
    axes = ((0, 1, 0), (1, 0, 0), (1, 0, 0), (0, 0, 1), (0, 1, 0))
    return Chain(
        [Joint(a, (0.0, length, 0.0), -HALF_PI, HALF_PI) for a, length in zip(axes, lengths, strict=True)]
    )


def paper_pairs(count: int) -> tuple[np.ndarray, np.ndarray]:
    """A deterministic sample of `count` (posture, target quaternion) pairs of the paper's protocol."""
    sweep = np.radians(np.arange(-90.0, 90.1, 15.0))
    postures = np.array([[0.0, a, b, c, 0.0] for a in sweep for b in sweep for c in sweep])
    angles = -math.pi + np.arange(20) * (2 * math.pi / 20)
    targets = []
    for yaw in angles:
        for pitch in angles:
            for roll in angles:
                q = rot.qmul(
                    rot.qmul(rot.qaxis_angle(rot.Y_AXIS, yaw), rot.qaxis_angle(rot.X_AXIS, pitch)),
                    rot.qaxis_angle(rot.Z_AXIS, roll),
                )
                targets.append(q)
    target_array = np.array(targets)
    rng = np.random.default_rng(SEED)
    picks = rng.choice(len(postures) * len(target_array), size=count, replace=False)
    return postures[picks // len(target_array)], target_array[picks % len(target_array)]


@dataclass
class Run:
    """Per-sample results of one solver on one set."""

    label: str
    orientation: np.ndarray
    posture: np.ndarray
    combined: np.ndarray
    direction_deg: np.ndarray
    time_ms: np.ndarray
    violations: int
    iterations: np.ndarray | None = None
    paper_posture: np.ndarray | None = None  # the literal Alg. 6 (`Erik.paper_posture_error`)
    gap_deg: np.ndarray | None = None  # orientation gap: the whole frame's for a quaternion target

    def head(self, m: int, label: str) -> Run:
        """The first `m` samples under another label."""

        def cut(values: np.ndarray | None) -> np.ndarray | None:
            return None if values is None else values[:m]

        return Run(
            label,
            self.orientation[:m],
            self.posture[:m],
            self.combined[:m],
            self.direction_deg[:m],
            self.time_ms[:m],
            0,
            cut(self.iterations),
            cut(self.paper_posture),
            cut(self.gap_deg),
        )


def direction_error_deg(chain: Chain, angles: np.ndarray, direction: np.ndarray) -> float:
    got = chain.forward(angles).effector_direction
    return math.degrees(math.acos(max(-1.0, min(1.0, float(np.dot(got, direction))))))


def gap_deg(erik: Erik, angles: np.ndarray, target: np.ndarray) -> float:
    """How far the effector is from the target: the direction's angle, or the frame's rotation angle."""
    if len(target) == 3:
        return direction_error_deg(erik.chain, angles, aim_of(erik.chain, target))
    effector = tuple(erik.chain.forward(angles).effector_rotation)
    wanted = [tuple(target)]
    if erik.parameters.symmetric_endpoint:
        wanted.append(rot.qmul(wanted[0], rot.qaxis_angle(erik.chain.joints[-1].pointing, math.pi)))
    return math.degrees(min(rot.qangle(q, effector) for q in wanted))


def rolled(targets: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Full orientations: each direction with a roll about it spread over the whole turn (golden ratio)."""
    out = []
    for i, target in enumerate(targets):
        direction = tuple(float(c) for c in np.asarray(target) / np.linalg.norm(target))
        roll = -math.pi + math.fmod(i * 0.618034, 1.0) * 2.0 * math.pi
        frame = rot.qmul(rot.qfrom_to(rot.Y_AXIS, direction), rot.qaxis_angle(rot.Y_AXIS, roll))  # type: ignore[arg-type]
        out.append(np.array(frame))
    return out


def run_erik(
    label: str, erik: Erik, postures: np.ndarray, targets: Sequence[np.ndarray], passes: int = 1
) -> Run:
    chain = erik.chain
    rows, times, iterations, directions, paper, gaps = [], [], [], [], [], []
    violations = 0
    for repeat in range(passes):
        for posture, target in zip(postures, targets, strict=True):
            start = time.process_time()
            solution = erik.solve(posture, target)
            times.append((time.process_time() - start) * 1e3)
            if repeat:
                continue
            rows.append((solution.orientation_error, solution.posture_error, solution.error))
            iterations.append(solution.iterations)
            violations += not chain.within_limits(solution.angles_rad)
            directions.append(direction_error_deg(chain, solution.angles_rad, aim_of(chain, target)))
            paper.append(erik.paper_posture_error(solution.angles_rad, posture))
            gaps.append(gap_deg(erik, solution.angles_rad, target))
    errors = np.array(rows)
    return Run(
        label,
        errors[:, 0],
        errors[:, 1],
        errors[:, 2],
        np.array(directions),
        np.array(times),
        violations,
        np.array(iterations),
        np.array(paper),
        np.array(gaps),
    )


def aim_of(chain: Chain, target: np.ndarray) -> np.ndarray:
    """The direction a target asks the effector to point along."""
    if len(target) == 3:
        return np.asarray(target) / np.linalg.norm(target)
    return np.array(rot.qrotate(tuple(target), chain.joints[-1].pointing))


def ikpy_chain(chain: Chain) -> object:
    """The same chain for ikpy: link k turns about joint k's axis after the previous segment."""
    from ikpy.chain import Chain as IkpyChain
    from ikpy.link import OriginLink, URDFLink

    links = [OriginLink()]
    offset = (0.0, 0.0, 0.0)
    for index, joint in enumerate(chain.joints):
        links.append(
            URDFLink(
                f"j{index}",
                origin_translation=list(offset),
                origin_orientation=[0.0, 0.0, 0.0],
                rotation=list(joint.axis),
                bounds=(joint.min_rad, joint.max_rad),
            )
        )
        offset = joint.segment_m
    links.append(
        URDFLink(
            "tip", origin_translation=list(offset), origin_orientation=[0.0, 0.0, 0.0], joint_type="fixed"
        )
    )
    mask = [False] + [True] * len(chain.joints) + [False]
    return IkpyChain(links, active_links_mask=mask)


def run_ikpy(label: str, erik: Erik, postures: np.ndarray, targets: Sequence[np.ndarray]) -> Run:
    import warnings

    chain = erik.chain
    peer = ikpy_chain(chain)
    check = np.array([0.3, -0.2, 0.5, 0.1, -0.4][: len(chain)] + [0.0] * max(0, len(chain) - 5))
    ours = chain.forward(check).positions_m[-1]
    theirs = peer.forward_kinematics(np.concatenate([[0.0], check, [0.0]]))[:3, 3]
    assert np.allclose(ours, theirs, atol=1e-9), (ours, theirs)
    rows, times, directions, paper, gaps = [], [], [], [], []
    violations = 0
    for posture, target in zip(postures, targets, strict=True):
        start_angles = np.concatenate([[0.0], np.clip(posture, chain.min_rad, chain.max_rad), [0.0]])
        if len(target) == 3:
            kwargs = {"target_orientation": aim_of(chain, target), "orientation_mode": "Y"}
        else:
            matrix = np.array(rot.quat_to_matrix(tuple(target)))
            kwargs = {"target_orientation": matrix, "orientation_mode": "all"}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            start = time.process_time()
            full = peer.inverse_kinematics(initial_position=start_angles, **kwargs)
            times.append((time.process_time() - start) * 1e3)
        angles = np.asarray(full[1:-1], dtype=np.float64)
        violations += not chain.within_limits(angles, 1e-9)
        angles = np.clip(angles, chain.min_rad, chain.max_rad)
        rows.append(erik.evaluate(angles, posture, target))
        directions.append(direction_error_deg(chain, angles, aim_of(chain, target)))
        paper.append(erik.paper_posture_error(angles, posture))
        gaps.append(gap_deg(erik, angles, target))
    errors = np.array(rows)
    return Run(
        label,
        errors[:, 0],
        errors[:, 1],
        errors[:, 2],
        np.array(directions),
        np.array(times),
        violations,
        None,
        np.array(paper),
        np.array(gaps),
    )


def posture_oracle(erik: Erik, postures: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Skeleton C: the least posture error of any in-limit pose that points exactly along each target.

    Two bounds, from one pass: under the project's metric, and under the literal Alg. 6, where the Z
    joint's own segment (4 → 5) has length 0, so its term drops out (the normalisation stays Σ a^i
    over the three swing joints).

    The effector's direction makes cos φ = cos(θ2+θ3)·cos θ4 with the vertical (the base yaw sets the
    azimuth, the tip twist and the symmetric head any roll). Two of the three bends run over a 1° grid
    and the third is solved for exactly, each of the three ways (so optima on a limit or at θ4 = 0
    are not missed between grid points), and the bend terms of the error function are minimised.
    """
    grid = np.radians(np.arange(-90.0, 90.01, 1.0))
    g1, g2 = np.meshgrid(grid, grid, indexing="ij")
    weights = np.array([erik.parameters.error_aggravation**i for i in (1, 2, 3)])
    weights /= weights.sum()
    half = math.pi / 2 + 1e-12
    out = np.empty((2, len(postures)))
    for i, (posture, target) in enumerate(zip(postures, targets, strict=True)):
        up = aim_of(erik.chain, target)[1]
        ref = np.cos(posture[1:4])

        def cost(
            t2: np.ndarray, t3: np.ndarray, c4: np.ndarray, ok: np.ndarray, ref: np.ndarray = ref
        ) -> np.ndarray:
            pitches = 0.5 * (
                weights[0] * np.abs(np.cos(t2) - ref[0]) + weights[1] * np.abs(np.cos(t3) - ref[1])
            )
            error = pitches + 0.5 * weights[2] * np.abs(c4 - ref[2])
            return np.array([np.min(np.where(ok, error, np.inf)), np.min(np.where(ok, pitches, np.inf))])

        best = np.array([math.inf, math.inf])
        with np.errstate(divide="ignore", invalid="ignore"):
            # θ2, θ3 on the grid, θ4 solved: cos θ4 = up / cos(θ2 + θ3)
            c4 = up / np.cos(g1 + g2)
            best = np.minimum(best, cost(g1, g2, c4, np.isfinite(c4) & (c4 >= 0.0) & (c4 <= 1.0)))
            # θ2 or θ3 and θ4 on the grid, the other pitch solved: cos(θ2 + θ3) = up / cos θ4
            ratio = up / np.cos(g2)
            valid = np.abs(ratio) <= 1.0
            total = np.arccos(np.clip(ratio, -1.0, 1.0))
            for sign in (1.0, -1.0):
                other = sign * total - g1
                ok = valid & (np.abs(other) <= half)
                best = np.minimum(
                    best, np.minimum(cost(g1, other, np.cos(g2), ok), cost(other, g1, np.cos(g2), ok))
                )
        out[:, i] = best
    return out[0], out[1]


def spread_poses(chain: Chain, count: int) -> list[np.ndarray]:
    """Deterministic starts spread over the joints' ranges (a Kronecker sequence)."""
    return [
        np.array(
            [
                j.min_rad + (j.max_rad - j.min_rad) * math.fmod(m * (0.5 + 0.618034 * (k + 1)), 1.0)
                for k, j in enumerate(chain.joints)
            ]
        )
        for m in range(1, count + 1)
    ]


def slsqp_oracle(erik: Erik, posture: np.ndarray, target: np.ndarray, gap_limit_deg: float = 0.5) -> float:
    """The least posture error SLSQP finds within the limits with the orientation within `gap_limit_deg`.

    The L1 posture error becomes linear with one slack per swing joint (s ≥ ±(cos bend − cos bend_Ψ));
    the orientation is one smooth constraint: ⟨τ, Ω_EE⟩² ≥ cos²(gap/2) for a quaternion (either way up
    with the symmetric head, one run each), e·d ≥ cos(gap) for a direction. inf if no start is feasible.
    """
    from scipy.optimize import minimize

    chain = erik.chain
    n = len(chain)
    bending = [k for k, j in enumerate(chain.joints) if not j.is_twister]
    reference = [erik.bend_cos(k, float(posture[k])) for k in bending]
    weights = erik.posture_weights()
    gradient = np.zeros(n + len(bending))
    gradient[n:] = [0.5 * weights[k] for k in bending]
    bounds = [*zip(chain.min_rad, chain.max_rad, strict=True), *[(0.0, 2.0)] * len(bending)]
    tip = chain.joints[-1].pointing
    if len(target) == 4:
        wanted: list[Quat | None] = [tuple(target)]  # type: ignore[list-item]
        if erik.parameters.symmetric_endpoint:
            wanted.append(rot.qmul(tuple(target), rot.qaxis_angle(tip, math.pi)))  # type: ignore[arg-type]
        floor = math.cos(math.radians(gap_limit_deg) / 2) ** 2
    else:
        wanted = [None]
        direction = tuple(float(c) for c in np.asarray(target) / np.linalg.norm(target))
        floor = math.cos(math.radians(gap_limit_deg))
    starts = [np.clip(posture, chain.min_rad, chain.max_rad), np.zeros(n), *spread_poses(chain, 4)]
    best = math.inf
    for frame in wanted:

        def aim(theta: np.ndarray, frame: Quat | None = frame) -> float:
            effector = chain.world_rotations([float(a) for a in theta])[-1]
            if frame is None:
                return rot.dot(rot.qrotate(effector, tip), direction) - floor  # type: ignore[arg-type]
            return rot.qdot(frame, effector) ** 2 - floor

        def constraints(x: np.ndarray) -> np.ndarray:
            theta, slack = x[:n], x[n:]
            miss = [erik.bend_cos(k, float(theta[k])) - r for k, r in zip(bending, reference, strict=True)]
            return np.array([*(slack - miss), *(slack + miss), aim(theta)])

        for start in starts:
            slack = [
                abs(erik.bend_cos(k, float(start[k])) - r) for k, r in zip(bending, reference, strict=True)
            ]
            result = minimize(
                lambda x: float(gradient @ x),
                np.concatenate([start, slack]),
                jac=lambda x: gradient,
                method="SLSQP",
                bounds=bounds,
                constraints=[{"type": "ineq", "fun": constraints}],
                options={"maxiter": 200, "ftol": 1e-10},
            )
            theta = np.clip(result.x[:n], chain.min_rad, chain.max_rad)
            if aim(theta) >= -1e-7:
                best = min(best, erik.evaluate(theta, posture, target)[1])
    return best


def game_set(passes: int) -> tuple[Erik, np.ndarray, list[np.ndarray], int]:
    config = load_config()
    chain = Chain.from_config(config.robot)
    erik = Erik.from_config(chain, config.robot.erik)
    expressions = Expressions.from_config(config.robot)
    eye = chain.forward(expressions[Expression.NEUTRAL]).positions_m[-1]
    points = game_gaze_points_m(config)
    postures, targets = [], []
    for expression in Expression:
        for point in points:
            postures.append(expressions[expression])
            targets.append(point - eye)
    return erik, np.array(postures), targets, passes


def random_set(
    chain: Chain, count: int, *, full: bool, seed: int = SEED
) -> tuple[np.ndarray, list[np.ndarray]]:
    """An independent set the solver was not tuned on: random Adelino-like postures and targets.

    Postures: every joint uniform over ±60° (inside Adelino's ±90°, where expressive postures live).
    Targets: directions with an azimuth uniform over ±80° and an elevation over −30°…+40° (the front
    half-space a face or a key can be in); for `full`, each with a roll uniform over the whole turn.
    """
    rng = np.random.default_rng(seed + (1 if full else 0))
    limit = np.radians(60.0)
    postures = np.clip(rng.uniform(-limit, limit, (count, len(chain))), chain.min_rad, chain.max_rad)
    targets: list[np.ndarray] = []
    for azimuth, elevation, roll in zip(
        rng.uniform(-math.radians(80), math.radians(80), count),
        rng.uniform(-math.radians(30), math.radians(40), count),
        rng.uniform(-math.pi, math.pi, count),
        strict=True,
    ):
        direction = (
            math.sin(azimuth) * math.cos(elevation),
            math.sin(elevation),
            math.cos(azimuth) * math.cos(elevation),
        )
        if full:
            frame = rot.qmul(rot.qfrom_to(rot.Y_AXIS, direction), rot.qaxis_angle(rot.Y_AXIS, roll))
            targets.append(np.array(frame))
        else:
            targets.append(np.array(direction))
    return postures, targets


# each phase off in turn: the `ErikParameters` switch that turns it off
ABLATIONS: tuple[tuple[str, dict[str, bool]], ...] = (
    ("all phases", {}),
    ("no shape-aware descent (BWCD alone)", {"shape_aware": False}),
    ("no slide + polish", {"polish": False}),
    ("no CCD trick", {"ccd_trick": False}),
    ("no other branches", {"branches": False}),
)


def with_parameters(erik: Erik, **changes: bool) -> Erik:
    """The same solver with some parameters changed."""
    return Erik(erik.chain, **{**dict(erik.parameters), **changes})


def print_ablation(sets: list[tuple[str, Erik, np.ndarray, list[np.ndarray]]]) -> None:
    """Each phase off in turn on each set: posture ε, orientation ε, p95 aim gap (°), median ms."""
    header = "| phases | " + " | ".join(label for label, *_ in sets) + " |"
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    for name, changes in ABLATIONS:
        cells = []
        for label, erik, postures, targets in sets:
            run = run_erik(label, with_parameters(erik, **changes), postures, targets)
            assert run.gap_deg is not None
            cells.append(
                f"{run.posture.mean():.4f} / {run.orientation.mean():.5f}"
                f" / {np.percentile(run.gap_deg, 95):.2f}°"
                f" / {np.median(run.time_ms):.2f} ms"
                + (f" ({run.violations} violations)" if run.violations else "")
            )
        print(f"| {name} | " + " | ".join(cells) + " |")


def stat(values: np.ndarray) -> str:
    return f"{values.mean():.5f} ± {values.std():.5f}"


def print_table(runs: list[Run]) -> None:
    header = (
        "| set / solver | n | orientation ε | posture ε | posture ε, Alg. 6 | combined ε"
        " | direction ° mean / max | iterations min / mean / max"
        + " | ms median / p95 / p99 / max | limit violations |"
    )
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    for r in runs:
        iterations = (
            f"{r.iterations.min()} / {r.iterations.mean():.2f} / {r.iterations.max()}"
            if r.iterations is not None
            else "—"
        )
        paper = stat(r.paper_posture) if r.paper_posture is not None else "—"
        times = np.percentile(r.time_ms, [50, 95, 99])
        print(
            f"| {r.label} | {len(r.orientation)} | {stat(r.orientation)} | {stat(r.posture)} | {paper}"
            f" | {stat(r.combined)}"
            f" | {r.direction_deg.mean():.3f} / {r.direction_deg.max():.2f} | {iterations}"
            f" | {times[0]:.2f} / {times[1]:.2f} / {times[2]:.2f} / {r.time_ms.max():.1f} | {r.violations} |"
        )


@dataclass
class OracleRow:
    """ERIK and ikpy against the SLSQP oracle on one set."""

    label: str
    erik: Run
    ikpy: Run
    oracle: np.ndarray  # inf where no start met the orientation

    @property
    def feasible(self) -> np.ndarray:
        return np.isfinite(self.oracle)

    @property
    def ratio(self) -> float:
        f = self.feasible
        return float(self.erik.posture[f].mean() / self.oracle[f].mean())

    @property
    def speed(self) -> float:
        return float(np.median(self.ikpy.time_ms) / np.median(self.erik.time_ms))


def oracle_row(label: str, erik: Erik, postures: np.ndarray, targets: Sequence[np.ndarray]) -> OracleRow:
    ours = run_erik(label, erik, postures, targets)
    theirs = run_ikpy(label, erik, postures, targets)
    oracle = np.array([slsqp_oracle(erik, p, t) for p, t in zip(postures, targets, strict=True)])
    return OracleRow(label, ours, theirs, oracle)


def print_oracle_table(rows: list[OracleRow]) -> None:
    header = (
        "| set | n (oracle feasible) | ERIK posture ε | oracle posture ε | ERIK / oracle | ikpy posture ε"
        " | ERIK within 0.5° | ERIK ms median | ikpy ms median | ERIK speed × ikpy"
        " | limit violations ERIK / ikpy |"
    )
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    for row in rows:
        f = row.feasible
        within = float(np.mean(row.erik.gap_deg <= 0.5)) if row.erik.gap_deg is not None else math.nan
        print(
            f"| {row.label} | {len(f)} ({f.sum()}) | {row.erik.posture[f].mean():.4f}"
            f" | {row.oracle[f].mean():.4f} | {row.ratio:.2f}× | {row.ikpy.posture[f].mean():.4f}"
            + f" | {100 * within:.1f} %"
            f" | {np.median(row.erik.time_ms):.2f} | {np.median(row.ikpy.time_ms):.2f} | {row.speed:.1f}×"
            f" | {row.erik.violations} / {row.ikpy.violations} |"
        )


def check(label: str, ok: bool, detail: str) -> str:
    return f"- [{'x' if ok else ' '}] {label}: {detail}"


def shuffled(count: int, seed: int = SEED) -> np.ndarray:
    return np.random.default_rng(seed).permutation(count)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        epilog="The default run takes a few minutes; --full runs the large sets (about half an hour).",
    )
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="a small run for iterating (a minute)")
    size.add_argument("--full", action="store_true", help="the large sets (the sizes below in brackets)")
    parser.add_argument(
        "--ablate", action="store_true", help="only the ablation table: each phase off in turn"
    )
    parser.add_argument("--pairs", type=int, help="skeleton C pairs (default 1500 [20000]; --quick 500)")
    parser.add_argument(
        "--ikpy-pairs", type=int, help="of which ikpy also solves (default 60 [400]; --quick 30)"
    )
    parser.add_argument(
        "--game-passes", type=int, help="timing passes over the game set (default 2 [10]; --quick 1)"
    )
    parser.add_argument(
        "--oracle-pairs", type=int, help="pairs per SLSQP-oracle set (default 30 [200]; --quick 12)"
    )
    args = parser.parse_args(argv)

    def sized(given: int | None, default: int, full: int, quick: int) -> int:
        return given or (full if args.full else quick if args.quick else default)

    pairs = sized(args.pairs, 1500, 20_000, 500)
    m = sized(args.ikpy_pairs, 60, 400, 30)
    game_passes = sized(args.game_passes, 2, 10, 1)
    k = sized(args.oracle_pairs, 30, 200, 12)
    progress: Callable[[str], None] = lambda what: print(f"… {what}", file=sys.stderr, flush=True)  # noqa: E731

    started = time.perf_counter()
    load = os.getloadavg()[0]
    chain = skeleton_c()
    postures, targets = paper_pairs(pairs)
    symmetric = Erik(chain, symmetric_endpoint=True)
    plain = Erik(chain)
    if args.ablate:
        progress(f"ablation: {len(ABLATIONS)} variants on four sets ({pairs} skeleton-C pairs, the game set)")
        erik, game_postures, game_targets, _ = game_set(1)
        erik = Erik(erik.chain)  # the library's defaults: every phase on
        print(f"\nERIK ablation (load average {load:.2f} on {os.cpu_count()} cores at the start); each cell:")
        print("posture ε / orientation ε / p95 aim gap / median ms\n")
        print_ablation(
            [
                ("C, direction", symmetric, postures, [aim_of(chain, t) for t in targets]),
                ("C, full orientation", symmetric, postures, list(targets)),
                ("Adelino game set, direction", erik, game_postures, game_targets),
                ("Adelino game set, full orientation", erik, game_postures, rolled(game_targets)),
            ]
        )
        print(f"\n(ran in {time.perf_counter() - started:.0f} s)")
        return 0
    progress(f"skeleton C, {pairs} pairs, symmetric head")
    c_sym = run_erik("C, ERIK, symmetric head", symmetric, postures, list(targets))
    progress("skeleton C, head one way up")
    c_plain = run_erik("C, ERIK, head one way up", plain, postures, list(targets))
    progress("skeleton C, grid oracles (the project's metric and Alg. 6)")
    oracle, paper_oracle = posture_oracle(symmetric, postures, targets)
    progress(f"skeleton C, ikpy on {m} pairs")
    c_ikpy = run_ikpy(f"C, ikpy (first {m} pairs)", symmetric, postures[:m], list(targets[:m]))
    c_sub = c_sym.head(m, f"C, ERIK, symmetric (same {m} pairs)")
    progress("game working set")
    erik, game_postures, game_targets, passes = game_set(game_passes)
    g_erik = run_erik(f"Adelino game set ({passes} timing passes)", erik, game_postures, game_targets, passes)
    progress("game working set, ikpy")
    g_ikpy = run_ikpy("Adelino game set, ikpy", erik, game_postures, game_targets)
    game_quats = rolled(game_targets)
    progress("game working set, full orientations")
    q_erik = run_erik("Adelino game set, full orientations", erik, game_postures, game_quats)
    progress(f"SLSQP oracle sets, {k} pairs each")
    directions = [aim_of(chain, t) for t in targets[:k]]
    library = Erik(erik.chain)
    pick = shuffled(len(game_postures))[:k]
    oracle_rows = [
        oracle_row("C, direction", symmetric, postures[:k], directions),
        oracle_row("C, full orientation", symmetric, postures[:k], list(targets[:k])),
        oracle_row("Adelino, direction", erik, game_postures[pick], [game_targets[i] for i in pick]),
        oracle_row("Adelino, full orientation", erik, game_postures[pick], [game_quats[i] for i in pick]),
        # the library's defaults (`Erik(chain)`: the game's config turns `branches` off, for continuity)
        oracle_row("Adelino, random, direction", library, *random_set(erik.chain, k, full=False)),
        oracle_row("Adelino, random, full orientation", library, *random_set(erik.chain, k, full=True)),
    ]

    print(f"\nERIK evaluation (load average {load:.2f} on {os.cpu_count()} cores at the start)\n")
    print_table([c_sym, c_plain, c_sub, c_ikpy, g_erik, g_ikpy, q_erik])
    print(
        "\nAgainst the SLSQP oracle (the least posture ε within the limits, orientation within 0.5°;"
        f" {k} pairs per set: skeleton C's first pairs, Adelino's game set shuffled),"
        + " ikpy solving the same pairs:\n"
    )
    print_oracle_table(oracle_rows)
    exact = c_sym.direction_deg <= 0.1
    assert c_sym.paper_posture is not None
    ours, ours_paper = c_sym.posture, c_sym.paper_posture
    print(
        f"\nGrid oracle on the {pairs} skeleton-C pairs (the least posture ε of any pose meeting the"
        f" orientation exactly): {stat(oracle)}; under the literal Alg. 6 (position differences, the"
        f" zero-length link 4 → 5 contributes no term): {stat(paper_oracle)}. On the {exact.sum()} pairs"
        f" where ERIK (symmetric head) meets the direction within 0.1°: posture ε {ours[exact].mean():.5f}"
        f" against {oracle[exact].mean():.5f} ({ours[exact].mean() / oracle[exact].mean():.2f}×), Alg. 6"
        f" {ours_paper[exact].mean():.5f} against {paper_oracle[exact].mean():.5f}"
        f" ({ours_paper[exact].mean() / paper_oracle[exact].mean():.2f}×: ERIK minimises the project's"
        " metric, which also counts the Z joint's bend)."
    )
    print(
        "The paper's Table 9 'combined' 0.0266 is ε_O + ε_P (0.00582 + 0.0208) unweighted; ours that way:"
        f" {c_sym.orientation.mean() + c_sym.posture.mean():.5f} (Alg. 6:"
        f" {c_sym.orientation.mean() + c_sym.paper_posture.mean():.5f})."
    )
    ikpy_speed = float(np.median(c_ikpy.time_ms) / np.median(c_sub.time_ms))
    game_speed = float(np.median(g_ikpy.time_ms) / np.median(g_erik.time_ms))
    violations = sum(r.violations for r in (c_sym, c_plain, g_erik, q_erik)) + sum(
        r.erik.violations for r in oracle_rows
    )
    print("\nGoals (issues 3, 13 and 19):")
    goals = [
        check(
            "mean orientation ε ≤ 0.0058 on C",
            c_sym.orientation.mean() <= 0.0058,
            f"{c_sym.orientation.mean():.5f}",
        ),
        check(
            "mean posture ε ≤ 0.0208 on C (the paper's)",
            c_sym.posture.mean() <= 0.0208,
            f"{c_sym.posture.mean():.5f}; Alg. 6 {c_sym.paper_posture.mean():.5f} (the grid oracles:"
            f" {oracle.mean():.5f}, Alg. 6 {paper_oracle.mean():.5f}: see docs/robot.md)",
        ),
        check(
            "posture ε ≤ 1.3× the SLSQP oracle, both target kinds, C and Adelino",
            all(r.ratio <= 1.3 for r in oracle_rows),
            ", ".join(f"{r.label} {r.ratio:.2f}×" for r in oracle_rows),
        ),
        check(
            "posture ε ≤ 1.15× the SLSQP oracle on the random (independent) sets, both target kinds",
            all(r.ratio <= 1.15 for r in oracle_rows if "random" in r.label),
            ", ".join(f"{r.label} {r.ratio:.2f}×" for r in oracle_rows if "random" in r.label),
        ),
        check("zero limit violations", violations == 0, f"{violations}"),
        check(
            "median ≤ 2 ms, p99 ≤ 10 ms (5 joints)",
            all(np.median(r.time_ms) <= 2 and np.percentile(r.time_ms, 99) <= 10 for r in (c_sym, g_erik)),
            ", ".join(
                f"{r.label.split(',')[0]}: {np.median(r.time_ms):.2f} / {np.percentile(r.time_ms, 99):.2f} ms"
                for r in (c_sym, c_plain, g_erik, q_erik)
            ),
        ),
        check(
            "≥ 10× faster than ikpy (median, same run) on every oracle set",
            all(r.speed >= 10 for r in oracle_rows),
            ", ".join(f"{r.label} {r.speed:.1f}×" for r in oracle_rows)
            + f"; the big sets: {ikpy_speed:.1f}× on C, {game_speed:.1f}× on the game set",
        ),
        check(
            "posture ε well under ikpy's",
            c_sub.posture.mean() < 0.75 * c_ikpy.posture.mean()
            and g_erik.posture.mean() < 0.75 * g_ikpy.posture.mean(),
            f"C {c_sub.posture.mean():.4f} vs {c_ikpy.posture.mean():.4f};"
            f" game {g_erik.posture.mean():.4f} vs {g_ikpy.posture.mean():.4f}",
        ),
    ]
    print("\n".join(goals))
    print(f"\n(ran in {time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
