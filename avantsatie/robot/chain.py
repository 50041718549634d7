"""Serial chains of 1-DoF revolute joints and their forward kinematics (ERIK's conventions).

Each joint turns about its `axis` (in its own local frame); `segment_m` is the offset from the joint
to the next one (the last: to the end effector, the face), also in the joint's local frame, which is
its parent's frame after the parent's rotation. ERIK's convention (docs/erik.md) puts the
segment along local +Y, but any offset works. The base frame is the robot frame: +Y up, +Z forward
(docs/design.md §4). Quaternions are (w, x, y, z).

A joint's *pointing axis* is its unit segment (local +Y for a zero-length segment, as in ERIK's
d = Ω·Ŷ), or `pointing_axis` when given: a real robot's brackets put the next pivot a centimetre or
two off the line of action ERIK bends (Adelino's base yaw carries the shoulder 2.7 cm sideways, and
is still the twister that turns the whole robot). Forward kinematics places joints by `segment_m`;
ERIK only sees rotations and pointing axes. The world direction of a segment is the joint's world
rotation applied to its pointing axis. A joint whose axis is parallel to its pointing axis is a
*twister* (it rolls its segment); any other is a *swing* joint.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from avantsatie.robot import rotations as rot
from avantsatie.robot.rotations import Quat, Vec3

if TYPE_CHECKING:
    from avantsatie.config import RobotConfig

FloatArray = npt.NDArray[np.float64]

PARALLEL_TOLERANCE = 1e-6  # |sin| below which two unit axes count as parallel


def _vec3(value: object, name: str) -> Vec3:
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} is {value!r} (expected 3 finite numbers)") from None
    if array.shape != (3,):
        raise ValueError(f"{name} has shape {array.shape} (expected 3 numbers, e.g. (0, 1, 0))")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} is {array.tolist()} (expected finite numbers, no NaN or inf)")
    return (float(array[0]), float(array[1]), float(array[2]))


def angles_array(angles_rad: object, count: int, name: str = "angles_rad") -> FloatArray:
    """`angles_rad` as a float array of `count` finite radians, or a ValueError saying what is wrong."""
    try:
        array = np.asarray(angles_rad, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} is {angles_rad!r} (expected {count} finite angles in radians)") from None
    if array.shape != (count,):
        raise ValueError(f"{name} has shape {array.shape} (expected ({count},), one angle per joint)")
    if not all(map(math.isfinite, array.tolist())):  # a handful of angles: cheaper than np.isfinite
        raise ValueError(f"{name} is {array.tolist()} (expected finite angles, no NaN or inf)")
    return array


@dataclass(frozen=True, slots=True)
class Joint:
    """One revolute joint: a rotation axis, the segment to the next joint, and limits (radians).

    The axis is normalised on construction; limits must satisfy min < max and span at most 2π.
    """

    axis: Vec3
    segment_m: Vec3 = (0.0, 0.0, 0.0)
    min_rad: float = -math.pi / 2
    max_rad: float = math.pi / 2
    name: str = ""
    pointing_axis: Vec3 | None = None
    pointing: Vec3 = field(init=False, repr=False, compare=False)
    is_twister: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        label = f"joint {self.name!r}" if self.name else "joint"
        axis = _vec3(self.axis, f"{label} axis")
        length = rot.norm(axis)
        if length < 1e-9:
            raise ValueError(f"{label} axis is a zero vector (expected a rotation axis such as (0, 1, 0))")
        axis = rot.scale(axis, 1.0 / length)
        segment = _vec3(self.segment_m, f"{label} segment_m")
        limits = []
        for bound, value in (("min_rad", self.min_rad), ("max_rad", self.max_rad)):
            try:
                number = float(value)
            except (TypeError, ValueError):
                number = math.nan
            if isinstance(value, bool) or not math.isfinite(number):
                raise ValueError(f"{label} {bound} is {value!r} (expected a finite angle in radians)")
            limits.append(number)
        lo, hi = limits
        if not lo < hi:
            raise ValueError(f"{label} min_rad {lo} is not below max_rad {hi}")
        if hi - lo > rot.TAU + 1e-12:
            raise ValueError(
                f"{label} limits span {hi - lo:.4f} rad (expected at most 2π: a revolute"
                " joint's angle is only defined modulo one turn)"
            )
        seg_length = rot.norm(segment)
        pointing = rot.scale(segment, 1.0 / seg_length) if seg_length > 1e-12 else rot.Y_AXIS
        if self.pointing_axis is not None:
            given = _vec3(self.pointing_axis, f"{label} pointing_axis")
            if rot.norm(given) < 1e-9:
                raise ValueError(
                    f"{label} pointing_axis is a zero vector (expected a direction such as (0, 1, 0))"
                )
            pointing = rot.normalize(given)
            object.__setattr__(self, "pointing_axis", pointing)
        object.__setattr__(self, "axis", axis)
        object.__setattr__(self, "segment_m", segment)
        object.__setattr__(self, "min_rad", lo)
        object.__setattr__(self, "max_rad", hi)
        object.__setattr__(self, "pointing", pointing)
        object.__setattr__(self, "is_twister", rot.norm(rot.cross(axis, pointing)) < PARALLEL_TOLERANCE)

    def rotation(self, angle_rad: float) -> Quat:
        """The joint's local rotation at `angle_rad`."""
        return rot.qaxis_angle(self.axis, angle_rad)

    def safe_angle(self, angle_rad: float) -> float:
        """ERIK's SafeAngle: the angle modulo 2π inside the limits, else the circularly nearest limit."""
        lo, hi = self.min_rad, self.max_rad
        inside = lo + math.fmod(angle_rad - lo, rot.TAU)
        if inside < lo:
            inside += rot.TAU
        if inside <= hi:
            return inside
        return hi if inside - hi <= lo + rot.TAU - inside else lo


