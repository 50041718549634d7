"""The Nutty Motion Filter (docs/erik.md), one per joint, with a hard safety envelope.

Two stages per joint and per tick:

1. **Character** — the NMF cascade as in the author's JS: the reference velocity is "reach the
   set-point in one tick", passed through the stabiliser H(σ, ρ) (which suppresses small
   velocities, so tracker noise does not make the robot twitch), then jerk → acceleration →
   velocity, each through the soft limiter λ(x, k) = (k/2)·tanh(x/(k/2)). λ saturates at k/2, so
   it is given twice the effective limits (docs/erik.md, project choices).
2. **Envelope** — the NMF's soft limiters do not bound the output's finite differences exactly, and
   nothing in it knows about joint ranges, so the chosen acceleration is then projected onto the
   set of accelerations from which the joint can still always stop: |jerk| ≤ J, |acc| ≤ A,
   |vel| ≤ V now *and* after the braking that the acceleration forces (v + a²/2J ≤ V), and the
   path of a maximal brake from the new state stays inside the joint range (and, by default, does
   not cross the set-point, so a step never overshoots). Each condition is recursively feasible:
   braking from a safe state leads to a safe state, so a safe choice always exists.

The joint-limit clamp comes last, as a net that the envelope keeps from ever biting. Integration
is explicit (x += v·dt after v += a·dt), so the velocity, acceleration and jerk that the envelope
bounds are exactly the output's own finite differences at the filter's rate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from avantsatie.config import FilterConfig
from avantsatie.robot.arrays import Floats

FloatArray = npt.NDArray[np.float64]

# A braking path longer than this many ticks means the state is not safe (never happens from a safe state).
_MAX_BRAKE_TICKS = 2000
_REST_VELOCITY_RAD_S = 1e-12
_REST_ACCELERATION_RAD_S2 = 1e-9
_BISECTION_STEPS = 10


@dataclass(frozen=True, slots=True)
class FilterParams:
    """One joint filter's character and its effective limits (radians, seconds).

    `order` is the NMF cascade's order (1: velocity only, 2: + acceleration, 3: + jerk); the
    envelope enforces all three limits whatever the order. `smoothness` (σ) and `responsiveness`
    (ρ) shape the stabiliser H, which is off unless `stabilizer` (ρ ≥ 1 also turns it off). With
    `overshoot=False` a joint brakes so that it stops on the set-point instead of swinging past it.
    """

    velocity_rad_s: float
    acceleration_rad_s2: float
    jerk_rad_s3: float
    smoothness: float = 0.9
    responsiveness: float = 0.9
    order: int = 3
    stabilizer: bool = False
    overshoot: bool = False

    def __post_init__(self) -> None:
        for name in ("velocity_rad_s", "acceleration_rad_s2", "jerk_rad_s3"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} is {value!r} (expected a finite number > 0)")
        if not 0.0 <= self.smoothness <= 1.0:
            raise ValueError(f"smoothness is {self.smoothness!r} (expected 0 … 1)")
        if not 0.0 <= self.responsiveness <= 1.0:
            raise ValueError(f"responsiveness is {self.responsiveness!r} (expected 0 … 1)")
        if self.order not in (1, 2, 3):
            raise ValueError(f"order is {self.order!r} (expected 1, 2 or 3)")

    @classmethod
    def from_degrees(
        cls, velocity_deg_s: float, acceleration_deg_s2: float, jerk_deg_s3: float, **character: float | bool
    ) -> FilterParams:
        return cls(
            math.radians(velocity_deg_s),
            math.radians(acceleration_deg_s2),
            math.radians(jerk_deg_s3),
            **character,  # type: ignore[arg-type]
        )

    @classmethod
    def from_config(cls, config: FilterConfig) -> FilterParams:
        """The config's preset, if it names one, else its own limits and character."""
        if config.preset:
            return preset(config.preset)
        return cls.from_degrees(
            config.velocity_deg_s,
            config.acceleration_deg_s2,
            config.jerk_deg_s3,
            smoothness=config.smoothness,
            responsiveness=config.responsiveness,
            order=config.order,
            stabilizer=config.stabilizer,
            overshoot=config.overshoot,
        )


