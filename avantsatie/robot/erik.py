"""ERIK-style expressive IK: aim an expressive posture, keep its shape, stay inside the joint limits.

Given an expressive posture (joint angles) and where to look, the solver returns joint angles that
look there, keep the posture's shape as well as they can, and stay inside the joint limits, on any
serial chain of 1-DoF revolute joints (`Chain`). Plain Python floats throughout: on a handful of
joints NumPy's per-call overhead costs more than the arithmetic.

What it is. This is *not* the paper's Alg. 3 (Ribeiro & Paiva, arXiv:1909.13875; research/erik.md
§1): it is an ERIK-style shape-aware descent that keeps ERIK's error function (Eq. 19–22), its joint
limit model (SafeAngle, SafeTwist's π-equivalent twist), BWCD, the extensions Ξ and the
non-convergence tricks. An earlier version also ran the forward and backward phases (Alg. 8,
15–18, with the LALUT joint model), not as the paper does (each iteration re-warped instead of
carrying the solution). Measured against a plain clamp of the warped posture in their place, they
did not change the posture (skeleton C 0.0819 against 0.0823, the game set 0.0106 in both); they
halved the mean orientation error (0.0006 against 0.0012, both a tenth of the paper's 0.0058) and
were faster (their result met the target more often without the descent). Not the paper's work,
the shape, so they went (docs/robot.md, "ERIK").

Targets. A unit quaternion (w, x, y, z) asks the effector's frame to take that orientation; a
3-vector asks only that the effector's *direction* (its last segment, the face's forward) point
along it, the roll about it left free (the head keeps the posture's expressive twist).

Pipeline, per solve:

1. *Setup.* Ξ_AvoidEdges nudges posture joints sitting on a limit inwards by Disturbance_θ, and keeps
   every written angle that far inside the limits (a chain resting on a limit such as ±π/2 is often
   singular: Y-X-X-Z-Y with its Z joint at 90° cannot change its elevation at all).
2. *Slide* [PROJECT CHOICE, not in the paper; quaternion targets, with `polish`]. A full orientation
   leaves a chain of more than three joints a self-motion (the poses meeting it), often in several
   branches the limits keep apart, and the search below settles on whichever its path reaches
   first: on Adelino's full orientations 1.6× the least possible posture error, 1.3× after its
   polish. The slide starts from the posture and from its mirror image (every swing joint bent the
   other way by as much: the same bends, so the same posture error, often on the other branch:
   leaning back instead of forward). Each is landed on the orientation by Newton steps that meet
   the linearised orientation while moving the joints whose bends cost the least (twisters,
   straight joints; `_land_step`); the landed start keeping more of the posture, after an exact
   exchange of bend between parallel neighbours (`_exchange`), is polished (step 6). If that meets
   Threshold_ε it is the answer; otherwise the search (3–5) runs too and the best is kept.
3. *Warp* (BWCD_Posture, §1.4). The posture is turned, ignoring the limits, until the effector points
   along the target direction. [PROJECT CHOICE] BWCD's root→tip order is the paper's way of putting
   the warp where it costs the least shape; here that cost is explicit: each coordinate step moves
   the joint that buys the most aim per unit of posture error (Eq. 21–22's own per-joint term), so
   twisters, which cost nothing, go first (`_descend`). Twisters are then folded into their limits
   with SafeTwist's π-equivalent (θ+π with the perpendicular descendants negated, which keeps every
   segment's direction) where the chain allows it.
4. *Settle* (BWCD_Solution). The warp clamped into the limits (SolutionOK), then the same
   shape-aware descent inside the limits (SafeAngle on every write; for a quaternion target, once
   the direction is close, on the whole frame), root→tip BWCD sweeps to CCDPrecision, and the
   effector twist for the roll (either way up with Ξ_SymmetricEndpoint). SolutionOK.
5. *Non-convergence* (§1.3 e). [PROJECT CHOICE] Each new iteration re-warps the posture with the
   swing joints the last solution left on a limit held there (an active set: the next warp bends
   the others); when nothing new is pinned, or the errors stall (last 3 within 1e-4) or cycle, the
   offset trick turns the warp's aim once (the paper's deterministic formula), then the CCD trick
   runs CCD (Alg. 22, on the whole frame for a quaternion target) from the solution and the zero
   pose, and, when the aim itself was missed, from a dozen deterministic spread poses; then the
   best solution seen is kept (SelectBestSolution).
6. *Polish* [PROJECT CHOICE, not in the paper; quaternion targets, with `polish`]. The landed slide
   and, when the search ran, its best solution slide along the self-motion to a lower posture
   error (on direction targets, whose free roll leaves the descent more room, it gained 0.004 on
   skeleton C for twice the time, so it does not run there): Gauss–Newton steps that keep the
   orientation (linearised, so they also correct it) and reweight each bend term by 1/|its
   residual| (iteratively reweighted least squares, so the L1 sum of Eq. 21 is what decreases),
   or exact line searches of the linearised L1 error along the self-motion where IRLS is stuck; a
   step is kept only if the posture error drops and the orientation does not get worse than it
   was, or than CCDPrecision's aim.

Errors (§1.7): orientation Z = min(|τ−ω|, |τ+ω|)/√2 = √(1 − cos(gap/2)); for a direction target
the gap is the angle between the directions (Z minimised over the free roll); with
Ξ_SymmetricEndpoint the effector turned by π about its own axis counts as well. Posture: per swing
joint i, a^i·|d_Ψ − d_Θ| with d = (1 − cos bend)/2 and the bend the angle between the joint's unit
pointing axis and its parent's (the base's up for the root), normalised by Σ a^i ([PROJECT CHOICE]:
unit directions, so a zero-length link still has a bend). `paper_posture_error` is the literal
Alg. 6 instead: bends from position differences, a zero-length link contributing no term.
[PROJECT READING] The reference is the caller's posture Π_Ψ, not the warped aux.Ψ.
"""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from avantsatie.robot import rotations as rot
from avantsatie.robot.chain import Chain, FloatArray, angles_array
from avantsatie.robot.rotations import Quat, Vec3

if TYPE_CHECKING:
    from avantsatie.config import ErikConfig

logger = logging.getLogger(__name__)

_PARALLEL = 1e-6
_STALL_SPAN = 1e-4  # research/erik.md §6: stalled if the last 3 errors differ by less than this
_TINY_STEP = 1e-12
_QUAT_NORM_TOLERANCE = 1e-3
_EXTRA_SEEDS = 12  # CCD-trick starts beyond the solution and the zero pose, when the aim was missed
_GOLDEN = 0.618034  # the spread seeds' Kronecker sequence step
_CCD_TRICK_SWEEPS = 5  # the CCD trick's sweep budget, in MaxCCDIterations
_CCD_STALL_GAIN = 1e-3  # CCD stops when a sweep gains less than this share of the error (Λ_Precision)
_MISSED_AIM_SHARE = 0.5  # the aim counts as missed above this share of Threshold_ε: spread seeds too
_MAX_MARGIN_SHARE = 0.25  # edge avoidance never takes more than this share of a joint's range
_DESCENT_STEPS_PER_JOINT = 4  # the descent's step budget
_FRAME_DESCENT_BELOW_RAD = 0.1  # a quaternion target's descent turns to the whole frame this close
_DESCENT_TOLERANCE_FACTOR = 2.0  # the descent stops at this many times CCDPrecision's aim angle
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
_SINGULAR = 1e-12
_NULL_TOLERANCE = 1e-9  # the polish's self-motion: a direction shorter than this is none
_KINK_TOLERANCE = 1e-9  # the polish's line search: a bend term or a bound this close is sat on