@dataclass(frozen=True, slots=True)
class Pose:
    """Forward kinematics of one set of joint angles, in the robot (base) frame.

    `positions_m[k]` is joint k's position and `positions_m[-1]` the end effector's (the tip of the
    last segment); `rotations[k]` is joint k's world rotation after its own turn (Ω_k, w x y z).
    """

    positions_m: FloatArray  # (N+1, 3)
    rotations: FloatArray  # (N, 4)
    effector_rotation: FloatArray  # (4,) w, x, y, z
    effector_direction: FloatArray  # (3,) unit: the last segment's direction (the face's forward)


class Chain:
    """A serial chain of revolute joints; the first sits at `origin_m` (default: the robot frame's origin)."""

    def __init__(self, joints: Sequence[Joint], origin_m: Vec3 = (0.0, 0.0, 0.0)) -> None:
        joints = tuple(joints)
        if not joints:
            raise ValueError("a chain needs at least one joint (got none)")
        for index, joint in enumerate(joints):
            if not isinstance(joint, Joint):
                raise ValueError(f"joints[{index}] is {type(joint).__name__} (expected a Joint)")
        self.joints: tuple[Joint, ...] = joints
        self.origin_m: Vec3 = _vec3(origin_m, "origin_m")
        self.min_rad: FloatArray = np.array([j.min_rad for j in joints])
        self.max_rad: FloatArray = np.array([j.max_rad for j in joints])
        self.min_rad.flags.writeable = False
        self.max_rad.flags.writeable = False
        self._axes: tuple[Vec3, ...] = tuple(j.axis for j in joints)
        self._segments: tuple[Vec3, ...] = tuple(j.segment_m for j in joints)

    @classmethod
    def from_config(cls, robot: RobotConfig) -> Chain:
        """The robot's chain from config.toml's `[[robot.joints]]` (degrees there, radians here)."""
        return cls(
            [
                Joint(
                    axis=j.axis,
                    segment_m=j.segment_m,
                    min_rad=j.min_rad,
                    max_rad=j.max_rad,
                    name=j.name,
                    pointing_axis=j.pointing,
                )
                for j in robot.joints
            ]
        )

    @classmethod
    def from_urdf(
        cls, path: str | Path, base_link: str, tip_link: str, pointing: Mapping[str, Vec3] | None = None
    ) -> Chain:
        """The serial chain from `base_link` to `tip_link` of a URDF file (revolute and continuous joints,
        fixed ones folded in; the last segment is the offset to `tip_link`). Needs the `urdf` extra.

        `pointing` gives joints (by name) a pointing axis other than their segment's direction, in the
        base frame at the zero pose (a URDF has no line of action; see `Joint`).

        Raises:
            ConfigError: one line `FILE: joint 'x': problem (expected …)` for a URDF that does not
                give such a chain (avantsatie/robot/urdf.py lists the cases).
        """
        from avantsatie.robot.urdf import chain_from_urdf

        return chain_from_urdf(path, base_link, tip_link, pointing)

    def __len__(self) -> int:
        return len(self.joints)

    def __repr__(self) -> str:
        origin = f", origin_m={self.origin_m!r}" if any(self.origin_m) else ""
        return f"Chain({list(self.joints)!r}{origin})"

    @property
    def reach_m(self) -> float:
        return sum(rot.norm(j.segment_m) for j in self.joints)

    def clamp(self, angles_rad: object) -> FloatArray:
        """`angles_rad` moved inside the limits (each joint's SafeAngle)."""
        angles = angles_array(angles_rad, len(self.joints)).tolist()
        return np.array([j.safe_angle(a) for j, a in zip(self.joints, angles, strict=True)])

    def within_limits(self, angles_rad: object, tolerance_rad: float = 0.0) -> bool:
        array = angles_array(angles_rad, len(self.joints))
        return bool(
            np.all(array >= self.min_rad - tolerance_rad) and np.all(array <= self.max_rad + tolerance_rad)
        )

    def world_rotations(self, angles: Sequence[float]) -> list[Quat]:
        """Ω_k for every joint (plain floats, no validation: the solver's fast path)."""
        return rot.frames_along(self._axes, angles)

    def effector_direction_of(self, angles: Sequence[float]) -> Vec3:
        """World direction of the last segment (plain floats, no validation)."""
        return rot.qrotate(self.world_rotations(angles)[-1], self.joints[-1].pointing)

    def tip_position_of(self, angles: Sequence[float]) -> Vec3:
        """The end effector's position (plain floats, no validation): `forward(angles).positions_m[-1]`,
        the same floats, without the arrays (the controller's face position, every tick)."""
        x, y, z = self.origin_m
        for frame, segment in zip(self.world_rotations(angles), self._segments, strict=True):
            dx, dy, dz = rot.qrotate(frame, segment)
            x, y, z = x + dx, y + dy, z + dz
        return (x, y, z)

    def forward(self, angles_rad: object) -> Pose:
        """Forward kinematics: joint positions, world rotations and the effector's frame.

        Angles outside the limits are allowed here (an animator's posture may exceed them).

        Raises:
            ValueError: `angles_rad` does not hold one finite angle per joint.
        """
        frames = self.world_rotations(angles_array(angles_rad, len(self.joints)).tolist())
        positions = [self.origin_m]
        for joint, frame in zip(self.joints, frames, strict=True):
            positions.append(rot.add(positions[-1], rot.qrotate(frame, joint.segment_m)))
        effector = rot.qnormalize(frames[-1])
        if effector[0] < 0.0:
            effector = (-effector[0], -effector[1], -effector[2], -effector[3])
        direction = rot.normalize(rot.qrotate(effector, self.joints[-1].pointing))
        arrays = (
            np.array(positions),
            np.array(frames),
            np.array(effector),
            np.array(direction),
        )
        for array in arrays:
            array.flags.writeable = False
        return Pose(*arrays)
