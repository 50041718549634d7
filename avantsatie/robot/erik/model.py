"""The chain as the solver sees it: rotations, pointing axes, bend terms; targets; the error function.

Everything here is computed once per chain (`ChainModel.__init__`) or is the kinematics and error
function every phase shares (ERIK's Eq. 19–22). Plain Python floats: on a handful of joints NumPy's
per-call overhead costs more than the arithmetic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from avantsatie.robot import rotations as rot
from avantsatie.robot.chain import Chain
from avantsatie.robot.erik.parameters import ErikParameters, aim_angle_rad
from avantsatie.robot.rotations import Quat, Vec3

PARALLEL = 1e-6  # |sin| below which two unit axes count as parallel
_QUAT_NORM_TOLERANCE = 1e-3
_MAX_MARGIN_SHARE = 0.25  # edge avoidance never takes more than this share of a joint's range

Pose = tuple[list[Vec3], Vec3, float]  # the slide's view of a pose: world axes, turn to make, Z


@dataclass(frozen=True, slots=True)
class Goal:
    """What one solve aims at: the target, its direction, and the posture whose shape to keep."""

    quat: Quat | None  # None: a direction target (roll free)
    direction: Vec3
    posture_bends: list[float]  # cos of each joint's bend in the caller's posture
    flip_free: bool  # a π-flip of a twister leaves the error unchanged (roll free or symmetric head)


class ChainModel:
    """The chain's data every phase reads, its kinematics and ERIK's error function."""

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
        "_parameters",
        "_polish_orientation",
        "_segments",
        "_tip",
        "_tip_flip",
        "_twister",
        "_weights",
        "_zero",
        "chain",
    )

    def __init__(self, chain: Chain, parameters: ErikParameters) -> None:
        self.chain = chain
        self._parameters = parameters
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
        # bend cosine of joint k as a function of its angle: γ + α cos θ + β sin θ (Eq. 21–22)
        self._bend: list[tuple[float, float, float]] = []
        for joint, parent in zip(joints, parents, strict=True):
            along = rot.scale(joint.axis, rot.dot(joint.pointing, joint.axis))
            perp = rot.sub(joint.pointing, along)
            self._bend.append(
                (rot.dot(along, parent), rot.dot(perp, parent), rot.dot(rot.cross(joint.axis, perp), parent))
            )
        # a swing joint's bend cosine is γ + ρ cos(θ − φ): the same at θ and its mirror 2φ − θ
        self._bend_phase = [math.atan2(beta, alpha) for _, alpha, beta in self._bend]
        weights = [0.0 if j.is_twister else parameters.error_aggravation**i for i, j in enumerate(joints)]
        total = sum(weights)
        self._weights = [w / total for w in weights] if total > 0 else weights
        # consecutive joints turning about one axis: k by +t and k+1 by −t leaves every orientation past
        # them as it was (no fixed rotation between joints), an exact self-motion
        self._parallel_pairs = [
            k for k in range(n - 1) if rot.dot(joints[k].axis, joints[k + 1].axis) > 1.0 - PARALLEL
        ]
        self._bend_terms = [  # (k, ½w_k, γ, α, β) of every joint with a posture term
            (k, 0.5 * w, *self._bend[k]) for k, w in enumerate(self._weights) if w
        ]
        self._flip_signs = [self._flip_pattern(k) for k in range(n)]
        self._tip_flip = rot.qaxis_angle(self._tip, math.pi)
        self._zero = [min(max(0.0, lo), hi) for lo, hi in zip(self._lo, self._hi, strict=True)]
        # Ξ_AvoidEdges: every written angle this far inside the limits (at most a quarter of the range)
        margin_rad = math.radians(parameters.edge_margin_deg) if parameters.avoid_edges else 0.0
        self._margins = [
            min(margin_rad, _MAX_MARGIN_SHARE * (hi - lo)) for lo, hi in zip(self._lo, self._hi, strict=True)
        ]
        self._inner_lo = [lo + m for lo, m in zip(self._lo, self._margins, strict=True)]
        self._inner_hi = [hi - m for hi, m in zip(self._hi, self._margins, strict=True)]
        # the orientation error of an aim exactly CCDPrecision off: the polish may always go that far
        aim_rad = aim_angle_rad(parameters.ccd_precision)
        self._polish_orientation = rot.direction_distance(
            rot.Y_AXIS, (0.0, math.cos(aim_rad), math.sin(aim_rad))
        )

    @property
    def parameters(self) -> ErikParameters:
        """The hyperparameters, fixed at construction (what is derived from them cannot go stale)."""
        return self._parameters

    def _flip_pattern(self, k: int) -> list[float] | None:
        """Signs for the descendants of twister k under its π-flip, or None if the flip changes directions.

        Turning twister k by π and negating every descendant whose axis is perpendicular to k's axis f
        leaves every segment's direction unchanged when all descendants point along f and turn about
        axes parallel or perpendicular to f (SafeTwist); the effector then
        ends up rolled by π about its own axis.
        """
        joints = self.chain.joints
        if not joints[k].is_twister:
            return None
        f = joints[k].axis
        signs = []
        for child in joints[k + 1 :]:
            parallel = rot.norm(rot.cross(child.axis, f)) < PARALLEL
            perpendicular = abs(rot.dot(child.axis, f)) < PARALLEL
            if rot.norm(rot.cross(child.pointing, f)) > PARALLEL or not (parallel or perpendicular):
                return None
            signs.append(1.0 if parallel else -1.0)
        return signs

    # ----------------------------------------------------------------------------------- targets

    def _goal(self, posture: list[float], target: object) -> Goal:
        quat, direction = self._target(target)
        return Goal(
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

    def _errors(self, angles: list[float], goal: Goal) -> tuple[float, float, float]:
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

    def _wanted_frames(self, goal: Goal) -> list[Quat]:
        """The effector frames a quaternion target accepts: τ, and τ turned by π with Ξ_SymmetricEndpoint."""
        if goal.quat is None:
            return []
        if self.parameters.symmetric_endpoint:
            return [goal.quat, rot.qmul(goal.quat, self._tip_flip)]
        return [goal.quat]

    def _deviation(self, k: int, angle: float, goal: Goal) -> float:
        """Joint k's share of the posture error, before its weight and the ½."""
        return abs(self._bend_cos(k, angle) - goal.posture_bends[k]) if self._weights[k] else 0.0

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

    def _frame_pose(self, angles: list[float], goal: Goal) -> Pose:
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

    def _posture_error(self, angles: list[float], goal: Goal) -> float:
        total = 0.0
        for k, weight in enumerate(self._weights):
            if weight:
                total += weight * 0.5 * abs(self._bend_cos(k, angles[k]) - goal.posture_bends[k])
        return total