def _positive(name: str, value: object) -> None:
    if isinstance(value, bool) or not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} is {value!r} (expected a finite positive number)")


def _non_negative(name: str, value: object) -> None:
    if isinstance(value, bool) or not (
        isinstance(value, int | float) and math.isfinite(value) and value >= 0
    ):
        raise ValueError(f"{name} is {value!r} (expected a finite number ≥ 0)")


@dataclass(frozen=True, slots=True)
class ErikParameters:
    """The solver's hyperparameters Λ and extensions Ξ (research/erik.md §1.7, §6); read-only.

    threshold: Threshold_ε; a solution whose combined error is at most this ends the search.
    orientation_weight, posture_weight: w_O and w_P of the combined error (Eq. 19).
    max_iterations: MaxERIKIterations. max_ccd_iterations: MaxCCDIterations (BWCD and CCD sweeps).
    ccd_precision: BWCD/CCD stop when (1 − cos φ)/2 of the aim error φ is at most this. [PROJECT
        CHOICE] 1e-7 (0.036°), not research/erik.md §6's 1e-4 (1.15°): docs/robot.md, "ERIK".
    disturbance_rad: Disturbance_θ, for edge avoidance and the offset trick.
    error_aggravation: a of the posture error (weight a^i for joint i; 1 = uniform).
    symmetric_endpoint, avoid_edges, offset_trick, ccd_trick: the extensions Ξ (§1.10).
    polish: for a quaternion target, the slide (step 2) and the polish (step 6); off, the search alone.
    """

    threshold: float = 0.04
    orientation_weight: float = 1.0
    posture_weight: float = 0.2
    max_iterations: int = 16
    max_ccd_iterations: int = 10
    ccd_precision: float = 1e-7
    disturbance_rad: float = math.radians(1.15)
    error_aggravation: float = 1.5
    symmetric_endpoint: bool = False
    avoid_edges: bool = True
    offset_trick: bool = True
    ccd_trick: bool = True
    polish: bool = True

    def __post_init__(self) -> None:
        for name in ("threshold", "ccd_precision", "error_aggravation"):
            _positive(name, getattr(self, name))
        for name in ("orientation_weight", "posture_weight", "disturbance_rad"):
            _non_negative(name, getattr(self, name))
        for name in ("max_iterations", "max_ccd_iterations"):
            count = getattr(self, name)
            if isinstance(count, bool) or not (isinstance(count, int) and count >= 1):
                raise ValueError(f"{name} is {count!r} (expected a whole number ≥ 1)")
        for name in ("threshold", "orientation_weight", "posture_weight", "ccd_precision"):
            object.__setattr__(self, name, float(getattr(self, name)))
        for name in ("disturbance_rad", "error_aggravation"):
            object.__setattr__(self, name, float(getattr(self, name)))
        for name in ("symmetric_endpoint", "avoid_edges", "offset_trick", "ccd_trick", "polish"):
            object.__setattr__(self, name, bool(getattr(self, name)))


_PARAMETER_NAMES = frozenset(f.name for f in fields(ErikParameters))


@dataclass(frozen=True, slots=True)
class Solution:
    """One solution: joint angles inside the limits and the error terms of research/erik.md §1.7.

    `error` = w_O·orientation_error + w_P·posture_error; `converged` is `error <= threshold`;
    `iterations` counts solver iterations (warp + settle passes; 1 when the slide's answer was good
    enough).
    """

    angles_rad: FloatArray
    orientation_error: float
    posture_error: float
    error: float
    iterations: int
    converged: bool


@dataclass(frozen=True, slots=True)
class _Goal:
    """What one solve aims at: the target, its direction, and the posture whose shape to keep."""

    quat: Quat | None  # None: a direction target (roll free)
    direction: Vec3
    posture_bends: list[float]  # cos of each joint's bend in the caller's posture
    flip_free: bool  # a π-flip of a twister leaves the error unchanged (roll free or symmetric head)


class _Move(NamedTuple):
    """One candidate step of the descent: joint k to `angle` (with its descendants flipped if `flip`).

    A NamedTuple, not a frozen dataclass: the descent makes one per joint and step, and a frozen
    dataclass's `__init__` (one `object.__setattr__` per field) costs several times a tuple's.
    """

    k: int
    angle: float
    flip: bool
    gain: float  # aim error removed, rad
    cost: float  # posture error added (≤ 0: the step is free)


class _Best:
    """SelectBestSolution: the lowest combined error seen so far."""

    __slots__ = ("angles", "errors")

    def __init__(self) -> None:
        self.errors: tuple[float, float, float] = (math.inf, math.inf, math.inf)
        self.angles: list[float] = []

    def offer(self, angles: list[float], errors: tuple[float, float, float]) -> None:
        if errors[2] < self.errors[2]:
            self.errors, self.angles = errors, angles


class _AimError(NamedTuple):
    """How far the effector is from its aim, and any joint's CCD step towards it (the descent's view).

    Direction mode: the angle between the effector's direction and the aim. Frame mode (`frame`, for
    a quaternion target close in direction): the rotation τ·Ω_EE⁻¹ still to make, in world axes.
    A NamedTuple like `_Move`: one per descent step.
    """

    rad: float
    effector: Vec3
    aim: Vec3
    aim_cos: float
    cross: Vec3  # effector × aim, shared by every joint's step
    frame: Quat | None

    @classmethod
    def of(cls, effector: Vec3, aim: Vec3, effector_frame: Quat, frames_wanted: list[Quat]) -> _AimError:
        cosine = rot.dot(effector, aim)
        rad = math.acos(max(-1.0, min(1.0, cosine)))
        frame: Quat | None = None
        if frames_wanted and rad < _FRAME_DESCENT_BELOW_RAD:
            inverse = rot.qconj(effector_frame)
            frame = max((rot.qmul(q, inverse) for q in frames_wanted), key=lambda d: abs(d[0]))
            rad = 2.0 * math.acos(min(1.0, abs(frame[0])))
        return cls(rad, effector, aim, cosine, rot.cross(effector, aim), frame)

    def step_about(self, axis: Vec3) -> tuple[float, float, float, float] | None:
        """The CCD turn about unit world `axis` bringing the effector closest, None if it cannot move it.

        Returns (turn, and three numbers `gain` reuses): direction mode the aim's cosine split into
        the part `axis` keeps and its turning parts; frame mode the frame's projection on `axis`.
        """
        ax, ay, az = axis
        frame = self.frame
        if frame is None:
            ex, ey, ez = self.effector
            tx, ty, tz = self.aim
            e_along, t_along = ex * ax + ey * ay + ez * az, tx * ax + ty * ay + tz * az
            if (1.0 - e_along * e_along) < 1e-14 or (1.0 - t_along * t_along) < 1e-14:
                return None
            along = e_along * t_along
            cx, cy, cz = self.cross
            cosine, sine = self.aim_cos - along, ax * cx + ay * cy + az * cz
            return math.atan2(sine, cosine), along, cosine, sine
        projection = frame[1] * ax + frame[2] * ay + frame[3] * az
        return rot.wrap_angle(2.0 * math.atan2(projection, frame[0])), projection, 0.0, 0.0

    def gain(self, parts: tuple[float, float, float, float], turn: float) -> float:
        """The aim error (rad) a turn by `turn` removes, from `step_about`'s `parts` for that axis."""
        if self.frame is None:
            _, along, cosine, sine = parts
            moved = along + math.cos(turn) * cosine + math.sin(turn) * sine
            return self.rad - math.acos(max(-1.0, min(1.0, moved)))
        half = 0.5 * turn
        fit = abs(math.cos(half) * self.frame[0] + math.sin(half) * parts[1])
        return self.rad - 2.0 * math.acos(min(1.0, fit))