def _js_preset(
    sigma: float, rho: float, v: float, a: float, j: float, order: int, overshoot: bool = False
) -> FilterParams:
    # The JS passes its limits straight to λ, which saturates at half of them: those halves are the
    # effective limits. The stabiliser is on, as the demo shows each preset.
    return FilterParams.from_degrees(
        v / 2,
        a / 2,
        j / 2,
        smoothness=sigma,
        responsiveness=rho,
        order=order,
        stabilizer=True,
        overshoot=overshoot,
    )


# The author's JS presets (docs/erik.md): σ, ρ | V, A, J as passed to λ | order. All but
# "pendular" (whose point is the swing) keep the envelope's stop-on-the-set-point guard.
PRESETS: dict[str, FilterParams] = {
    "slow": _js_preset(1.0, 0.0, 40.0, 10.0, 100.0, 1),
    "fast_smooth": _js_preset(0.93, 0.92, 65.0, 700.0, 1e5, 3),
    "fast": _js_preset(0.776, 0.4, 100.0, 1000.0, 1e5, 3),
    "loose": _js_preset(0.55, 0.5, 100.0, 200.0, 2e4, 3),
    "pendular": _js_preset(0.0, 1.0, 100.0, 60.0, 5e4, 3, overshoot=True),
}


def preset(name: str) -> FilterParams:
    """A named preset from the author's NMF demo."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(
            f"no motion-filter preset {name!r} (expected one of: {', '.join(PRESETS)})"
        ) from None


def soft_limit(x: float, limit: float) -> float:
    """λ(x, k) = (k/2)·tanh(x/(k/2)): the NMF's soft clamp, which saturates at k/2."""
    half = 0.5 * limit
    return half * math.tanh(x / half)


def stabilise(velocity: float, smoothness: float, responsiveness: float) -> float:
    """H(v) = (v/2)·(tanh((|v|/(1−ρ))^(1−σ) − π) + 1): fades out small velocities, keeps large ones."""
    if responsiveness >= 1.0 or velocity == 0.0:
        return velocity
    gain = 0.5 * (math.tanh((abs(velocity) / (1.0 - responsiveness)) ** (1.0 - smoothness) - math.pi) + 1.0)
    return velocity * gain


