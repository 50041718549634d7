"""The webcam's geometry: a pinhole model of where it sits in the robot frame, and the frame-source protocol.

`CameraModel` turns robot-frame points into pixels and pixels (plus a face's width) back into points;
it is what makes a face box a 3D gaze target. Frame sources share one tiny protocol, `grab()` and
`close()`: `OpenCVCamera` (opencv.py, the real webcam) and `SimCamera` (sim.py, its twin).
`grab()` may block briefly, so callers run it in a worker thread, never on the event loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from avantsatie.config import CameraConfig
from avantsatie.messages import Vec3

NEAR_PLANE_M = 0.05  # points closer than this in front of the lens do not project

_UP = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True, slots=True)
class CameraModel:
    """A pinhole camera in the robot frame (+Y up, +Z forward, +X the robot's left).

    Yaw turns the lens about +Y (positive towards +X), pitch tilts it up. Pixel coordinates have
    u to the right of the image and v down, with (0, 0) the top-left corner of the top-left pixel.
    Square pixels; the focal length follows from the horizontal field of view.
    """

    width_px: int
    height_px: int
    position_m: Vec3
    yaw_rad: float
    pitch_rad: float
    horizontal_fov_rad: float
    # Rows: the camera's right, down and forward axes in the robot frame.
    rotation: np.ndarray = field(init=False, repr=False, compare=False)
    focal_px: float = field(init=False)

    def __post_init__(self) -> None:
        if self.width_px <= 0 or self.height_px <= 0:
            raise ValueError(
                f"image size {self.width_px}×{self.height_px} is not positive (expected e.g. 640×480)"
            )
        if not 0.0 < self.horizontal_fov_rad < math.pi:
            raise ValueError(f"horizontal field of view {self.horizontal_fov_rad} rad is not in (0, π)")
        cy, sy = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        cp, sp = math.cos(self.pitch_rad), math.sin(self.pitch_rad)
        forward = np.array([sy * cp, sp, cy * cp])
        right = np.array([-cy, 0.0, sy])
        down = np.cross(forward, right)
        object.__setattr__(self, "rotation", np.stack([right, down, forward]))
        object.__setattr__(self, "focal_px", self.width_px / 2.0 / math.tan(self.horizontal_fov_rad / 2.0))

    @classmethod
    def from_config(cls, config: CameraConfig) -> CameraModel:
        return cls(
            width_px=config.width,
            height_px=config.height,
            position_m=config.position_m,
            yaw_rad=math.radians(config.yaw_deg),
            pitch_rad=math.radians(config.pitch_deg),
            horizontal_fov_rad=math.radians(config.horizontal_fov_deg),
        )

    def to_camera(self, points_m: Vec3 | np.ndarray) -> np.ndarray:
        """Robot-frame points (..., 3) in camera coordinates (x right, y down, z along the lens)."""
        return (np.asarray(points_m, dtype=float) - np.asarray(self.position_m)) @ self.rotation.T

    def project(self, point_m: Vec3 | np.ndarray) -> tuple[float, float] | None:
        """The pixel (u, v) a robot-frame point images to, or None when it is behind the lens."""
        x, y, z = self.to_camera(point_m)
        if z < NEAR_PLANE_M:
            return None
        return (self.width_px / 2.0 + self.focal_px * x / z, self.height_px / 2.0 + self.focal_px * y / z)

    def project_many(self, points_m: np.ndarray) -> np.ndarray:
        """Pixels (..., 2) of robot-frame points (..., 3); NaN for points behind the lens."""
        cam = self.to_camera(points_m)
        z = cam[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = np.stack(
                [
                    self.width_px / 2.0 + self.focal_px * cam[..., 0] / z,
                    self.height_px / 2.0 + self.focal_px * cam[..., 1] / z,
                ],
                axis=-1,
            )
        uv[z < NEAR_PLANE_M] = np.nan
        return uv

    def rays(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Unit directions (..., 3) in the robot frame of the rays through pixels (u, v)."""
        cam = np.stack(
            [
                (np.asarray(u, dtype=float) - self.width_px / 2.0) / self.focal_px,
                (np.asarray(v, dtype=float) - self.height_px / 2.0) / self.focal_px,
                np.ones(np.broadcast(u, v).shape),
            ],
            axis=-1,
        )
        world = cam @ self.rotation
        return world / np.linalg.norm(world, axis=-1, keepdims=True)

    def contains(self, u: float, v: float, margin_px: float = 0.0) -> bool:
        """Whether pixel (u, v) lies inside the image, at least `margin_px` from every edge."""
        return margin_px <= u <= self.width_px - margin_px and margin_px <= v <= self.height_px - margin_px

    def facing_axes(self, point_m: Vec3 | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(right, up) unit axes of an upright plane at `point_m` that faces the lens (a face looking at it).

        `right` is the image's right as the camera sees it; the plane contains the world's vertical
        as far as it can while staying square to the line of sight.
        """
        sight = np.asarray(point_m, dtype=float) - np.asarray(self.position_m)
        sight /= np.linalg.norm(sight)
        up = _UP - np.dot(_UP, sight) * sight
        if np.linalg.norm(up) < 1e-6:  # looking straight up or down: use the image's up instead
            up = -self.rotation[1]
        up /= np.linalg.norm(up)
        return np.cross(sight, up), up

    def width_px_at(self, point_m: Vec3 | np.ndarray, width_m: float) -> float:
        """How many pixels wide a lens-facing horizontal segment of `width_m` centred at `point_m` images."""
        right, _ = self.facing_axes(point_m)
        centre = np.asarray(point_m, dtype=float)
        ends = self.project_many(np.stack([centre - right * width_m / 2.0, centre + right * width_m / 2.0]))
        return float(abs(ends[1, 0] - ends[0, 0]))

    def locate(self, u: float, v: float, width_px: float, width_m: float) -> Vec3:
        """The robot-frame point imaged at (u, v) where a lens-facing `width_m` segment spans `width_px`.

        Distance from apparent size: the width shrinks as 1/range, up to the pinhole's stretch
        towards the image edges, which one correction step at the estimated range removes.
        """
        if not width_px > 0:
            raise ValueError(f"face width {width_px} px is not positive (expected a detected box width)")
        ray = self.rays(np.array(u), np.array(v))
        origin = np.asarray(self.position_m)
        range_m = self.width_px_at(origin + ray, width_m) / width_px  # its width at 1 m over the measured one
        range_m *= self.width_px_at(origin + ray * range_m, width_m) / width_px
        point = origin + ray * range_m
        return (float(point[0]), float(point[1]), float(point[2]))


class FrameSource(Protocol):
    """Where frames come from. `grab()` runs in a worker thread; `close()` releases the device."""

    def grab(self) -> np.ndarray | None:
        """The newest BGR frame (height × width × 3, uint8), or None when there is none to give."""
        ...

    def close(self) -> None: ...
