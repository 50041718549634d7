"""Posture synthesis, one interface for the study's three conditions.

Each tick the controller asks for the posture that shows the current expression mix (a crossfade
of Neutral/Warm/Cold weights) while the face looks along the gaze direction:

- `erik`: ERIK with the mix's posture (the weighted mix of the expression postures) and the direction;
- `ebps`: the authored table interpolated for the direction, per expression, then mixed — no IK;
- `control`: ERIK with Neutral always, whatever the game's hint.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Protocol

import numpy as np
import numpy.typing as npt

from avantsatie.config import Condition, Config
from avantsatie.messages import Expression
from avantsatie.robot import Chain, Erik
from avantsatie.robot import rotations as rot
from avantsatie.robot.arrays import Floats
from avantsatie.robot.ebps import EbpsTable, load_table, mirrored
from avantsatie.robot.expressions import Expressions

FloatArray = npt.NDArray[np.float64]
ExpressionMix = Mapping[Expression, float]


class PostureSynthesizer(Protocol):
    """Joint angles (radians, within the limits) for an expression mix and a gaze direction."""

    condition: Condition

    def synthesize(self, mix: ExpressionMix, direction: Sequence[float]) -> FloatArray: ...


def mixed_posture(postures: Mapping[Expression, Floats], mix: ExpressionMix) -> FloatArray:
    """The weighted mix of the expression postures (joint angles): in plain floats (ERIK's posture, every
    tick), the same products and sums as on arrays."""
    total: list[float] | None = None
    for expression, weight in mix.items():
        term = [weight * a for a in np.asarray(postures[expression], dtype=np.float64).tolist()]
        total = term if total is None else [t + u for t, u in zip(total, term, strict=True)]
    if total is None:
        raise ValueError("the expression mix is empty (expected a weight per expression)")
    return np.array(total)


class BranchKeeper:
    """Keeps consecutive solutions on one mirror image (see `ebps.mirrored`).

    ERIK may answer two nearby directions with the two mirror images of a posture — the same shape
    in space, but the base turned the other way round — especially near a base-yaw limit. Followed
    tick by tick that makes the robot swing its whole body between them. Each new solution is
    replaced by its mirror (clamped into the limits) when that is nearer the previous one and still
    faces within `tolerance_rad` of where the solution faces.
    """

    def __init__(self, chain: Chain, tolerance_rad: float = math.radians(4.0)) -> None:
        self.chain = chain
        self.tolerance_rad = tolerance_rad
        self.previous: FloatArray | None = None

    def keep(self, angles_rad: FloatArray) -> FloatArray:
        chosen = angles_rad
        other = mirrored(self.chain, angles_rad)
        if self.previous is not None and other is not None:
            other = self.chain.clamp(other)
            near = float(np.linalg.norm(other - self.previous)) < float(
                np.linalg.norm(angles_rad - self.previous)
            )
            if near and self._faces_alike(angles_rad, other):
                chosen = other
        self.previous = chosen
        return chosen

    def _faces_alike(self, a_rad: FloatArray, b_rad: FloatArray) -> bool:
        """Whether the two postures face within `tolerance_rad` of each other (plain-float kinematics)."""
        a = self.chain.effector_direction_of(a_rad.tolist())
        b = self.chain.effector_direction_of(b_rad.tolist())
        return math.acos(max(-1.0, min(1.0, rot.dot(a, b)))) <= self.tolerance_rad


class ErikSynthesizer:
    """ERIK keeps the mixed expression posture's shape while it aims the face along the direction."""

    condition = Condition.ERIK

    def __init__(self, erik: Erik, postures: Mapping[Expression, Floats]) -> None:
        self.erik = erik
        self.postures = {e: np.asarray(p, dtype=np.float64) for e, p in postures.items()}
        self.branch = BranchKeeper(erik.chain)

    def synthesize(self, mix: ExpressionMix, direction: Sequence[float]) -> FloatArray:
        solution = self.erik.solve(mixed_posture(self.postures, mix), direction)
        return self.branch.keep(np.asarray(solution.angles_rad, dtype=np.float64))


class ControlSynthesizer:
    """The control condition: ERIK's gaze with the Neutral posture always (no hints by posture)."""

    condition = Condition.CONTROL

    def __init__(self, erik: Erik, neutral_rad: Floats) -> None:
        self.erik = erik
        self.neutral_rad = np.asarray(neutral_rad, dtype=np.float64)
        self.branch = BranchKeeper(erik.chain)

    def synthesize(self, mix: ExpressionMix, direction: Sequence[float]) -> FloatArray:
        solution = self.erik.solve(self.neutral_rad, direction)
        return self.branch.keep(np.asarray(solution.angles_rad, dtype=np.float64))


class EbpsSynthesizer:
    """Example-based: the authored postures interpolated between the nearest directions, then mixed."""

    condition = Condition.EBPS

    def __init__(self, table: EbpsTable) -> None:
        self.table = table

    def synthesize(self, mix: ExpressionMix, direction: Sequence[float]) -> FloatArray:
        return self.table.blend(mix, direction)


def make_synthesizer(condition: Condition | str, config: Config) -> PostureSynthesizer:
    """The synthesizer of a study condition, built from the config (`ebps` reads the configured table).

    Raises:
        ValueError: `condition` is not erik, ebps or control.
        ConfigError: the EBPS table is missing or invalid.
    """
    try:
        condition = Condition(condition)
    except ValueError:
        known = ", ".join(c.value for c in Condition)
        raise ValueError(f"unknown condition {condition!r} (expected one of: {known})") from None
    if condition is Condition.EBPS:
        return EbpsSynthesizer(load_table(config.resolve(config.robot.ebps_table), config.robot))
    chain = Chain.from_config(config.robot)
    erik = Erik.from_config(chain, config.robot.erik)
    postures = Expressions.from_config(config.robot)
    if condition is Condition.CONTROL:
        return ControlSynthesizer(erik, postures[Expression.NEUTRAL])
    return ErikSynthesizer(erik, postures)