class JointFilter:
    """The filter of one joint at a fixed tick `dt_s`, inside `[min_rad, max_rad]`."""

    __slots__ = (
        "_a_max",
        "_dt",
        "_j_max",
        "_jdt",
        "_v_max",
        "acceleration",
        "max_rad",
        "min_rad",
        "params",
        "position",
        "velocity",
    )

    def __init__(
        self, params: FilterParams, min_rad: float, max_rad: float, dt_s: float, position_rad: float
    ) -> None:
        if not (math.isfinite(dt_s) and dt_s > 0):
            raise ValueError(f"dt_s is {dt_s!r} (expected a finite tick period > 0)")
        if not min_rad < max_rad:
            raise ValueError(f"joint range [{min_rad}, {max_rad}] is empty (expected min_rad < max_rad)")
        self.params = params
        self.min_rad = float(min_rad)
        self.max_rad = float(max_rad)
        self._dt = float(dt_s)
        self._v_max = params.velocity_rad_s
        self._a_max = params.acceleration_rad_s2
        self._j_max = params.jerk_rad_s3
        self._jdt = params.jerk_rad_s3 * dt_s
        self.position = 0.0
        self.velocity = 0.0
        self.acceleration = 0.0
        self.reset(position_rad)

    def reset(self, position_rad: float) -> None:
        """Start at rest at `position_rad` (clamped into the range)."""
        self.position = min(self.max_rad, max(self.min_rad, float(position_rad)))
        self.velocity = 0.0
        self.acceleration = 0.0

    def step(self, setpoint_rad: float) -> float:
        """Advance one tick towards `setpoint_rad`; returns the new position."""
        x, v, a = self.position, self.velocity, self.acceleration
        s = min(self.max_rad, max(self.min_rad, float(setpoint_rad)))
        if v == 0.0 and a == 0.0 and s == x:
            return x
        lo, hi = self._envelope(v, a)
        chosen = min(hi, max(lo, self._nmf_acceleration(s, x, v, a)))
        braking: float | None = None  # the maximal brake from this state, computed once when needed
        if (v > 0.0 and s >= x) or (v < 0.0 and s <= x):
            # Heading for the set-point: braking harder than a maximal brake would only reverse the joint.
            braking = self._brake_within(v, lo, hi)
            chosen = max(chosen, braking) if v > 0.0 else min(chosen, braking)
        bound_lo, bound_hi = self.min_rad, self.max_rad
        if not self.params.overshoot:
            if s >= x:
                bound_hi = s
            if s <= x:
                bound_lo = s
        if not self._path_within(x, v, chosen, bound_lo, bound_hi):
            if braking is None:
                braking = self._brake_within(v, lo, hi)
            if not self._path_within(x, v, braking, bound_lo, bound_hi):
                chosen = braking  # the set-point moved behind us: stop as fast as allowed (still in range)
            else:
                safe, unsafe = 0.0, 1.0  # fraction of the way from `braking` to the NMF's choice
                for _ in range(_BISECTION_STEPS):
                    mid = 0.5 * (safe + unsafe)
                    if self._path_within(x, v, braking + mid * (chosen - braking), bound_lo, bound_hi):
                        safe = mid
                    else:
                        unsafe = mid
                chosen = braking + safe * (chosen - braking)
        v_new = v + chosen * self._dt
        x_new = x + v_new * self._dt
        # The joint-limit clamp, last. The envelope keeps the braking path in range, so this never bites
        # by more than rounding; if it did, the state is made consistent with the clamped output.
        if x_new > self.max_rad or x_new < self.min_rad:
            x_new = min(self.max_rad, max(self.min_rad, x_new))
            v_new = (x_new - x) / self._dt
            chosen = (v_new - v) / self._dt
        self.position, self.velocity, self.acceleration = x_new, v_new, chosen
        return x_new

    def _nmf_acceleration(self, s: float, x: float, v: float, a: float) -> float:
        """The acceleration the NMF cascade asks for (its λ limits are the effective ones doubled)."""
        p, dt = self.params, self._dt
        reference = (s - x) / dt
        if p.stabilizer:
            reference = stabilise(reference, p.smoothness, p.responsiveness)
        if p.order == 1:
            v_new = soft_limit(reference, 2.0 * self._v_max)
        else:
            wanted = (reference - v) / dt
            if p.order == 3:
                jerk = soft_limit((wanted - a) / dt, 2.0 * self._j_max)
                wanted = a + jerk * dt
            v_new = soft_limit(v + soft_limit(wanted, 2.0 * self._a_max) * dt, 2.0 * self._v_max)
        return (v_new - v) / dt

    # The envelope and the brake run a few times per joint and tick, and once per tick of every braking
    # path `_path_within` checks: they are the filter's hot loop. `b if b > a else a` is `max(a, b)` and
    # `b if b < a else a` is `min(a, b)`, exactly (the builtins keep the first of equals), without the calls.

    def _envelope(self, v: float, a: float) -> tuple[float, float]:
        """The accelerations allowed next: jerk and acceleration limits, and a velocity that can always
        be held under the limit (v + a·dt + a²/2J ≤ V, so braking the acceleration never overshoots V)."""
        dt, j_max, jdt, v_max, a_max = self._dt, self._j_max, self._jdt, self._v_max, self._a_max
        room_up = dt * dt + 2.0 * (v_max - v) / j_max
        room_down = dt * dt + 2.0 * (v_max + v) / j_max
        hi_v = j_max * (math.sqrt(room_up if room_up > 0.0 else 0.0) - dt)
        lo_v = -j_max * (math.sqrt(room_down if room_down > 0.0 else 0.0) - dt)
        lo = a - jdt
        if -a_max > lo:
            lo = -a_max
        if lo_v > lo:
            lo = lo_v
        hi = a + jdt
        if a_max < hi:
            hi = a_max
        if hi_v < hi:
            hi = hi_v
        if lo > hi:  # only by rounding: the acceleration towards zero is always allowed
            towards_zero = math.copysign(max(abs(a) - jdt, 0.0), a)
            return towards_zero, towards_zero
        return lo, hi

    def _brake(self, v: float, a: float) -> float:
        """The next acceleration of a maximal brake from velocity `v` and acceleration `a`."""
        lo, hi = self._envelope(v, a)
        return self._brake_within(v, lo, hi)

    def _brake_within(self, v: float, lo: float, hi: float) -> float:
        """The next acceleration of a maximal brake, within the envelope [lo, hi] of this state: onto the
        discrete landing curve, from which ramping the acceleration back to zero at full jerk brings the
        velocity to exactly zero."""
        if v == 0.0:
            braking = 0.0 if lo < 0.0 else lo
            return braking if braking < hi else hi
        speed_ticks = abs(v) / self._dt
        jdt = self._jdt
        # Smallest m ≥ 0 with jdt·(m+1)(m+2)/2 ≥ |v|/dt: the ramp has m more ticks after this one.
        m = math.ceil((math.sqrt(1.0 + 8.0 * speed_ticks / jdt) - 3.0) / 2.0)
        if m < 0:
            m = 0
        while m > 0 and jdt * m * (m + 1) / 2.0 >= speed_ticks:
            m -= 1
        while jdt * (m + 1) * (m + 2) / 2.0 < speed_ticks:
            m += 1
        deceleration = speed_ticks / (m + 1) + jdt * m / 2.0
        braking = -math.copysign(deceleration, v)
        braking = braking if braking > lo else lo
        return braking if braking < hi else hi

    def _path_within(self, x: float, v: float, a_next: float, lower: float, upper: float) -> bool:
        """Whether taking `a_next` now, then braking maximally, keeps every position in [lower, upper]."""
        dt = self._dt
        brake = self._brake
        v += a_next * dt
        x += v * dt
        a = a_next
        for _ in range(_MAX_BRAKE_TICKS):
            if x > upper or x < lower:
                return False
            if abs(v) <= _REST_VELOCITY_RAD_S and abs(a) <= _REST_ACCELERATION_RAD_S2:
                return True
            a = brake(v, a)
            v += a * dt
            x += v * dt
        return False


