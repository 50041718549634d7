"""ERIK's joint limit model: SafeAngle for every joint, SafeTwist's π-equivalent for twisters.

A twister turned by π with its perpendicular descendants negated keeps every segment's direction
(only the effector rolls by π), so a twist its limits refuse can often be made the other way round.
"""

from __future__ import annotations

import math

from avantsatie.robot import rotations as rot
from avantsatie.robot.erik.model import ChainModel, Goal


class Limits(ChainModel):
    """SafeAngle and SafeTwist on the model's joints."""

    __slots__ = ()

    def _clamp(self, k: int, angle: float) -> float:
        """SafeAngle: the angle modulo 2π inside the limits, else the circularly nearer limit; with
        Ξ_AvoidEdges, then kept the edge margin inside them."""
        lo, hi = self._lo[k], self._hi[k]
        inside = lo + math.fmod(angle - lo, rot.TAU)
        if inside < lo:
            inside += rot.TAU
        if inside > hi:
            inside = hi if inside - hi <= lo + rot.TAU - inside else lo
        margin = self._margins[k]
        return min(max(inside, lo + margin), hi - margin)

    def _avoid_posture_edges(self, posture: list[float]) -> list[float]:
        """Ξ_AvoidEdges on the posture: joints sitting exactly on a limit move inwards by the margin."""
        out = list(posture)
        for k, angle in enumerate(out):
            if abs(angle - self._lo[k]) < 1e-9:
                out[k] = self._lo[k] + self._margins[k]
            elif abs(angle - self._hi[k]) < 1e-9:
                out[k] = self._hi[k] - self._margins[k]
        return out

    def _in_limits(self, k: int, angle: float) -> bool:
        lo = self._lo[k]
        inside = lo + math.fmod(angle - lo, rot.TAU)
        if inside < lo:
            inside += rot.TAU
        return inside <= self._hi[k]

    def _can_flip(self, k: int, goal: Goal) -> bool:
        if self._flip_signs[k] is None:
            return False
        return goal.flip_free or (k == self._n - 1 and self.parameters.symmetric_endpoint)

    def _set_twist(
        self, angles: list[float], k: int, angle: float, goal: Goal, *, strict: bool = True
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