_Pose = tuple[list[Vec3], Vec3, float]  # the slide's view of a pose: world axes, turn to make, Z


class Erik:
    """The solver for one chain. Hyperparameters default to the paper's (research/erik.md §1.7, §6).

    Keyword arguments are the fields of `ErikParameters`; they are read-only afterwards (each is a
    property of `parameters`), so the margins and weights derived from them cannot go stale.
    """

    __slots__ = (
        "_axes",
        "_bend",
        "_bend_phase",
        "_bend_terms",
        "_flip_signs",
        "_hi",
        "_inner_hi",
        "_inner_lo",
        "_lo",
        "_margins",
        "_n",
        "_parallel_pairs",
        "_polish_orientation",
        "_segments",
        "_tip",
        "_tip_flip",
        "_twister",
        "_weights",
        "_zero",
        "chain",
        "parameters",
    )

    def __init__(self, chain: Chain, **hyperparameters: object) -> None:
        if not isinstance(chain, Chain):
            raise ValueError(f"chain is {type(chain).__name__} (expected a Chain)")
        unknown = sorted(set(hyperparameters) - _PARAMETER_NAMES)
        if unknown:
            raise ValueError(
                f"unknown hyperparameter {unknown[0]!r} (expected one of {sorted(_PARAMETER_NAMES)})"
            )
        self.parameters = ErikParameters(**hyperparameters)  # type: ignore[arg-type]
        self.chain = chain
        p = self.parameters
        joints = chain.joints
        n = len(joints)
        self._n = n
        self._axes = [j.axis for j in joints]
        self._segments = [j.segment_m for j in joints]
        self._lo = [j.min_rad for j in joints]
        self._hi = [j.max_rad for j in joints]
        self._twister = [j.is_twister for j in joints]
        self._tip = joints[-1].pointing
        parents = [rot.Y_AXIS, *(j.pointing for j in joints[:-1])]
        # bend cosine of joint k as a function of its angle: γ + α cos θ + β sin θ (erik.md §1.7)
        self._bend: list[tuple[float, float, float]] = []
        for joint, parent in zip(joints, parents, strict=True):
            along = rot.scale(joint.axis, rot.dot(joint.pointing, joint.axis))
            perp = rot.sub(joint.pointing, along)
            self._bend.append(
                (rot.dot(along, parent), rot.dot(perp, parent), rot.dot(rot.cross(joint.axis, perp), parent))
            )
        # a swing joint's bend cosine is γ + ρ cos(θ − φ): the same at θ and its mirror 2φ − θ
        self._bend_phase = [math.atan2(beta, alpha) for _, alpha, beta in self._bend]
        weights = [0.0 if j.is_twister else p.error_aggravation**i for i, j in enumerate(joints)]
        total = sum(weights)
        self._weights = [w / total for w in weights] if total > 0 else weights
        # consecutive joints turning about one axis: k by +t and k+1 by −t leaves every orientation past
        # them as it was (no fixed rotation between joints), an exact self-motion
        self._parallel_pairs = [
            k for k in range(n - 1) if rot.dot(joints[k].axis, joints[k + 1].axis) > 1.0 - _PARALLEL
        ]
        self._bend_terms = [  # (k, ½w_k, γ, α, β) of every joint with a posture term
            (k, 0.5 * w, *self._bend[k]) for k, w in enumerate(self._weights) if w
        ]
        self._flip_signs = [self._flip_pattern(k) for k in range(n)]
        self._tip_flip = rot.qaxis_angle(self._tip, math.pi)
        self._margins = [
            min(p.disturbance_rad, _MAX_MARGIN_SHARE * (hi - lo)) if p.avoid_edges else 0.0
            for lo, hi in zip(self._lo, self._hi, strict=True)
        ]
        self._inner_lo = [lo + m for lo, m in zip(self._lo, self._margins, strict=True)]
        self._inner_hi = [hi - m for hi, m in zip(self._hi, self._margins, strict=True)]
        self._zero = [min(max(0.0, lo), hi) for lo, hi in zip(self._lo, self._hi, strict=True)]
        # the orientation error of an aim exactly CCDPrecision off: the polish may always go that far
        aim_rad = 2.0 * math.asin(math.sqrt(min(1.0, p.ccd_precision)))
        self._polish_orientation = rot.direction_distance(
            rot.Y_AXIS, (0.0, math.cos(aim_rad), math.sin(aim_rad))
        )

    @classmethod
    def from_config(cls, chain: Chain, config: ErikConfig) -> Erik:
        """The solver with the hyperparameters of config.toml's `[robot.erik]` table."""
        return cls(
            chain,
            threshold=config.threshold,
            orientation_weight=config.orientation_weight,
            posture_weight=config.posture_weight,
            max_iterations=config.max_iterations,
            max_ccd_iterations=config.max_ccd_iterations,
            ccd_precision=config.ccd_precision,
            disturbance_rad=math.radians(config.disturbance_deg),
            error_aggravation=config.error_aggravation,
            symmetric_endpoint=config.symmetric_endpoint,
            avoid_edges=config.avoid_edges,
            offset_trick=config.offset_trick,
            ccd_trick=config.ccd_trick,
        )

    # ------------------------------------------------------------------- read-only hyperparameters

    @property
    def threshold(self) -> float:
        return self.parameters.threshold

    @property
    def orientation_weight(self) -> float:
        return self.parameters.orientation_weight

    @property
    def posture_weight(self) -> float:
        return self.parameters.posture_weight

    @property
    def max_iterations(self) -> int:
        return self.parameters.max_iterations

    @property
    def max_ccd_iterations(self) -> int:
        return self.parameters.max_ccd_iterations

    @property
    def ccd_precision(self) -> float:
        return self.parameters.ccd_precision

    @property
    def disturbance_rad(self) -> float:
        return self.parameters.disturbance_rad

    @property
    def error_aggravation(self) -> float:
        return self.parameters.error_aggravation

    @property
    def symmetric_endpoint(self) -> bool:
        return self.parameters.symmetric_endpoint

    @property
    def avoid_edges(self) -> bool:
        return self.parameters.avoid_edges

    # ------------------------------------------------------------------------------------ public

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
        """cos of joint k's bend at `angle_rad`: the posture error's per-joint quantity (§1.7)."""
        return self._bend_cos(k, angle_rad)

    def posture_weights(self) -> tuple[float, ...]:
        """Each joint's weight in the posture error: a^k normalised over the swing joints, 0 for twisters."""
        return tuple(self._weights)

    def paper_posture_error(self, angles_rad: object, posture_rad: object) -> float:
        """The literal Alg. 6 posture error: each bend from the joints' position differences.

        Per swing joint k, the bend is the angle between its segment ρ_{k+1} − ρ_k and its parent's
        ρ_k − ρ_{k−1} (the base's up for the root); a zero-length segment has no direction, so its
        joint contributes no term (skeleton C's joint 4 → 5). Normalised by Σ a^k over the swing
        joints, as Alg. 6 is. `posture_error` instead bends unit pointing axes (research/erik.md §1.7).
        """
        angles = [float(a) for a in angles_array(angles_rad, self._n)]
        posture = [float(a) for a in angles_array(posture_rad, self._n, "posture_rad")]
        solved, wanted = self._position_bends(angles), self._position_bends(posture)
        total = 0.0
        for k, weight in enumerate(self._weights):
            if weight and solved[k] is not None and wanted[k] is not None:
                total += weight * 0.5 * abs(solved[k] - wanted[k])  # type: ignore[operator]
        return total

    def _position_bends(self, angles: list[float]) -> list[float | None]:
        """cos of each joint's bend between position differences, None where a segment is too short."""
        frames = self._frames(angles)
        previous: Vec3 | None = rot.Y_AXIS
        out: list[float | None] = []
        for frame, segment in zip(frames, self._segments, strict=True):
            offset = rot.qrotate(frame, segment)
            length = rot.norm(offset)
            own = rot.scale(offset, 1.0 / length) if length > 1e-12 else None
            out.append(None if own is None or previous is None else rot.dot(own, previous))
            previous = own
        return out

    # ----------------------------------------------------------------------------- the pipeline

    def _solve(self, posture: list[float], goal: _Goal) -> Solution:
        p = self.parameters
        reference = self._avoid_posture_edges(posture)
        frozen = [False] * self._n
        best = _Best()
        history: list[float] = []
        aim = goal.direction  # the warp's aim: the target's direction, or the offset trick's
        offset_tried = False
        iterations = 0

        def consider(angles: list[float]) -> bool:
            """SolutionOK: score, keep the best, say whether it is good enough."""
            errors = self._errors(angles, goal)
            best.offer(angles, errors)
            return errors[2] <= p.threshold

        def offer(angles: list[float], orientation: float, posture: float) -> bool:
            """SolutionOK for angles whose errors the slide already knows."""
            error = p.orientation_weight * orientation + p.posture_weight * posture
            best.offer(angles, (orientation, posture, error))
            return error <= p.threshold

        slid = self._slide(reference, goal) if p.polish and goal.quat is not None else None
        if slid is not None and offer(*slid):
            iterations, search = 1, range(0)  # the slide met the threshold: no search
        else:
            search = range(1, p.max_iterations + 1)
        for iteration in search:
            iterations = iteration
            warped = self._warp(reference, goal, frozen, aim)
            solution = self._clamped(warped, goal)
            if consider(solution):
                break
            solution = self._bwcd_solution(solution, goal)
            if consider(solution):
                break
            history.append(self._errors(solution, goal)[2])
            if self._pin(solution, frozen, reference) and not self._stalled(history):
                continue
            if p.offset_trick and not offset_tried:
                offset_tried = True
                aim = self._offset(solution, aim)
                continue
            if p.ccd_trick:
                self._ccd_trick(solution, goal, best.errors[0], consider)
            break
        angles = best.angles
        if p.polish and goal.quat is not None and search:
            polished, polished_orientation, polished_posture = self._polish(
                angles, goal, best.errors[0], self._posture_error(angles, goal)
            )
            offer(polished, polished_orientation, polished_posture)
            angles = best.angles
        (orientation_error, posture_error, error) = best.errors
        if not all(lo <= a <= hi for lo, a, hi in zip(self._lo, angles, self._hi, strict=True)):
            # every write goes through SafeAngle, so this cannot happen; never hand out such angles anyway
            logger.error("erik: solution %s left the limits; clamped", angles)
            angles = [min(max(a, lo), hi) for lo, a, hi in zip(self._lo, angles, self._hi, strict=True)]
            orientation_error, posture_error, error = self._errors(angles, goal)
        array = np.array(angles, dtype=np.float64)
        array.flags.writeable = False
        return Solution(array, orientation_error, posture_error, error, iterations, error <= p.threshold)

    def _ccd_trick(
        self,
        solution: list[float],
        goal: _Goal,
        orientation_error: float,
        consider: Callable[[list[float]], bool],
    ) -> None:
        """NonConvCCDTrick: CCD from the solution and the zero pose (and spread poses if the aim missed)."""
        p = self.parameters
        missed = p.orientation_weight * orientation_error > _MISSED_AIM_SHARE * p.threshold
        # CCD zig-zags slowly on some chains: the trick gets a larger sweep budget
        sweeps = p.max_ccd_iterations * _CCD_TRICK_SWEEPS
        for seed in self._seeds(solution) if missed else (solution, self._zero):
            if consider(self._ccd(seed, goal, sweeps)):
                return

    def _goal(self, posture: list[float], target: object) -> _Goal:
        quat, direction = self._target(target)
        return _Goal(
            quat=quat,
            direction=direction,
            posture_bends=[self._bend_cos(k, a) for k, a in enumerate(posture)],
            flip_free=quat is None or self.parameters.symmetric_endpoint,
        )

    def _target(self, target: object) -> tuple[Quat | None, Vec3]:
        try:
            values = np.asarray(target, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(
                f"target is {target!r} (expected a unit quaternion (w, x, y, z) or a direction (x, y, z))"
            ) from None
        if values.shape not in ((3,), (4,)):
            raise ValueError(
                f"target has shape {values.shape}"
                " (expected (4,), a unit quaternion w x y z, or (3,), a direction)"
            )
        parts = values.tolist()  # plain floats: NumPy's per-call cost exceeds this arithmetic
        if not all(map(math.isfinite, parts)):
            raise ValueError(f"target is {parts} (expected finite numbers, no NaN or inf)")
        if len(parts) == 3:
            length = float(np.linalg.norm(values))
            if length < 1e-12:
                raise ValueError("target direction is a zero vector (expected a non-zero direction)")
            return None, (parts[0] / length, parts[1] / length, parts[2] / length)
        length = math.sqrt(sum(v * v for v in parts))
        if abs(length - 1.0) > _QUAT_NORM_TOLERANCE:
            raise ValueError(
                f"target quaternion has norm {length:.6g} (expected a unit quaternion w, x, y, z)"
            )
        quat = rot.qnormalize((parts[0], parts[1], parts[2], parts[3]))
        return quat, rot.qrotate(quat, self._tip)

    # ------------------------------------------------------------------------------- kinematics

    def _frames(self, angles: list[float]) -> list[Quat]:
        """World rotation Ω_k of every joint (forward kinematics of orientations)."""
        return rot.frames_along(self._axes, angles)

    def _world_axis(self, frames: list[Quat], k: int) -> Vec3:
        """Joint k's rotation axis in the world: its local axis in its parent's frame Ω_{k−1}."""
        return rot.qrotate(frames[k - 1], self._axes[k]) if k > 0 else self._axes[k]

    def _world_axes(self, frames: list[Quat]) -> list[Vec3]:
        """Every joint's world rotation axis (`_world_axis` for all)."""
        return [self._world_axis(frames, k) for k in range(self._n)]

    def _bend_cos(self, k: int, angle: float) -> float:
        gamma, alpha, beta = self._bend[k]
        return gamma + alpha * math.cos(angle) + beta * math.sin(angle)

    def _errors(self, angles: list[float], goal: _Goal) -> tuple[float, float, float]:
        p = self.parameters
        effector = self._frames(angles)[-1]
        if goal.quat is None:
            orientation = rot.direction_distance(rot.qrotate(effector, self._tip), goal.direction)
        else:
            orientation = min(rot.quat_distance(q, effector) for q in self._wanted_frames(goal))
        posture = 0.0
        for k, weight in enumerate(self._weights):
            if weight:
                posture += weight * 0.5 * abs(self._bend_cos(k, angles[k]) - goal.posture_bends[k])
        return orientation, posture, p.orientation_weight * orientation + p.posture_weight * posture

    # ---------------------------------------------------------------------------------- limits

    def _clamp(self, k: int, angle: float) -> float:
        """SafeAngle (the angle modulo 2π inside the limits, else the nearer limit), kept off the edges.

        With Ξ_AvoidEdges the usable range is the limits shrunk by δ: a chain resting on a limit is
        often singular (research/erik.md §1.10; Y-X-X-Z-Y with its Z joint at ±90° cannot change its
        elevation) and, near one, can only creep out of it with huge turns of the other joints.
        """
        lo, hi = self._lo[k], self._hi[k]
        inside = lo + math.fmod(angle - lo, rot.TAU)
        if inside < lo:
            inside += rot.TAU
        if inside > hi:
            inside = hi if inside - hi <= lo + rot.TAU - inside else lo
        margin = self._margins[k]  # 0 without Ξ_AvoidEdges
        return min(max(inside, lo + margin), hi - margin)

    def _in_limits(self, k: int, angle: float) -> bool:
        lo = self._lo[k]
        inside = lo + math.fmod(angle - lo, rot.TAU)
        if inside < lo:
            inside += rot.TAU
        return inside <= self._hi[k]

    def _flip_pattern(self, k: int) -> list[float] | None:
        """Signs for the descendants of twister k under its π-flip, or None if the flip changes directions.

        Turning twister k by π and negating every descendant whose axis is perpendicular to k's axis f
        leaves every segment's direction unchanged when all descendants point along f and turn about
        axes parallel or perpendicular to f (research/erik.md §1.2 SafeTwist); the effector then
        ends up rolled by π about its own axis.
        """
        joints = self.chain.joints
        if not joints[k].is_twister:
            return None
        f = joints[k].axis
        signs = []
        for child in joints[k + 1 :]:
            parallel = rot.norm(rot.cross(child.axis, f)) < _PARALLEL
            perpendicular = abs(rot.dot(child.axis, f)) < _PARALLEL
            if rot.norm(rot.cross(child.pointing, f)) > _PARALLEL or not (parallel or perpendicular):
                return None
            signs.append(1.0 if parallel else -1.0)
        return signs

    def _can_flip(self, k: int, goal: _Goal) -> bool:
        if self._flip_signs[k] is None:
            return False
        return goal.flip_free or (k == self._n - 1 and self.parameters.symmetric_endpoint)

    def _set_twist(
        self, angles: list[float], k: int, angle: float, goal: _Goal, *, strict: bool = True
    ) -> bool:
        """SafeTwist: twister k to `angle`, or to its π-equivalent (descendants flipped) if only that fits.

        Returns True when it flipped.
        """
        if self._in_limits(k, angle):
            angles[k] = self._clamp(k, angle)
            return False
        other = angle + math.pi
        if self._can_flip(k, goal) and self._in_limits(k, other):
            flipped = self._flipped(angles, k, strict=strict)
            if flipped is not None:
                angles[k + 1 :] = flipped
                angles[k] = self._clamp(k, other)
                return True
        angles[k] = self._clamp(k, angle)
        return False

    def _flipped(self, angles: list[float], k: int, *, strict: bool) -> list[float] | None:
        """The descendants of twister k after its π-flip, or None if that would break their limits.

        `strict`: every negated joint must land inside its limits (it is wrapped into them); otherwise
        (the warp, which ignores limits) the flip must not take any of them further out.
        """
        signs = self._flip_signs[k]
        assert signs is not None
        out = []
        for i, sign in enumerate(signs, start=k + 1):
            angle = angles[i]
            if sign > 0.0:
                out.append(angle)
            elif self._in_limits(i, -angle):
                out.append(self._clamp(i, -angle))
            elif strict or self._overshoot(i, -angle) > self._overshoot(i, angle) + 1e-12:
                return None
            else:
                out.append(-angle)
        return out

    def _overshoot(self, k: int, angle: float) -> float:
        return max(0.0, self._lo[k] - angle, angle - self._hi[k])

    def _avoid_posture_edges(self, posture: list[float]) -> list[float]:
        """Ξ_AvoidEdges on the posture: joints sitting exactly on a limit move inwards by δ."""
        out = list(posture)
        if not self.parameters.avoid_edges:
            return out
        for k, angle in enumerate(out):
            lo, hi = self._lo[k], self._hi[k]
            margin = self._margins[k]
            if abs(angle - lo) < 1e-9:
                out[k] = lo + margin
            elif abs(angle - hi) < 1e-9:
                out[k] = hi - margin
        return out

    def _pin(self, solution: list[float], frozen: list[bool], reference: list[float]) -> bool:
        """Hold the swing joints the solution left at a limit there for the next warp (True if any new)."""
        changed = False
        for k, angle in enumerate(solution):
            if frozen[k] or self._twister[k]:
                continue
            margin = self._margins[k] + 1e-9
            if angle <= self._lo[k] + margin or angle >= self._hi[k] - margin:
                frozen[k] = True
                reference[k] = angle
                changed = True
        return changed

    @staticmethod
    def _stalled(history: list[float]) -> bool:
        """NonConvergenceDetected (research/erik.md §6): stalled, or cycling for 2 iterations."""
        if len(history) >= 3 and max(history[-3:]) - min(history[-3:]) < _STALL_SPAN:
            return True
        if len(history) >= 5:
            return all(history[-i] >= min(history[-i - 3 : -i]) for i in (1, 2))
        return False

    # ------------------------------------------------------------------------- warp and descent

    def _warp(self, reference: list[float], goal: _Goal, frozen: list[bool], aim: Vec3) -> list[float]:
        """BWCD_Posture (shape-aware): aim the posture along `aim` ignoring limits, then fold twisters."""
        tolerance = self._descent_tolerance()
        warped = self._descend(reference, goal, aim, limits=False, frozen=frozen, tolerance_rad=tolerance)
        warped = self._bwcd(warped, goal, aim, limits=False, frozen=frozen)
        for k in range(self._n):
            if self._twister[k]:
                self._set_twist(warped, k, warped[k], goal, strict=False)
        return warped

    def _clamped(self, warped: list[float], goal: _Goal) -> list[float]:
        """The warped posture inside the limits (twisters were folded by the warp; SafeAngle for all)."""
        del goal
        return [self._clamp(k, a) for k, a in enumerate(warped)]

    def _descent_tolerance(self) -> float:
        return _DESCENT_TOLERANCE_FACTOR * math.sqrt(self.parameters.ccd_precision)

    def _descend(
        self,
        angles: list[float],
        goal: _Goal,
        aim: Vec3,
        *,
        limits: bool,
        frozen: list[bool] | None,
        tolerance_rad: float,
    ) -> list[float]:
        """Shape-aware coordinate descent of the aim (the warp, and BWCD_Solution's first stage).

        Each step tries every joint's CCD step (`_move`: the turn about its world axis that brings the
        effector closest to the target: its direction `aim`, or for a quaternion target inside the
        limits once the direction is close, its whole frame) and takes the one that buys the most aim
        per unit of posture error (`_pick`). Stops when the aim is within `tolerance_rad`, when no
        step helps, or after a few steps per joint.
        """
        angles = list(angles)
        frames_wanted = self._wanted_frames(goal) if limits else []
        deviation = [self._deviation(k, a, goal) for k, a in enumerate(angles)]
        for _ in range(_DESCENT_STEPS_PER_JOINT * self._n):
            frames = self._frames(angles)
            error = _AimError.of(rot.qrotate(frames[-1], self._tip), aim, frames[-1], frames_wanted)
            if error.rad <= tolerance_rad:
                break
            moves = [
                self._move(k, angles, axis, error, goal, deviation, limits=limits)
                for k, axis in enumerate(self._world_axes(frames))
                if frozen is None or not frozen[k]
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

    def _wanted_frames(self, goal: _Goal) -> list[Quat]:
        """The effector frames a quaternion target accepts: τ, and τ turned by π with Ξ_SymmetricEndpoint."""
        if goal.quat is None:
            return []
        if self.parameters.symmetric_endpoint:
            return [goal.quat, rot.qmul(goal.quat, self._tip_flip)]
        return [goal.quat]

    def _deviation(self, k: int, angle: float, goal: _Goal) -> float:
        """Joint k's share of the posture error, before its weight and the ½."""
        return abs(self._bend_cos(k, angle) - goal.posture_bends[k]) if self._weights[k] else 0.0

    def _move(
        self,
        k: int,
        angles: list[float],
        axis: Vec3,
        error: _AimError,
        goal: _Goal,
        deviation: list[float],
        *,
        limits: bool,
    ) -> _Move | None:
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
        return _Move(k, new, flip, gain, cost)

    @staticmethod
    def _pick(moves: list[_Move]) -> _Move | None:
        """The step to take: the free one (no posture cost) gaining most, else the best gain per cost."""
        free = [m for m in moves if m.cost <= _TINY_STEP]
        if free:
            return max(free, key=lambda m: m.gain)
        return max(moves, key=lambda m: m.gain / m.cost, default=None)

    def _bwcd(
        self, angles: list[float], goal: _Goal, aim: Vec3, *, limits: bool, frozen: list[bool] | None = None
    ) -> list[float]:
        """BWCD (Alg. 19/21): CCD sweeps from the root to the tip until CCDTest or MaxCCDIterations.

        Each joint turns about its world axis by the angle between the effector's direction and `aim`
        projected onto the plane ⟂ that axis; with `limits`, SafeAngle/SafeTwist on each write.
        """
        p = self.parameters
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
                if frozen is None or not frozen[k]:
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

    def _bwcd_solution(self, angles: list[float], goal: _Goal) -> list[float]:
        """BWCD_Solution: shape-aware descent inside the limits, BWCD sweeps to precision, effector twist."""
        tolerance = self._descent_tolerance()
        angles = self._descend(
            angles, goal, goal.direction, limits=True, frozen=None, tolerance_rad=tolerance
        )
        angles = self._bwcd(angles, goal, goal.direction, limits=True)
        return self._match_roll(angles, goal)

    def _ccd(self, angles: list[float], goal: _Goal, sweeps: int) -> list[float]:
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

    def _match_roll(self, angles: list[float], goal: _Goal) -> list[float]:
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

    def _offset(self, solution: list[float], aim: Vec3) -> Vec3:
        """NonConvOffsetTrick (§1.3): turn the warp's aim by δ about the root's and its child's world axes.

        Each turn points away from that joint's nearer limit; deterministic, as the formula is. The
        settle stage still aims at the true target: the trick only moves where the next warp starts.
        """
        frames = self._frames(solution)
        turn = rot.IDENTITY
        for k in range(min(2, self._n) - 1, -1, -1):
            towards_middle = 1.0 if solution[k] - self._lo[k] < self._hi[k] - solution[k] else -1.0
            angle = towards_middle * self.parameters.disturbance_rad
            turn = rot.qmul(rot.qaxis_angle(self._world_axis(frames, k), angle), turn)
        return rot.normalize(rot.qrotate(turn, aim))

    # ---------------------------------------------------------------- the slide (quaternion targets)

    def _slide(self, reference: list[float], goal: _Goal) -> tuple[list[float], float, float] | None:
        """Pipeline step 2 for a quaternion target: land the posture and its mirror, polish the better.

        The two starts take landing steps (`_land_step`) side by side until near the orientation
        (Z ≤ `_PICK_ORIENTATION`). Once one is, a start still on its way goes on only while it keeps
        more of the posture than the best landed one (landing rarely gives posture back). The landed
        start keeping the most (after its parallel pairs' `_exchange`) is landed exactly and
        polished (`_polish`), the next only if that fails. Returns the angles with their orientation
        and posture errors; None if neither lands.
        """
        clamped = [self._clamp(k, a) for k, a in enumerate(reference)]
        mirrored = self._mirrored(clamped)
        starts = [clamped] if mirrored == clamped else [clamped, mirrored]
        runners = [(start, self._frame_pose(start, goal)) for start in starts]
        landed: list[tuple[float, list[float], _Pose]] = []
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
        self, angles: list[float], pose: _Pose, goal: _Goal, tolerance: float
    ) -> tuple[list[float], _Pose] | None:
        """Landing steps (`_land_step`) until Z is within `tolerance`: the angles and their `_Pose`.

        None if a step fails or `_LAND_STEPS` do not get there.
        """
        current: tuple[list[float], _Pose] | None = (angles, pose)
        for _ in range(_LAND_STEPS):
            if current is None or current[1][2] <= tolerance:
                break
            current = self._land_step(*current, goal)
        return current if current is not None and current[1][2] <= tolerance else None

    def _land_step(self, angles: list[float], pose: _Pose, goal: _Goal) -> tuple[list[float], _Pose] | None:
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
        self, angles: list[float], goal: _Goal, orientation: float, posture: float, pose: _Pose | None = None
    ) -> tuple[list[float], float, float]:
        """Slide along the self-motion to a lower posture error (pipeline step 6 of the module docstring).

        Each step is a Gauss–Newton step of the IRLS-weighted bend terms under the linearised
        orientation (`_slide_step`) or, where the linear model says that gains nothing, an exact L1
        line search along the self-motion (`_edge_step`: IRLS cannot leave a bend that matches the
        posture's exactly, which the descent often leaves behind); then, if the orientation drifted,
        one orientation-only correction (the retraction). A step is halved until the posture error
        drops without the orientation getting worse than at the start (or than CCDPrecision's aim),
        else the polish ends. Returns the angles, their orientation error and posture error.
        """
        if not angles or posture <= _POLISH_GAIN:
            return angles, orientation, posture
        allowed = max(orientation, self._polish_orientation)
        current = list(angles)
        axes, turn, _ = self._frame_pose(current, goal) if pose is None else pose
        for _ in range(_POLISH_STEPS):
            step = self._slide_step(current, axes, turn, goal, keep_posture=True)
            gain = -math.inf if step is None else self._predicted_gain(current, step, goal)
            if gain < _POLISH_GAIN:  # IRLS is stuck (or there is nothing left): the edges, then
                edge = self._edge_step(current, axes, turn, goal)
                edge_gain = -math.inf if edge is None else self._predicted_gain(current, edge, goal)
                if edge_gain > gain:
                    step, gain = edge, edge_gain
            if step is None or gain < _POLISH_GAIN:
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

    def _exchange(self, angles: list[float], goal: _Goal) -> list[float]:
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

    def _best_exchange(self, angles: list[float], k: int, goal: _Goal) -> float:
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

    def _frame_pose(self, angles: list[float], goal: _Goal) -> _Pose:
        """Forward kinematics for the slide: every joint's world axis, the turn still to make, Z.

        The turn is the rotation vector of τ·Ω_EE⁻¹ towards the nearer accepted frame (the linearised
        orientation: J Δ = turn, J's columns the world axes); Z is the orientation error of §1.7.
        """
        aw, ax, ay, az = 1.0, 0.0, 0.0, 0.0
        axes = []
        sin, cos = math.sin, math.cos
        for (rx, ry, rz), angle in zip(self._axes, angles, strict=True):
            # the local axis rotated by the parent's frame (rot.qrotate, inlined), then frame·QAA(axis, θ)
            tx, ty, tz = 2.0 * (ay * rz - az * ry), 2.0 * (az * rx - ax * rz), 2.0 * (ax * ry - ay * rx)
            axes.append(
                (
                    rx + aw * tx + (ay * tz - az * ty),
                    ry + aw * ty + (az * tx - ax * tz),
                    rz + aw * tz + (ax * ty - ay * tx),
                )
            )
            half = 0.5 * angle
            s = sin(half)
            bw, bx, by, bz = cos(half), rx * s, ry * s, rz * s
            aw, ax, ay, az = (
                aw * bw - ax * bx - ay * by - az * bz,
                aw * bx + ax * bw + ay * bz - az * by,
                aw * by - ax * bz + ay * bw + az * bx,
                aw * bz + ax * by - ay * bx + az * bw,
            )
        wanted = self._wanted_frames(goal)
        if len(wanted) > 1:
            tw, tx, ty, tz = max(wanted, key=lambda q: abs(q[0] * aw + q[1] * ax + q[2] * ay + q[3] * az))
        else:
            tw, tx, ty, tz = wanted[0]
        # δ = target·effector⁻¹ (rot.qmul inlined), the shorter way round
        dw = tw * aw + tx * ax + ty * ay + tz * az
        dx = -tw * ax + tx * aw - ty * az + tz * ay
        dy = -tw * ay + tx * az + ty * aw - tz * ax
        dz = -tw * az - tx * ay + ty * ax + tz * aw
        if dw < 0.0:
            dw, dx, dy, dz = -dw, -dx, -dy, -dz
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        factor = 2.0 * math.atan2(length, dw) / length if length > 1e-12 else 2.0
        return (
            axes,
            (dx * factor, dy * factor, dz * factor),
            rot.quat_distance((tw, tx, ty, tz), (aw, ax, ay, az)),
        )

    def _posture_error(self, angles: list[float], goal: _Goal) -> float:
        total = 0.0
        for k, weight in enumerate(self._weights):
            if weight:
                total += weight * 0.5 * abs(self._bend_cos(k, angles[k]) - goal.posture_bends[k])
        return total

    def _edge_step(
        self, angles: list[float], axes: list[Vec3], turn: Vec3, goal: _Goal
    ) -> list[float] | None:
        """The best exact line search of the linearised L1 posture error along the self-motion.

        The linearised problem, min Σ ½w_k|miss_k + slope_k·Δ_k| with the orientation held (J Δ = r),
        is piecewise linear on the null space of J: its minimum lies where bend terms vanish or
        joints reach a bound, which IRLS only creeps towards and cannot leave (its weight 1/|miss|
        is huge on a bend that matches the posture). Directions tried: each joint's own self-motion
        (the null-space projection of its axis) and, for every joint sitting on a kink or a bound,
        those that keep it there (the edges through the current point). Along each the minimum is
        at a breakpoint. None when the orientation cannot be held or no direction gains.
        """
        n = self._n
        if n <= 3:
            return None  # no self-motion
        inverse = _inverse_gram(axes)  # (J Jᵀ)⁻¹
        if inverse is None:
            return None
        (m00, m01, m02), (_, m11, m12), (_, _, m22) = inverse
        tx, ty, tz = turn
        lx, ly, lz = (
            m00 * tx + m01 * ty + m02 * tz,
            m01 * tx + m11 * ty + m12 * tz,
            m02 * tx + m12 * ty + m22 * tz,
        )
        correction = [x * lx + y * ly + z * lz for x, y, z in axes]  # Jᵀ(J Jᵀ)⁻¹ r: the least turn
        pulled = [  # (J Jᵀ)⁻¹ J_k for every joint k
            (m00 * x + m01 * y + m02 * z, m01 * x + m11 * y + m12 * z, m02 * x + m12 * y + m22 * z)
            for x, y, z in axes
        ]
        own = []  # joint k's self-motion: e_k − Jᵀ(J Jᵀ)⁻¹J e_k, column k of the null-space projector
        for k, (px, py, pz) in enumerate(pulled):
            v = [-(x * px + y * py + z * pz) for x, y, z in axes]
            v[k] += 1.0
            own.append(v if v[k] > _NULL_TOLERANCE else None)
        freedom = n - 3  # the self-motion's dimension
        weighted = [k for k in range(n) if self._weights[k]]
        c, base, slope, lo, hi = {}, {}, {}, [], []
        for k, angle in enumerate(angles):
            room_lo = self._lo[k] + self._margins[k] - angle
            room_hi = self._hi[k] - self._margins[k] - angle
            lo.append(max(room_lo, -_POLISH_MAX_TURN_RAD))
            hi.append(min(room_hi, _POLISH_MAX_TURN_RAD))
        for k in weighted:
            gamma, alpha, beta = self._bend[k]
            cosine, sine = math.cos(angles[k]), math.sin(angles[k])
            c[k] = 0.5 * self._weights[k]
            slope[k] = beta * cosine - alpha * sine
            base[k] = gamma + alpha * cosine + beta * sine - goal.posture_bends[k] + slope[k] * correction[k]
        stuck = [
            k
            for k in range(n)
            if (k in c and abs(base[k]) < _KINK_TOLERANCE)
            or correction[k] <= lo[k] + _KINK_TOLERANCE
            or correction[k] >= hi[k] - _KINK_TOLERANCE
        ]
        directions = [v for v in own if v is not None]
        for k in stuck:
            pivot = own[k]
            if pivot is None:
                continue
            kept = 0  # the directions keeping joint k where it is span freedom − 1 dimensions
            for other in own:
                if kept >= freedom - 1:
                    break
                if other is not None and other is not pivot:
                    ratio = other[k] / pivot[k]
                    edge = [a - ratio * b for a, b in zip(other, pivot, strict=True)]
                    if max(map(abs, edge)) > _NULL_TOLERANCE:
                        directions.append(edge)
                        kept += 1
        start = sum(c[k] * abs(base[k]) for k in weighted)
        best_gain, best_step = 0.0, None
        for d in directions:
            t_lo, t_hi = -math.inf, math.inf
            for k, dk in enumerate(d):
                if abs(dk) > _TINY_STEP:
                    a, b = (lo[k] - correction[k]) / dk, (hi[k] - correction[k]) / dk
                    if a > b:
                        a, b = b, a
                    if a > t_lo:
                        t_lo = a
                    if b < t_hi:
                        t_hi = b
            if not t_lo < t_hi:
                continue
            rates = [(c[k], base[k], slope[k] * d[k]) for k in weighted]
            candidates = [t_lo, t_hi]
            for _, b, rate in rates:
                if abs(rate) > _TINY_STEP:
                    t = -b / rate
                    if t_lo < t < t_hi:
                        candidates.append(t)
            t, cost = t_lo, math.inf
            for x in candidates:
                value = sum(ck * abs(b + rate * x) for ck, b, rate in rates)
                if value < cost:
                    t, cost = x, value
            gain = start - cost
            if gain > best_gain:
                best_gain, best_step = gain, [a + t * b for a, b in zip(correction, d, strict=True)]
        return best_step

    def _predicted_gain(self, angles: list[float], step: list[float], goal: _Goal) -> float:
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
        goal: _Goal,
        *,
        keep_posture: bool,
        max_turn_rad: float = _POLISH_MAX_TURN_RAD,
    ) -> list[float] | None:
        """One constrained Gauss–Newton step: the bend terms towards the posture's, the orientation met.

        Minimises Σ_k W_k (slope_k·Δ_k + residual_k)² + damping·|Δ|² subject to the linearised
        orientation reaching the target (J Δ = turn), with W_k = ½ w_k / |residual_k| (IRLS: the L1
        sum is what decreases). Joints on a limit start held there (freed again if the step pulls
        them inwards), a joint the step would take past its limit is held at it, and the others are
        solved again; when the joints left free cannot meet the orientation, the last step inside
        the limits. With `keep_posture` False, the minimum-norm correction of the orientation alone
        (the retraction). None if the orientation cannot be met at all.
        """
        n = self._n
        diagonal, pull = [_IRLS_DAMPING] * n, [0.0] * n
        if keep_posture:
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
        # the active set: joints on a limit start held there (a step that would take them inwards
        # frees them again), joints a step would take past a limit are held at it
        inner_lo, inner_hi = self._inner_lo, self._inner_hi
        room_lo = [lo - a for lo, a in zip(inner_lo, angles, strict=True)]
        room_hi = [hi - a for hi, a in zip(inner_hi, angles, strict=True)]
        held: list[float | None] = [None] * n
        side = [0] * n  # −1/+1: held on the lower/upper limit it sat on
        for k in range(n):
            if room_lo[k] >= -_TINY_STEP:
                held[k], side[k] = 0.0, -1
            elif room_hi[k] <= _TINY_STEP:
                held[k], side[k] = 0.0, 1
        step: list[float] | None = None
        for _ in range(2 * n):
            solved = _constrained_step(diagonal, pull, axes, turn, held)
            if solved is None:
                if step is None:
                    return None
                # the joints left free cannot meet the orientation: the last step, inside the limits
                step = [
                    min(max(t, min(lo, 0.0)), max(hi, 0.0))
                    for t, lo, hi in zip(step, room_lo, room_hi, strict=True)
                ]
                break
            step, (l0, l1, l2) = solved
            changed = False
            for k, turn_k in enumerate(step):
                if held[k] is None:
                    lo, hi = room_lo[k], room_hi[k]
                    if turn_k < lo - _TINY_STEP or turn_k > hi + _TINY_STEP:
                        held[k] = min(max(turn_k, min(lo, 0.0)), max(hi, 0.0))
                        changed = True
                elif side[k]:
                    x, y, z = axes[k]
                    if side[k] * (pull[k] + x * l0 + y * l1 + z * l2) < 0.0:  # it pulls away from the limit
                        held[k], side[k] = None, 0
                        changed = True
            if not changed:
                break
        assert step is not None
        largest = max(map(abs, step))
        if largest > max_turn_rad:
            factor = max_turn_rad / largest
            step = [s * factor for s in step]
        return step


