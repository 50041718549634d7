"""Joint radians ↔ hobby-servo pulse widths for the Adelino board, and the config's cross-checks.

The calibration is the author's (`[[servos.joints]]`: centre pulse, µs per radian on each side of the
centre, inverted, min/max radians). The author's conversion code is not public (docs/adelino.md,
Sources), so this is ours: an angle is first clamped to [min_rad, max_rad], then

    offset_us = angle × (pwm_per_rad_pos if angle ≥ 0 else pwm_per_rad_neg)
    pulse_us  = center_pwm + offset_us       (center_pwm − offset_us when inverted)

rounded to a whole µs (what the board takes) and kept within 500–2500 µs (what it would clamp to anyway).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from avantsatie.config import AdelinoJointConfig, Config
from avantsatie.devices.servos.adelino_protocol import BAUD, PULSE_MAX_US, PULSE_MIN_US, PULSE_NEUTRAL_US


@dataclass(frozen=True, slots=True)
class JointCalibration:
    """One joint's mapping; `name` is the robot joint's, for messages."""

    name: str
    center_us: int
    us_per_rad_pos: float
    us_per_rad_neg: float
    inverted: bool
    min_rad: float
    max_rad: float

    @classmethod
    def from_config(cls, name: str, joint: AdelinoJointConfig) -> JointCalibration:
        return cls(
            name,
            joint.center_pwm,
            joint.pwm_per_rad_pos,
            joint.pwm_per_rad_neg,
            joint.inverted,
            joint.min_rad,
            joint.max_rad,
        )

    def clamp(self, angle_rad: float) -> float:
        return min(self.max_rad, max(self.min_rad, angle_rad))

    def raw_pulse_us(self, angle_rad: float) -> float:
        """The unrounded, unclamped pulse for an angle (for checks: where a limit would land)."""
        offset = angle_rad * (self.us_per_rad_pos if angle_rad >= 0 else self.us_per_rad_neg)
        return self.center_us - offset if self.inverted else self.center_us + offset

    def to_pulse_us(self, angle_rad: float) -> int:
        """The width the board gets for an angle: clamped to the joint's range and to 500–2500 µs.

        Raises:
            ValueError: a NaN or infinite angle (a bug upstream).
        """
        if not math.isfinite(angle_rad):
            raise ValueError(f"joint {self.name}: angle {angle_rad!r} rad (expected a finite number)")
        pulse = round(self.raw_pulse_us(self.clamp(angle_rad)))
        return min(PULSE_MAX_US, max(PULSE_MIN_US, pulse))

    def to_rad(self, pulse_us: float) -> float:
        """The joint angle a width stands for (the inverse of `to_pulse_us`, not clamped)."""
        offset = (self.center_us - pulse_us) if self.inverted else (pulse_us - self.center_us)
        return offset / (self.us_per_rad_pos if offset >= 0 else self.us_per_rad_neg)


def calibrations(config: Config) -> tuple[JointCalibration, ...]:
    """Every joint's calibration, in chain order (the config must use protocol "adelino")."""
    out = []
    for joint, servo in zip(config.robot.joints, config.servos.joints, strict=True):
        if not isinstance(servo, AdelinoJointConfig):
            raise TypeError(f"servos.joints for {joint.name} is not an Adelino calibration")
        out.append(JointCalibration.from_config(joint.name, servo))
    return tuple(out)


def adelino_problems(config: Config) -> list[str]:
    """`FILE: location: problem (expected …)` lines of `calibration_problems`."""
    return [f"{config.source}: {where}: {what}" for where, what in calibration_problems(config)]


def calibration_problems(config: Config) -> list[tuple[str, str]]:
    """(location, problem (expected …)) for an Adelino config that loads but cannot drive the robot safely:
    pulses beyond 500–2500 µs at a joint limit, robot limits wider than the calibrated range, a watchdog
    pose (1500 µs) outside the calibrated range, the wrong baud rate. Empty for Dynamixel configs."""
    servos = config.servos
    if servos.protocol != "adelino":
        return []
    problems: list[tuple[str, str]] = []
    if len(servos.joints) != 5:
        problems.append(
            ("servos.joints", f"{len(servos.joints)} entries (expected 5: the board drives J1..J5)")
        )
    if servos.baud != BAUD:
        problems.append(("servos.baud", f"{servos.baud} (expected {BAUD}: the board's firmware speed)"))
    for index, (joint, servo) in enumerate(zip(config.robot.joints, servos.joints, strict=False)):
        if not isinstance(servo, AdelinoJointConfig):
            continue
        cal = JointCalibration.from_config(joint.name, servo)
        where = f"servos.joints[{index}]"
        for key, limit in (("min_rad", cal.min_rad), ("max_rad", cal.max_rad)):
            pulse = cal.raw_pulse_us(limit)
            if not PULSE_MIN_US <= pulse <= PULSE_MAX_US:
                problems.append(
                    (
                        f"{where}.{key}",
                        f"{limit} rad ({joint.name}) needs a {pulse:.0f} µs pulse"
                        f" (expected {PULSE_MIN_US}–{PULSE_MAX_US} µs: narrow the limit or recalibrate)",
                    )
                )
        for key, limit_deg in (("min_deg", joint.min_deg), ("max_deg", joint.max_deg)):
            limit = math.radians(limit_deg)
            if not cal.min_rad - 1e-4 <= limit <= cal.max_rad + 1e-4:
                problems.append(
                    (
                        f"robot.joints[{index}].{key}",
                        f"{limit_deg}° ({joint.name}) is outside the calibrated range"
                        f" {math.degrees(cal.min_rad):.1f}°…{math.degrees(cal.max_rad):.1f}°"
                        " (expected the robot's limits within servos.joints min_rad…max_rad)",
                    )
                )
        neutral = cal.to_rad(PULSE_NEUTRAL_US)
        if not cal.min_rad <= neutral <= cal.max_rad:
            problems.append(
                (
                    f"{where}.center_pwm",
                    f"the board's watchdog sends {joint.name} to {PULSE_NEUTRAL_US} µs ="
                    f" {math.degrees(neutral):.1f}°, outside its calibrated range"
                    f" (expected {math.degrees(cal.min_rad):.1f}°…{math.degrees(cal.max_rad):.1f}°)",
                )
            )
    return problems
