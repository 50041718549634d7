"""The slide and the polish: a full orientation met along its self-motion, the posture kept.

[PROJECT CHOICE, not in the paper; quaternion targets, with `polish`.] A full orientation leaves a
chain of more than three joints a self-motion (the poses meeting it), often in several branches the
limits keep apart, and the search settles on whichever its path reaches first. The slide starts
from the posture and from its mirror image (every swing joint bent the other way by as much: the
same bends, so the same posture error, often on the other branch). Each is landed on the
orientation by Newton steps that move the joints whose bends cost the least (`_land_step`); the
landed start keeping more of the posture, after an exact exchange of bend between parallel
neighbours (`_exchange`), is polished: Gauss–Newton steps that keep the orientation (linearised,
so they also correct it) and reweight each bend term by 1/|its residual| (iteratively reweighted
least squares, so the L1 sum of Eq. 21 is what decreases).
"""

from __future__ import annotations

import itertools
import math

from avantsatie.robot import rotations as rot
from avantsatie.robot.erik.limits import Limits
from avantsatie.robot.erik.linalg import active_set_step
from avantsatie.robot.erik.model import Goal, Pose
from avantsatie.robot.rotations import Vec3

_TINY_STEP = 1e-12
_LAND_STEPS = 8  # Newton steps of a landing on the orientation
_PICK_ORIENTATION = 0.03  # the slide compares its starts once this near the orientation (Z; ≈ 5°)
_LAND_HALVINGS = 1  # step halvings before a landing step gives up
_LAND_MAX_TURN_RAD = 1.0  # a landing step turns no joint further than this
_POLISH_STEPS = 8  # Gauss–Newton steps of the polish
_POLISH_HALVINGS = 3  # step halvings before a polish step gives up
_POLISH_MAX_TURN_RAD = 0.5  # a polish step turns no joint further than this (linearisation)
_POLISH_GAIN = 1e-4  # the polish stops when a step gains less posture error than this
_IRLS_FLOOR = 1e-4  # IRLS: residuals below this count as this (bend cosine units)
_IRLS_DAMPING = 1e-4  # IRLS: Levenberg damping of every joint, so twisters (no posture term) stay bounded


