"""The descent's view of the aim: how far off the effector is, and what each joint's CCD step buys."""

from __future__ import annotations

import math
from typing import NamedTuple

from avantsatie.robot import rotations as rot
from avantsatie.robot.rotations import Quat, Vec3

FRAME_DESCENT_BELOW_RAD = 0.1  # a quaternion target's descent turns to the whole frame this close


class Move(NamedTuple):
    """One candidate step of the descent: joint k to `angle` (with its descendants flipped if `flip`).

    A NamedTuple, not a frozen dataclass: the descent makes one per joint and step, and a frozen
    dataclass's `__init__` (one `object.__setattr__` per field) costs several times a tuple's.
    """

    k: int
    angle: float
    flip: bool
    gain: float  # aim error removed, rad
    cost: float  # posture error added (≤ 0: the step is free)


class AimError(NamedTuple):
    """How far the effector is from its aim, and any joint's CCD step towards it (the descent's view).

    Direction mode: the angle between the effector's direction and the aim. Frame mode (`frame`, for
    a quaternion target close in direction): the rotation τ·Ω_EE⁻¹ still to make, in world axes.
    A NamedTuple like `Move`: one per descent step.
    """

    rad: float
    effector: Vec3
    aim: Vec3
    aim_cos: float
    cross: Vec3  # effector × aim, shared by every joint's step
    frame: Quat | None

    @classmethod
    def of(cls, effector: Vec3, aim: Vec3, effector_frame: Quat, frames_wanted: list[Quat]) -> AimError:
        cosine = rot.dot(effector, aim)
        rad = math.acos(max(-1.0, min(1.0, cosine)))
        frame: Quat | None = None
        if frames_wanted and rad < FRAME_DESCENT_BELOW_RAD:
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
