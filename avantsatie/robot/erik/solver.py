"""The front end: `Erik(chain).solve(posture, target)`, and the error function for other solvers' answers.

Per solve: for a quaternion target the slide first (`slide.py`; again from the posture's other
branches when it changed the posture much); if its answer meets Threshold_ε it is returned.
Otherwise, and for every direction target, the search (`search.py`): the shape-aware warp, the
settle inside the limits, the CCD trick on a miss, the other branches when the posture changed much;
for a quaternion target its best is polished along the self-motion. The lowest combined error seen
is the answer (SelectBestSolution).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterator

import numpy as np

from avantsatie.robot.chain import Chain, angles_array
from avantsatie.robot.erik.model import Goal
from avantsatie.robot.erik.parameters import ErikParameters, Solution
from avantsatie.robot.erik.search import _BRANCH_POSTURE, Search
from avantsatie.robot.erik.slide import Slide

logger = logging.getLogger("avantsatie.robot.erik")

_SLIDE_BRANCH_POSTURE = 0.1  # a slide's answer changing the posture more than this: the other branches too


class _Best:
    """SelectBestSolution: the lowest combined error seen so far, and how many candidates were scored."""

    __slots__ = ("angles", "errors", "scored")

    def __init__(self) -> None:
        self.errors: tuple[float, float, float] = (math.inf, math.inf, math.inf)
        self.angles: list[float] = []
        self.scored = 0

    def offer(self, angles: list[float], errors: tuple[float, float, float]) -> None:
        self.scored += 1
        if errors[2] < self.errors[2]:
            self.errors, self.angles = errors, angles


class Erik(Search, Slide):
    """The solver for one chain. Keyword arguments are the fields of `ErikParameters` (the paper's
    values by default); read-only afterwards (`erik.parameters`), so what is derived from them cannot
    go stale."""

    __slots__ = ()

    def __init__(self, chain: Chain, **hyperparameters: object) -> None:
        if not isinstance(chain, Chain):
            raise ValueError(f"chain is {type(chain).__name__} (expected a Chain)")
        super().__init__(chain, ErikParameters.of(**hyperparameters))

    @classmethod
    def from_config(cls, chain: Chain, parameters: ErikParameters) -> Erik:
        """The solver with the hyperparameters of config.toml's `[robot.erik]` table."""
        return cls(chain, **dict(parameters))

    def solve(self, posture_rad: object, target: object) -> Solution:
        """Angles that aim the effector at `target` while keeping the shape of `posture_rad`.

        Args:
            posture_rad: one angle per joint (radians); it may lie outside the limits.
            target: a unit quaternion (w, x, y, z) for the effector's frame, or a 3-vector (any
                length) for its direction, roll free.

        Returns the best solution found, always inside the limits; an unreachable target is not an
        error. The same input always gives the same output.

        Raises:
            ValueError: a posture or target of the wrong shape, with NaN or inf, a zero direction,
                or a quaternion whose norm is not 1.
        """
        posture = [float(a) for a in angles_array(posture_rad, self._n, "posture_rad")]
        goal = self._goal(posture, target)
        return self._solve(posture, goal)

    def evaluate(self, angles_rad: object, posture_rad: object, target: object) -> tuple[float, float, float]:
        """(orientation_error, posture_error, combined error) of any angles, with ERIK's error function.

        For comparing other solvers on the same terms (the benchmark scores ikpy with it).
        """
        angles = [float(a) for a in angles_array(angles_rad, self._n)]
        posture = [float(a) for a in angles_array(posture_rad, self._n, "posture_rad")]
        return self._errors(angles, self._goal(posture, target))

    def bend_cos(self, k: int, angle_rad: float) -> float:
        """cos of joint k's bend at `angle_rad`: the posture error's per-joint quantity (Eq. 21–22)."""
        return self._bend_cos(k, angle_rad)

    def posture_weights(self) -> tuple[float, ...]:
        """Each joint's weight in the posture error: a^k normalised over the swing joints, 0 for twisters."""
        return tuple(self._weights)

    def paper_posture_error(self, angles_rad: object, posture_rad: object) -> float:
        """The literal Alg. 6 posture error: each bend from the joints' position differences.

        Per swing joint k, the bend is the angle between its segment ρ_{k+1} − ρ_k and its parent's
        ρ_k − ρ_{k−1} (the base's up for the root); a zero-length segment has no direction, so its
        joint contributes no term (skeleton C's joint 4 → 5). Normalised by Σ a^k over the swing
        joints, as Alg. 6 is. `posture_error` instead bends unit pointing axes (docs/robot.md).
        """
        angles = [float(a) for a in angles_array(angles_rad, self._n)]
        posture = [float(a) for a in angles_array(posture_rad, self._n, "posture_rad")]
        solved, wanted = self._position_bends(angles), self._position_bends(posture)
        total = 0.0
        for k, weight in enumerate(self._weights):
            if weight and solved[k] is not None and wanted[k] is not None:
                total += weight * 0.5 * abs(solved[k] - wanted[k])  # type: ignore[operator]
        return total

    def _solve(self, posture: list[float], goal: Goal) -> Solution:
        p = self.parameters
        best = _Best()

        def consider(angles: list[float]) -> bool:
            """SolutionOK: score, keep the best, say whether it is good enough."""
            errors = self._errors(angles, goal)
            best.offer(angles, errors)
            return errors[2] <= p.threshold

        def offer(angles: list[float], orientation: float, posture_error: float) -> bool:
            """SolutionOK for angles whose errors the slide already knows."""
            error = p.orientation_weight * orientation + p.posture_weight * posture_error
            best.offer(angles, (orientation, posture_error, error))
            return error <= p.threshold

        posture = self._avoid_posture_edges(posture) if p.avoid_edges else posture
        full_orientation = p.polish and goal.quat is not None
        if full_orientation:
            for starts in self._slide_starts(posture, best):
                slid = self._slide(starts, goal)
                if slid is not None:
                    offer(*slid)
        if not full_orientation or best.errors[2] > p.threshold:
            self._search(posture, goal, consider)
            if goal.quat is None and p.branches and best.errors[1] > _BRANCH_POSTURE:
                self._branches(posture, goal, consider)
            if full_orientation:
                angles = best.angles
                offer(*self._polish(angles, goal, best.errors[0], self._posture_error(angles, goal)))
        return self._answer(best, goal)

    def _slide_starts(self, posture: list[float], best: _Best) -> Iterator[list[list[float]]]:
        """The slide's starts: the posture, then (with `branches`, when that answer changed the posture
        much) its other branches, up to the mirror image the slide lands anyway, in one slide."""
        yield [posture]
        if self.parameters.branches and best.errors[1] > _SLIDE_BRANCH_POSTURE:
            yield list(self._branch_starts(posture, up_to_mirror=True))

    def _answer(self, best: _Best, goal: Goal) -> Solution:
        """The best solution as a `Solution`, never outside the limits."""
        angles = best.angles
        orientation_error, posture_error, error = best.errors
        if not all(lo <= a <= hi for lo, a, hi in zip(self._lo, angles, self._hi, strict=True)):
            # every write goes through SafeAngle, so this cannot happen; never hand out such angles anyway
            logger.error("erik: solution %s left the limits; clamped", angles)
            angles = [min(max(a, lo), hi) for lo, a, hi in zip(self._lo, angles, self._hi, strict=True)]
            orientation_error, posture_error, error = self._errors(angles, goal)
        array = np.array(angles, dtype=np.float64)
        array.flags.writeable = False
        converged = error <= self.parameters.threshold
        return Solution(array, orientation_error, posture_error, error, best.scored, converged)
