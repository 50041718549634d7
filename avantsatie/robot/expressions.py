"""The robot's three expressive postures (config.toml `[robot.expressions]`) and a classifier for them.

The classifier answers "which expression is the robot showing?" from joint angles alone, so tests can
check the hint survives gaze, blending, breathing and filtering. It compares the *bending* joints
(twisters, such as the base yaw that follows the gaze, carry no expression) and is blind to one
mirror: when ERIK turns a base twister by a half turn it negates the bends above it (docs/erik.md,
SafeTwist), which leaves every segment's direction, and so the robot's visible shape, unchanged.

Where it has the robot's ERIK (`Expressions.from_config`), the references are the expressions *aimed
where the robot is looking* (the direction of its face, by forward kinematics): looking down at a key
bends any posture forwards, and what a viewer compares is the robot with how each expression would
look here. Without one, the references are the postures as configured.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping

import numpy as np

from avantsatie.config import Config, RobotConfig
from avantsatie.messages import Expression
from avantsatie.music.keys import KeyLayout
from avantsatie.notes import is_black
from avantsatie.robot.chain import Chain, FloatArray, angles_array
from avantsatie.robot.erik import Erik


class Expressions(Mapping[Expression, FloatArray]):
    """Expression → posture (radians, one angle per joint), with which joints bend.

    Args:
        postures: one posture per expression, all the same length.
        bending: per joint, whether it bends the chain (not a twister); from `erik`'s chain if given,
            else all True.
        erik: the robot's solver; with it the classifier compares against the expressions aimed
            where the robot looks.
    """

    def __init__(
        self, postures: Mapping[Expression, object], bending: object | None = None, erik: Erik | None = None
    ) -> None:
        if not postures:
            raise ValueError("no expression postures given (expected one per Expression)")
        count = len(np.asarray(next(iter(postures.values())), dtype=np.float64).reshape(-1))
        self._postures: dict[Expression, FloatArray] = {}
        for expression, posture in postures.items():
            if not isinstance(expression, Expression):
                raise ValueError(f"{expression!r} is not an Expression (expected Expression.NEUTRAL, …)")
            array = angles_array(posture, count, f"{expression.value} posture")
            array.flags.writeable = False
            self._postures[expression] = array
        if erik is not None and len(erik.chain) != count:
            raise ValueError(f"erik's chain has {len(erik.chain)} joints (expected {count}, one per angle)")
        if bending is None:
            bending = [not j.is_twister for j in erik.chain.joints] if erik is not None else [True] * count
        mask = np.asarray(bending, dtype=bool)
        if mask.shape != (count,):
            raise ValueError(f"bending has shape {mask.shape} (expected ({count},), one flag per joint)")
        if not mask.any():
            raise ValueError(
                "no joint bends (expected at least one non-twister joint to tell postures apart)"
            )
        mask.flags.writeable = False
        self.bending = mask
        self.erik = erik

    @classmethod
    def from_config(cls, robot: RobotConfig) -> Expressions:
        """The postures of `[robot.expressions]` in radians, with the robot's chain and ERIK."""
        chain = Chain.from_config(robot)
        degrees = {
            Expression.NEUTRAL: robot.expressions.neutral_deg,
            Expression.WARM: robot.expressions.warm_deg,
            Expression.COLD: robot.expressions.cold_deg,
        }
        return cls(
            {e: [math.radians(a) for a in angles] for e, angles in degrees.items()},
            erik=Erik.from_config(chain, robot.erik),
        )

    def __getitem__(self, expression: Expression) -> FloatArray:
        return self._postures[expression]

    def __iter__(self) -> Iterator[Expression]:
        return iter(self._postures)

    def __len__(self) -> int:
        return len(self._postures)

    def distance_rad(self, angles_rad: object, expression: Expression) -> float:
        """Euclidean distance (rad) over the bending joints to an expression's posture or its mirror."""
        return self._distance(angles_array(angles_rad, len(self.bending)), self._postures[expression])

    def references(self, angles_rad: object) -> dict[Expression, FloatArray]:
        """What each expression looks like where `angles_rad` looks (the postures as such without ERIK)."""
        angles = angles_array(angles_rad, len(self.bending))
        if self.erik is None:
            return dict(self._postures)
        direction = self.erik.chain.forward(angles).effector_direction
        return {e: self.erik.solve(p, direction).angles_rad for e, p in self._postures.items()}

    def classify(self, angles_rad: object) -> Expression:
        """The expression whose reference (see `references`), or its mirror, is nearest to `angles_rad`."""
        angles = angles_array(angles_rad, len(self.bending))
        references = self.references(angles)
        return min(references, key=lambda e: (self._distance(angles, references[e]), e.value))

    def _distance(self, angles: FloatArray, reference: FloatArray) -> float:
        a, r = angles[self.bending], reference[self.bending]
        return float(min(np.linalg.norm(a - r), np.linalg.norm(a + r)))


def classify_expression(angles_rad: object, references: Mapping[Expression, object]) -> Expression:
    """The nearest reference expression to `angles_rad` (see `Expressions.classify`).

    A plain mapping of postures counts every joint as bending and compares with them as they are.

    Raises:
        ValueError: the angles or postures have the wrong shape or are not finite.
    """
    table = references if isinstance(references, Expressions) else Expressions(references)
    return table.classify(angles_rad)


def game_gaze_points_m(config: Config, *, across: int = 8, deep: int = 3, heights: int = 3) -> FloatArray:
    """Where the robot looks during the game (robot frame, metres), for checking the expressions.

    Faces on an `across` × `deep` × `heights` grid over the play area (the floor piano's keys, from the
    lowest to the highest white key, from just in front of them to a quarter metre behind; eyes from
    0.4 m below to 0.2 m above `sim.player_eye_height_m`), then every white key's centre on the
    floor (deictic gaze), then `screen.center_m`.
    """
    keys = KeyLayout(config.piano)
    whites = [note for note in keys.notes if not is_black(note)]
    first, last = np.array(keys.center_m(whites[0])), np.array(keys.center_m(whites[-1]))
    depth = config.piano.geometry.white_key_depth_m
    eye = config.sim.player_eye_height_m
    points = []
    for height in np.linspace(eye - 0.4, eye + 0.2, heights):
        for back in np.linspace(-0.5 * depth - 0.05, 0.5 * depth + 0.25, deep):
            for t in np.linspace(0.0, 1.0, across):
                x, _, z = first + t * (last - first)
                points.append((x, height, z + back))
    points.extend(keys.center_m(note) for note in whites)
    points.append(config.screen.center_m)
    return np.array(points, dtype=np.float64)