def _constrained_step(
    diagonal: list[float], pull: list[float], axes: list[Vec3], turn: Vec3, held: list[float | None]
) -> tuple[list[float], Vec3] | None:
    """argmin Σ diagonal_k Δ_k² − 2 pull_k Δ_k subject to Σ_k axes_k Δ_k = turn, Δ_k = held_k where given.

    Closed form through the 3 × 3 system of the constraint (J = the axes as columns, Cramer's rule):
    Δ = D⁻¹(pull + Jᵀλ) for the free joints. Returns Δ and λ; None if the constraint is singular on
    the free joints.
    """
    s00 = s01 = s02 = s11 = s12 = s22 = 0.0  # J D⁻¹ Jᵀ over the free joints
    r0, r1, r2 = turn  # turn − J·base
    inverse, base = [], []
    for (x, y, z), d, p, h in zip(axes, diagonal, pull, held, strict=True):
        if h is None:
            i = 1.0 / d
            b = i * p
            xi, yi = x * i, y * i
            s00 += x * xi
            s01 += y * xi
            s02 += z * xi
            s11 += y * yi
            s12 += z * yi
            s22 += z * z * i
        else:
            i, b = 0.0, h
        inverse.append(i)
        base.append(b)
        r0 -= x * b
        r1 -= y * b
        r2 -= z * b
    ridge = 1e-12 + 1e-9 * (s00 + s11 + s22)
    s00 += ridge
    s11 += ridge
    s22 += ridge
    co00, co01, co02 = s11 * s22 - s12 * s12, s02 * s12 - s01 * s22, s01 * s12 - s02 * s11
    det = s00 * co00 + s01 * co01 + s02 * co02
    # positive definite: 0 < det ≤ the diagonal's product, their ratio says how close to singular
    if min(s00, s11, s22) <= _SINGULAR or not det > _SINGULAR * s00 * s11 * s22:
        return None
    co11, co12, co22 = s00 * s22 - s02 * s02, s01 * s02 - s00 * s12, s00 * s11 - s01 * s01
    l0 = (co00 * r0 + co01 * r1 + co02 * r2) / det
    l1 = (co01 * r0 + co11 * r1 + co12 * r2) / det
    l2 = (co02 * r0 + co12 * r1 + co22 * r2) / det
    step = [b + i * (x * l0 + y * l1 + z * l2) for (x, y, z), i, b in zip(axes, inverse, base, strict=True)]
    return step, (l0, l1, l2)


def _inverse_gram(axes: list[Vec3]) -> tuple[Vec3, Vec3, Vec3] | None:
    """(J Jᵀ)⁻¹ for J with the world axes as columns (symmetric 3 × 3); None if J has rank < 3."""
    a = b = c = d = e = f = 0.0
    for x, y, z in axes:
        a += x * x
        b += x * y
        c += x * z
        d += y * y
        e += y * z
        f += z * z
    co_a, co_b, co_c = d * f - e * e, c * e - b * f, b * e - c * d
    det = a * co_a + b * co_b + c * co_c
    if min(a, d, f) <= _SINGULAR or not det > _NULL_TOLERANCE * a * d * f:
        return None
    co_d, co_e, co_f = a * f - c * c, b * c - a * e, a * d - b * b
    return (
        (co_a / det, co_b / det, co_c / det),
        (co_b / det, co_d / det, co_e / det),
        (co_c / det, co_e / det, co_f / det),
    )
