"""The search: the shape-aware warp of the posture, the settle inside the limits, and the CCD trick.

Warp (BWCD_Posture): the posture is turned, ignoring the limits, until the effector points along the
target direction. [PROJECT CHOICE] BWCD's root→tip order is the paper's way of putting the warp where
it costs the least shape; here that cost is explicit: each step moves the joint that buys the most
aim per unit of posture error (Eq. 21–22's own per-joint term), so twisters, which cost nothing, go
first (`_descend`). Twisters are then folded into their limits with SafeTwist where the chain allows.
Settle (BWCD_Solution): the warp clamped into the limits, the same descent inside them (for a
quaternion target, once the direction is close, on the whole frame), root→tip BWCD sweeps to
CCDPrecision, and the effector twist for the roll. CCD trick (Alg. 22): when that misses, CCD from
the solution and the zero pose and, when the aim itself was missed, from a dozen spread poses.
Other branches [PROJECT CHOICE]: the search again from the posture with bending joints bent the other
way (the same bends), when the answer changed the posture much.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterator

from avantsatie.robot import rotations as rot
from avantsatie.robot.erik.aim import AimError, Move
from avantsatie.robot.erik.limits import Limits
from avantsatie.robot.erik.model import Goal
from avantsatie.robot.rotations import Vec3

_TINY_STEP = 1e-12
_EXTRA_SEEDS = 12  # CCD-trick starts beyond the solution and the zero pose, when the aim was missed
_GOLDEN = 0.618034  # the spread seeds' Kronecker sequence step
_CCD_TRICK_SWEEPS = 5  # the CCD trick's sweep budget, in MaxCCDIterations
_CCD_STALL_GAIN = 1e-3  # CCD stops when a sweep gains less than this share of the error (Λ_Precision)
_MISSED_AIM_SHARE = 0.5  # the aim counts as missed above this share of Threshold_ε: spread seeds too
_DESCENT_STEPS_PER_JOINT = 4  # the descent's step budget
_DESCENT_TOLERANCE_FACTOR = 2.0  # the descent stops at this many times CCDPrecision's aim angle
_BRANCH_POSTURE = 0.02  # a direction answer changing the posture more than this: the other branches too
_ALL_BRANCHES_UP_TO = 4  # swing joints up to which every subset is mirrored (beyond: one at a time, all)


class Search(Limits):
    """Warp, settle and the CCD trick (one pass: the answer's candidates go to `consider`)."""

    __slots__ = ()

    def _search(
        self, posture: list[float], goal: Goal, consider: Callable[[list[float]], bool], *, trick: bool = True
    ) -> None:
        """Warp, clamp, settle, then (with `trick`) the CCD trick; stops at the first candidate `consider`
        accepts."""
        solution = self._clamped(self._warp(posture, goal))
        if consider(solution):
            return
        solution = self._bwcd_solution(solution, goal)
        if consider(solution) or not (trick and self.parameters.ccd_trick):
            return
        p = self.parameters
        missed = p.orientation_weight * self._errors(solution, goal)[0] > _MISSED_AIM_SHARE * p.threshold
        # CCD zig-zags slowly on some chains: the trick gets a larger sweep budget
        sweeps = p.max_ccd_iterations * _CCD_TRICK_SWEEPS
        for seed in self._seeds(solution) if missed else (solution, self._zero):
            if consider(self._ccd(seed, goal, sweeps)):
                return

    def _branches(self, posture: list[float], goal: Goal, consider: Callable[[list[float]], bool]) -> None:
        """The search again from the posture's other branches (a direction target's search is local).

        A swing joint's bend cosine is γ + ρ cos(θ − φ): bending it the other way (2φ − θ) keeps
        the posture error, but aims elsewhere; the search settles on the branch its start is on.
        """
        for start in self._branch_starts(posture):
            self._search(start, goal, consider, trick=False)  # for the shape: the aim had its trick

    def _branch_starts(self, posture: list[float], *, up_to_mirror: bool = False) -> Iterator[list[float]]:
        """The posture with subsets of its swing joints bent the other way (every subset, for a few).

        `up_to_mirror`: only the subsets leaving the first swing joint as it is (the slide lands each
        start's mirror image too, which is the complement).
        """
        bending = [k for k, *_ in self._bend_terms]
        if len(bending) <= _ALL_BRANCHES_UP_TO:
            subsets = [
                s
                for s in itertools.product((False, True), repeat=len(bending))
                if any(s) and not (up_to_mirror and s[0])
            ]
        else:
            subsets = [tuple(i == j for i in range(len(bending))) for j in range(len(bending))]
            subsets.append((True,) * len(bending))
        for subset in subsets:
            start = list(posture)
            for k, flip in zip(bending, subset, strict=True):
                if flip:
                    start[k] = 2.0 * self._bend_phase[k] - start[k]
            yield start

    def _warp(self, posture: list[float], goal: Goal) -> list[float]:
        """BWCD_Posture (shape-aware): aim the posture along the target, limits ignored; fold twisters."""
        warped = posture
        if self.parameters.shape_aware:
            warped = self._descend(posture, goal, limits=False)
        warped = self._bwcd(warped, goal, limits=False)
        for k in range(self._n):
            if self._twister[k]:
                self._set_twist(warped, k, warped[k], goal, strict=False)
        return warped

    def _clamped(self, warped: list[float]) -> list[float]:
        """The warped posture inside the limits (twisters were folded by the warp; SafeAngle for all)."""
        return [self._clamp(k, a) for k, a in enumerate(warped)]

    def _descend(self, angles: list[float], goal: Goal, *, limits: bool) -> list[float]:
        """Shape-aware coordinate descent of the aim (the warp, and BWCD_Solution's first stage).

        Each step tries every joint's CCD step (`_move`: the turn about its world axis that brings the
        effector closest to the target: its direction, or for a quaternion target inside the limits
        once the direction is close, its whole frame) and takes the one that buys the most aim per
        unit of posture error (`_pick`). Stops within twice CCDPrecision's aim angle, when no step
        helps, or after a few steps per joint.
        """
        angles = list(angles)
        tolerance_rad = _DESCENT_TOLERANCE_FACTOR * math.sqrt(self.parameters.ccd_precision)
        frames_wanted = self._wanted_frames(goal) if limits else []
        deviation = [self._deviation(k, a, goal) for k, a in enumerate(angles)]
        for _ in range(_DESCENT_STEPS_PER_JOINT * self._n):
            frames = self._frames(angles)
            error = AimError.of(rot.qrotate(frames[-1], self._tip), goal.direction, frames[-1], frames_wanted)
            if error.rad <= tolerance_rad:
                break
            moves = [
                self._move(k, angles, axis, error, goal, deviation, limits=limits)
                for k, axis in enumerate(self._world_axes(frames))
            ]
            move = self._pick([m for m in moves if m is not None])
            if move is None:
                break
            if move.flip:
                flipped = self._flipped(angles, move.k, strict=True)
                assert flipped is not None
                angles[move.k + 1 :] = flipped
            angles[move.k] = move.angle
            deviation[move.k] = self._deviation(move.k, move.angle, goal)
        return angles

    def _move(
        self,
        k: int,
        angles: list[float],
        axis: Vec3,
        error: AimError,
        goal: Goal,
        deviation: list[float],
        *,
        limits: bool,
    ) -> Move | None:
        """Joint k's CCD step about its world `axis`, with the limits (SafeAngle/SafeTwist) if `limits`."""
        parts = error.step_about(axis)
        if parts is None:
            return None
        alpha = parts[0]
        current = angles[k]
        wanted = current + alpha
        flip = False
        if not self._twister[k]:
            new = self._clamp(k, wanted) if limits else wanted
        elif not limits:
            new = rot.wrap_angle(wanted)
        elif self._in_limits(k, wanted):
            new = self._clamp(k, wanted)
        elif (
            error.frame is None
            and self._can_flip(k, goal)
            and self._in_limits(k, wanted + math.pi)
            and self._flipped(angles, k, strict=True) is not None
        ):
            new, flip = self._clamp(k, wanted + math.pi), True  # the same turn, its π-equivalent
        else:
            new = self._clamp(k, wanted)
        turn = alpha if flip or (self._twister[k] and not limits) else new - current
        if abs(turn) < _TINY_STEP:
            return None
        gain = error.gain(parts, turn)
        if gain <= _TINY_STEP:
            return None
        cost = 0.0
        if self._weights[k]:
            cost = 0.5 * self._weights[k] * (self._deviation(k, new, goal) - deviation[k])
        return Move(k, new, flip, gain, cost)

    @staticmethod
    def _pick(moves: list[Move]) -> Move | None:
        """The step to take: the free one (no posture cost) gaining most, else the best gain per cost."""
        free = [m for m in moves if m.cost <= _TINY_STEP]
        if free:
            return max(free, key=lambda m: m.gain)
        return max(moves, key=lambda m: m.gain / m.cost, default=None)

    def _bwcd(self, angles: list[float], goal: Goal, *, limits: bool) -> list[float]:
        """BWCD (Alg. 19/21): CCD sweeps from the root to the tip until CCDTest or MaxCCDIterations.

        Each joint turns about its world axis by the angle between the effector's direction and the
        target's projected onto the plane ⟂ that axis; with `limits`, SafeAngle/SafeTwist on each write.
        """
        p = self.parameters
        aim = goal.direction
        angles = list(angles)
        for _ in range(p.max_ccd_iterations):
            frames = self._frames(angles)
            effector = rot.qrotate(frames[-1], self._tip)
            if 0.5 * (1.0 - rot.dot(effector, aim)) <= p.ccd_precision:
                break
            axes = self._world_axes(frames)
            applied = rot.IDENTITY  # world rotation applied to everything past the current joint
            k = 0
            while k < self._n:
                world_axis = rot.qrotate(applied, axes[k])
                alpha = rot.angle_about(effector, aim, world_axis)
                if alpha is not None and abs(alpha) > _TINY_STEP:
                    current = angles[k]
                    if not limits:
                        angles[k] = current + alpha
                    elif self._twister[k]:
                        if self._set_twist(angles, k, current + alpha, goal):
                            # descendants flipped: rebuild the bookkeeping from here
                            frames = self._frames(angles)
                            axes = self._world_axes(frames)
                            effector = rot.qrotate(frames[-1], self._tip)
                            applied = rot.IDENTITY
                            k += 1
                            continue
                    else:
                        angles[k] = self._clamp(k, current + alpha)
                    step = rot.qaxis_angle(world_axis, angles[k] - current)
                    applied = rot.qmul(step, applied)
                    effector = rot.qrotate(step, effector)
                k += 1
            if 0.5 * (1.0 - rot.dot(effector, aim)) <= p.ccd_precision:
                break
        return angles

    def _bwcd_solution(self, angles: list[float], goal: Goal) -> list[float]:
        """BWCD_Solution: shape-aware descent inside the limits, BWCD sweeps to precision, effector twist."""
        if self.parameters.shape_aware:
            angles = self._descend(angles, goal, limits=True)
        angles = self._bwcd(angles, goal, limits=True)
        return self._match_roll(angles, goal)

    def _ccd(self, angles: list[float], goal: Goal, sweeps: int) -> list[float]:
        """CCD (Alg. 22), tip → root, with limits; stops on CCDTest, a stall, or after `sweeps` sweeps.

        For a direction target each joint turns the effector's direction towards it; for a quaternion
        target, towards the whole frame (the twist of τ·Ω_EE⁻¹ about the joint's world axis, which is
        what CCD(Θ, τ) asks), either way up with Ξ_SymmetricEndpoint. A sweep that gains less than
        `_CCD_STALL_GAIN` of the error counts as a stall (Λ_Precision, made relative so slow zig-zags
        stop too).
        """
        p = self.parameters
        angles = list(angles)
        target = goal.direction
        wanted = self._wanted_frames(goal)
        last = math.inf
        for _ in range(sweeps):
            frames = self._frames(angles)
            effector = frames[-1]
            if wanted:
                error = min(1.0 - abs(rot.qdot(q, effector)) for q in wanted)
            else:
                error = 0.5 * (1.0 - rot.dot(rot.qrotate(effector, self._tip), target))
            if error <= p.ccd_precision or error > last * (1.0 - _CCD_STALL_GAIN):
                break
            last = error
            for k in range(self._n - 1, -1, -1):
                world_axis = self._world_axis(frames, k)
                if wanted:
                    inverse = rot.qconj(effector)
                    delta = max((rot.qmul(q, inverse) for q in wanted), key=lambda d: abs(d[0]))
                    projection = (
                        delta[1] * world_axis[0] + delta[2] * world_axis[1] + delta[3] * world_axis[2]
                    )
                    alpha: float | None = 2.0 * math.atan2(projection, delta[0])
                else:
                    alpha = rot.angle_about(rot.qrotate(effector, self._tip), target, world_axis)
                if alpha is None or abs(alpha) < _TINY_STEP:
                    continue
                current = angles[k]
                if self._twister[k] and not wanted:
                    if self._set_twist(angles, k, current + alpha, goal):
                        frames = self._frames(angles)
                        effector = frames[-1]
                        continue
                else:
                    angles[k] = self._clamp(k, current + alpha)
                effector = rot.qmul(rot.qaxis_angle(world_axis, angles[k] - current), effector)
        return self._match_roll(angles, goal)

    def _seeds(self, solution: list[float]) -> list[list[float]]:
        """Starting points of the CCD trick: the solution, the zero pose, then a few spread poses.

        [PROJECT CHOICE] the paper stops after the zero pose; a target of another branch (e.g. a roll
        the effector twister cannot reach from here) needs a start on that branch, so a dozen more
        deterministic starts follow (a Kronecker sequence over the joints' ranges).
        """
        seeds = [solution, self._zero]
        for m in range(1, _EXTRA_SEEDS + 1):
            seeds.append(
                [
                    lo + (hi - lo) * math.fmod(m * (0.5 + _GOLDEN * (k + 1)), 1.0)
                    for k, (lo, hi) in enumerate(zip(self._lo, self._hi, strict=True))
                ]
            )
        return seeds

    def _match_roll(self, angles: list[float], goal: Goal) -> list[float]:
        """The effector twist of BWCD_Solution/CCD: roll a twister effector onto a quaternion target."""
        k = self._n - 1
        if goal.quat is None or not self._twister[k]:
            return angles
        frames = self._frames(angles)
        parent = frames[k - 1] if k > 0 else rot.IDENTITY
        effector = frames[k]
        best_angle, best_error = angles[k], math.inf
        for wanted in self._wanted_frames(goal):
            twist = rot.twist_angle(rot.qmul(rot.qconj(effector), wanted), self._axes[k])
            angle = self._clamp(k, angles[k] + twist)
            error = rot.quat_distance(wanted, rot.qmul(parent, rot.qaxis_angle(self._axes[k], angle)))
            if error < best_error:
                best_angle, best_error = angle, error
        out = list(angles)
        out[k] = best_angle
        return out