class Slide(Limits):
    """The slide (land the posture and its mirror) and the polish, for quaternion targets."""

    __slots__ = ()

    def _slide(self, references: list[list[float]], goal: Goal) -> tuple[list[float], float, float] | None:
        """For a quaternion target: land each reference and its mirror image, polish the best.

        The starts take landing steps (`_land_step`) side by side until near the orientation
        (Z ≤ `_PICK_ORIENTATION`). Once one is, a start still on its way goes on only while it keeps
        more of the posture than the best landed one (landing rarely gives posture back). The landed
        start keeping the most (after its parallel pairs' `_exchange`) is landed exactly and
        polished (`_polish`), the next only if that fails. Returns the angles with their orientation
        and posture errors; None if none lands.
        """
        starts: list[list[float]] = []
        for reference in references:
            clamped = [self._clamp(k, a) for k, a in enumerate(reference)]
            starts.extend(s for s in (clamped, self._mirrored(clamped)) if s not in starts)
        runners = [(start, self._frame_pose(start, goal)) for start in starts]
        landed: list[tuple[float, list[float], Pose]] = []
        for _ in range(_LAND_STEPS + 1):
            going = []
            for angles, pose in runners:
                if pose[2] <= _PICK_ORIENTATION:
                    exchanged = self._exchange(angles, goal)  # the pose stays as it was
                    landed.append((self._posture_error(exchanged, goal), exchanged, pose))
                else:
                    going.append((angles, pose))
            if landed:
                bound = min(item[0] for item in landed)
                going = [(a, pose) for a, pose in going if self._posture_error(a, goal) < bound]
            if not going:
                break
            runners = [moved for moved in (self._land_step(a, pose, goal) for a, pose in going) if moved]
        landed.sort(key=lambda item: item[0])
        for _, angles, pose in landed:
            landing = self._land(angles, pose, goal, self._polish_orientation)
            if landing is not None:
                angles, pose = landing
                return self._polish(angles, goal, pose[2], self._posture_error(angles, goal), pose)
        return None

    def _mirrored(self, angles: list[float]) -> list[float]:
        """Every swing joint bent the other way by as much: the same bends, so the same posture error.

        Joint k's bend cosine is γ + ρ cos(θ − φ_k), the same at θ and 2φ_k − θ (−θ for a pitch joint
        whose pointing is ⟂ its axis); SafeAngle keeps the mirror inside the limits.
        """
        out = list(angles)
        for k, *_ in self._bend_terms:
            out[k] = self._clamp(k, 2.0 * self._bend_phase[k] - angles[k])
        return out

    def _land(
        self, angles: list[float], pose: Pose, goal: Goal, tolerance: float
    ) -> tuple[list[float], Pose] | None:
        """Landing steps (`_land_step`) until Z is within `tolerance`: the angles and their `Pose`.

        None if a step fails or `_LAND_STEPS` do not get there.
        """
        current: tuple[list[float], Pose] | None = (angles, pose)
        for _ in range(_LAND_STEPS):
            if current is None or current[1][2] <= tolerance:
                break
            current = self._land_step(*current, goal)
        return current if current is not None and current[1][2] <= tolerance else None

    def _land_step(self, angles: list[float], pose: Pose, goal: Goal) -> tuple[list[float], Pose] | None:
        """One Newton step onto the orientation that moves the joints whose bends cost the least first.

        It is the polish's constrained step (`_slide_step`) from wherever the chain is: the posture's
        bend terms held by their IRLS weights (huge where a bend still matches the posture's), the
        linearised orientation met exactly, twisters and straight joints (cos bend flat) moving first.
        Halved until the orientation error drops; None if it does not (the limits leave this branch
        no way to the orientation).
        """
        axes, turn, orientation = pose
        step = self._slide_step(
            angles,
            axes,
            turn,
            goal,
            keep_posture=True,
            max_turn_rad=_LAND_MAX_TURN_RAD,
        )
        if step is None:
            return None
        for _ in range(_LAND_HALVINGS + 1):
            trial = self._moved(angles, step)
            trial_pose = self._frame_pose(trial, goal)
            if trial_pose[2] < orientation:
                return trial, trial_pose
            step = [0.5 * s for s in step]
        return None

    def _polish(
        self, angles: list[float], goal: Goal, orientation: float, posture: float, pose: Pose | None = None
    ) -> tuple[list[float], float, float]:
        """Slide along the self-motion to a lower posture error, the orientation kept.

        Each step is a Gauss–Newton step of the IRLS-weighted bend terms under the linearised
        orientation (`_slide_step`); then, if the orientation drifted, one orientation-only correction
        (the retraction). A step is halved until the posture error drops without the orientation
        getting worse than at the start (or than CCDPrecision's aim), else the polish ends. Returns
        the angles, their orientation error and posture error.
        """
        if not angles or posture <= _POLISH_GAIN:
            return angles, orientation, posture
        allowed = max(orientation, self._polish_orientation)
        current = list(angles)
        axes, turn, _ = self._frame_pose(current, goal) if pose is None else pose
        for _ in range(_POLISH_STEPS):
            step = self._slide_step(current, axes, turn, goal, keep_posture=True)
            if step is None or self._predicted_gain(current, step, goal) < _POLISH_GAIN:
                break  # the linear model already says the step is not worth trying
            for _ in range(_POLISH_HALVINGS):
                trial = self._moved(current, step)
                trial_axes, trial_turn, trial_orientation = self._frame_pose(trial, goal)
                if trial_orientation > allowed:  # the linearisation drifted: retract onto the orientation
                    correction = self._slide_step(trial, trial_axes, trial_turn, goal, keep_posture=False)
                    if correction is not None:
                        trial = self._moved(trial, correction)
                        trial_axes, trial_turn, trial_orientation = self._frame_pose(trial, goal)
                trial_posture = self._posture_error(trial, goal)
                if trial_orientation <= allowed and trial_posture < posture - _POLISH_GAIN:
                    break
                step = [0.5 * s for s in step]
            else:
                break
            current, posture, axes, turn = trial, trial_posture, trial_axes, trial_turn
            orientation = trial_orientation
        return current, orientation, posture

    def _exchange(self, angles: list[float], goal: Goal) -> list[float]:
        """Every parallel pair's exchange at its best: joint k by +t, k+1 by −t, the orientation kept.

        The pair's share of the posture error along the exchange is a sum of two |γ + ρ cos(·) − b|
        terms; its minimum over the limits lies at a limit, a kink (a bend matching the posture's) or
        a stationary point between kinks, all in closed form: a global search that the polish's local
        steps cannot make (between the two bends the error often rises first).
        """
        out = angles
        for k in self._parallel_pairs:
            turn = self._best_exchange(out, k, goal)
            if turn:
                out = list(out)
                out[k] += turn
                out[k + 1] -= turn
        return out

    def _best_exchange(self, angles: list[float], k: int, goal: Goal) -> float:
        """The turn t of pair (k, k+1) with the least posture error; 0 if none beats staying."""
        m = k + 1
        t_lo = max(self._inner_lo[k] - angles[k], angles[m] - self._inner_hi[m])
        t_hi = min(self._inner_hi[k] - angles[k], angles[m] - self._inner_lo[m])
        terms = []  # (c, γ − b, ρ, phase, σ): c·|γ − b + ρ cos(phase + σt)|
        for j, sign in ((k, 1.0), (m, -1.0)):
            weight = self._weights[j]
            if weight:
                _, alpha, beta = self._bend[j]
                rho = math.hypot(alpha, beta)
                phase = angles[j] - self._bend_phase[j]
                terms.append((0.5 * weight, self._bend[j][0] - goal.posture_bends[j], rho, phase, sign))
        if not terms or not t_lo < t_hi:
            return 0.0

        def cost(t: float) -> float:
            return sum(c * abs(g + r * math.cos(ph + sg * t)) for c, g, r, ph, sg in terms)

        candidates = [t_lo, t_hi]
        for _, g, r, phase, sign in terms:  # kinks: the bend matches the posture's
            if r > _TINY_STEP and abs(g) <= r:
                root = math.acos(-g / r)
                for x in (root, -root):
                    candidates.append(sign * (x - phase))
        for signs in itertools.product((1.0, -1.0), repeat=len(terms)):  # stationary points between kinks
            a = sum(s * c * r * sg * math.sin(ph) for s, (c, _, r, ph, sg) in zip(signs, terms, strict=True))
            b = sum(s * c * r * math.cos(ph) for s, (c, _, r, ph, _) in zip(signs, terms, strict=True))
            if a or b:
                candidates.append(math.atan2(-a, b))
        best_t, best_cost = 0.0, cost(0.0) - _POLISH_GAIN
        for t in candidates:
            for shifted in (t - rot.TAU, t - math.pi, t, t + math.pi, t + rot.TAU):
                if t_lo <= shifted <= t_hi:
                    value = cost(shifted)
                    if value < best_cost:
                        best_t, best_cost = shifted, value
        return best_t

    def _predicted_gain(self, angles: list[float], step: list[float], goal: Goal) -> float:
        """The posture error a polish step removes, to first order in each bend."""
        gain = 0.0
        for k, (angle, turn) in enumerate(zip(angles, step, strict=True)):
            weight = self._weights[k]
            if weight:
                gamma, alpha, beta = self._bend[k]
                cosine, sine = math.cos(angle), math.sin(angle)
                miss = gamma + alpha * cosine + beta * sine - goal.posture_bends[k]
                slope = beta * cosine - alpha * sine
                gain += 0.5 * weight * (abs(miss) - abs(miss + slope * turn))
        return gain

    def _moved(self, angles: list[float], step: list[float]) -> list[float]:
        """`angles` turned by `step`, inside the limits (less the edge margins; the slide never wraps)."""
        return [
            min(max(a + s, lo), hi)
            for a, s, lo, hi in zip(angles, step, self._inner_lo, self._inner_hi, strict=True)
        ]

    def _slide_step(
        self,
        angles: list[float],
        axes: list[Vec3],
        turn: Vec3,
        goal: Goal,
        *,
        keep_posture: bool,
        max_turn_rad: float = _POLISH_MAX_TURN_RAD,
    ) -> list[float] | None:
        """One constrained Gauss–Newton step: the bend terms towards the posture's, the orientation met.

        Minimises Σ_k W_k (slope_k·Δ_k + residual_k)² + damping·|Δ|² subject to the linearised
        orientation reaching the target (J Δ = turn), with W_k = ½ w_k / |residual_k| (IRLS: the L1
        sum is what decreases), the limits kept by an active set (`active_set_step`). With
        `keep_posture` False, the minimum-norm correction of the orientation alone
        (the retraction). None if the orientation cannot be met at all.
        """
        diagonal, pull = (
            self._irls_terms(angles, goal) if keep_posture else ([_IRLS_DAMPING] * self._n, [0.0] * self._n)
        )
        room = (
            [lo - a for lo, a in zip(self._inner_lo, angles, strict=True)],
            [hi - a for hi, a in zip(self._inner_hi, angles, strict=True)],
        )
        step = active_set_step(diagonal, pull, axes, turn, room)
        if step is None:
            return None
        largest = max(map(abs, step))
        if largest > max_turn_rad:
            factor = max_turn_rad / largest
            step = [s * factor for s in step]
        return step

    def _irls_terms(self, angles: list[float], goal: Goal) -> tuple[list[float], list[float]]:
        """The step's quadratic: per joint the IRLS weight of its bend term times slope² (plus the
        damping, so twisters stay bounded), and its pull towards the posture's bend."""
        n = self._n
        diagonal, pull = [_IRLS_DAMPING] * n, [0.0] * n
        wanted_bends = goal.posture_bends
        for k, half_weight, gamma, alpha, beta in self._bend_terms:
            angle = angles[k]
            cosine, sine = math.cos(angle), math.sin(angle)
            miss = gamma + alpha * cosine + beta * sine - wanted_bends[k]
            slope = beta * cosine - alpha * sine
            irls = half_weight / (
                miss if miss > _IRLS_FLOOR else -miss if -miss > _IRLS_FLOOR else _IRLS_FLOOR
            )
            diagonal[k] += irls * slope * slope
            pull[k] = -irls * slope * miss
        return diagonal, pull