class MotionFilter:
    """One JointFilter per joint, stepped together at the controller's rate."""

    def __init__(
        self,
        params: FilterParams | Sequence[FilterParams],
        min_rad: Floats,
        max_rad: Floats,
        dt_s: float,
        initial_rad: Floats,
    ) -> None:
        count = len(min_rad)
        if len(max_rad) != count or len(initial_rad) != count:
            raise ValueError(
                f"min_rad, max_rad and initial_rad have {count}, {len(max_rad)}, {len(initial_rad)} entries"
                " (expected one per joint each)"
            )
        per_joint = [params] * count if isinstance(params, FilterParams) else list(params)
        if len(per_joint) != count:
            raise ValueError(f"{len(per_joint)} filter params for {count} joints (expected one per joint)")
        self.dt_s = float(dt_s)
        self.joints = [
            JointFilter(p, lo, hi, dt_s, x0)
            for p, lo, hi, x0 in zip(per_joint, min_rad, max_rad, initial_rad, strict=True)
        ]

    @classmethod
    def from_config(
        cls,
        config: FilterConfig,
        min_rad: Floats,
        max_rad: Floats,
        rate_hz: float,
        initial_rad: Floats,
    ) -> MotionFilter:
        return cls(FilterParams.from_config(config), min_rad, max_rad, 1.0 / rate_hz, initial_rad)

    def __len__(self) -> int:
        return len(self.joints)

    def step(self, setpoint_rad: Floats) -> FloatArray:
        """One tick towards the set-points; returns the new joint positions."""
        if len(setpoint_rad) != len(self.joints):
            raise ValueError(
                f"{len(setpoint_rad)} set-points for {len(self.joints)} joints (expected one per joint)"
            )
        return np.array([f.step(s) for f, s in zip(self.joints, setpoint_rad, strict=True)])

    def reset(self, position_rad: Floats) -> None:
        for f, x in zip(self.joints, position_rad, strict=True):
            f.reset(x)

    @property
    def position_rad(self) -> FloatArray:
        return np.array([f.position for f in self.joints])

    @property
    def velocity_rad_s(self) -> FloatArray:
        return np.array([f.velocity for f in self.joints])

    def at_rest_on(self, target_rad: Floats, tolerance_rad: float, speed_rad_s: float = 1e-3) -> bool:
        """Whether every joint is within `tolerance_rad` of its target and slower than `speed_rad_s`."""
        return all(
            abs(f.position - t) <= tolerance_rad and abs(f.velocity) <= speed_rad_s
            for f, t in zip(self.joints, target_rad, strict=True)
        )
