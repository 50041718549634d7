"""Animation layers around the posture synthesis: the expression blend, the nod and breathing.

The expression blend decides which posture the synthesizer is asked for (a weighted mix of the
expressions, crossfaded over `expression_blend_s`). The nod and breathing are added *after* the
synthesis, as joint-angle offsets, so a nod reads as "yes!" whatever direction the robot faces and
the breathing never fights the solver; the motion filter smooths both.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence

import numpy as np
import numpy.typing as npt

from avantsatie.config import BreathingConfig, NodConfig
from avantsatie.messages import Expression
from avantsatie.robot.arrays import Floats

logger = logging.getLogger(__name__)

FloatArray = npt.NDArray[np.float64]
ExpressionMix = Mapping[Expression, float]


def smoothstep(u: float) -> float:
    """0 → 1 with zero slope at both ends (u clamped to [0, 1])."""
    u = min(1.0, max(0.0, u))
    return u * u * (3.0 - 2.0 * u)


def pure(expression: Expression) -> dict[Expression, float]:
    """The mix that is all `expression`."""
    return {e: 1.0 if e is expression else 0.0 for e in Expression}


class ExpressionBlend:
    """Crossfades the expression mix towards the latest expression over `blend_s` (smoothstep).

    A change during a blend starts a new blend from wherever the mix is, so the posture never jumps.
    """

    def __init__(self, blend_s: float, initial: Expression = Expression.NEUTRAL) -> None:
        if not blend_s > 0:
            raise ValueError(f"blend_s is {blend_s!r} (expected a blend time > 0 s)")
        self.blend_s = float(blend_s)
        self.target = initial
        self._from: dict[Expression, float] = pure(initial)
        self._start = -math.inf

    def update(self, expression: Expression, now: float) -> dict[Expression, float]:
        """The mix at `now` when the wanted expression is `expression`."""
        if expression is not self.target:
            self._from = self.mix(now)
            self.target = expression
            self._start = now
        return self.mix(now)

    def mix(self, now: float) -> dict[Expression, float]:
        w = smoothstep((now - self._start) / self.blend_s)
        return {e: (1.0 - w) * self._from[e] + (w if e is self.target else 0.0) for e in Expression}


class Nod:
    """The affirmative nod: keyframed joint offsets, eased (cosine) between keys, added to the posture.

    `follow(nod_seq, now)` starts a nod each time the game's `nod_seq` increases; a nod asked for while
    one plays starts when it ends (at most one waits), so a nod is never cut off mid-way.
    """

    def __init__(self, times_s: Sequence[float], offsets_rad: npt.ArrayLike) -> None:
        times = np.asarray(times_s, dtype=np.float64)
        offsets = np.asarray(offsets_rad, dtype=np.float64)
        if times.ndim != 1 or len(times) < 2 or times[0] != 0.0 or np.any(np.diff(times) <= 0):
            raise ValueError(f"nod key times {times.tolist()} (expected ≥ 2 increasing times from 0)")
        if offsets.ndim != 2 or offsets.shape[0] != len(times):
            raise ValueError(f"nod offsets have shape {offsets.shape} (expected one row per key time)")
        self.times_s = times
        self.offsets_rad = offsets
        self.duration_s = float(times[-1])
        self._start: float | None = None
        self._pending = False
        self._seq = 0

    @classmethod
    def from_config(cls, config: NodConfig) -> Nod:
        return cls(config.times_s, np.radians(np.asarray(config.offsets_deg, dtype=np.float64)))

    def follow(self, nod_seq: int, now: float) -> None:
        """Start a nod if `nod_seq` grew since the last call."""
        if nod_seq > self._seq:
            self.start(now)
        self._seq = max(self._seq, nod_seq)

    def start(self, now: float) -> None:
        if self.playing(now):
            self._pending = True
        else:
            self._start = now

    def playing(self, now: float) -> bool:
        self._advance(now)
        return self._start is not None and 0.0 <= now - self._start < self.duration_s

    def _advance(self, now: float) -> None:
        if self._start is not None and self._pending and now - self._start >= self.duration_s:
            self._start += self.duration_s  # the waiting nod follows on without a gap
            self._pending = False

    def offsets(self, now: float) -> FloatArray:
        """The joint offsets (radians) at `now`: zero when no nod plays."""
        if not self.playing(now):
            return np.zeros(self.offsets_rad.shape[1])
        assert self._start is not None
        t = now - self._start
        k = int(np.searchsorted(self.times_s, t, side="right")) - 1
        u = (t - self.times_s[k]) / (self.times_s[k + 1] - self.times_s[k])
        ease = 0.5 * (1.0 - math.cos(math.pi * u))
        return self.offsets_rad[k] + ease * (self.offsets_rad[k + 1] - self.offsets_rad[k])


def parallel_pairs(axes: Sequence[Sequence[float]]) -> list[tuple[int, int]]:
    """Neighbouring joints with the same local axis: their turns add up, so one can take over the other's."""
    pairs = []
    for k in range(len(axes) - 1):
        a, b = np.asarray(axes[k], dtype=np.float64), np.asarray(axes[k + 1], dtype=np.float64)
        if float(np.dot(a, b)) > 0.9999 * float(np.linalg.norm(a) * np.linalg.norm(b)):
            pairs.append((k, k + 1))
    return pairs


def add_within_limits(
    posture_rad: npt.ArrayLike,
    offsets_rad: npt.ArrayLike,
    min_rad: npt.ArrayLike,
    max_rad: npt.ArrayLike,
    pairs: Sequence[tuple[int, int]] = (),
) -> FloatArray:
    """`posture + offsets` inside the limits; what a limit cuts off a joint goes to its parallel neighbour,
    so a nod keeps its size when one pitch joint is already near its end (e.g. a curled Cold neck).

    In plain floats (every controller tick, on a handful of joints), with np.clip's arithmetic.
    """
    lo = np.asarray(min_rad, dtype=np.float64).tolist()
    hi = np.asarray(max_rad, dtype=np.float64).tolist()
    posture = np.asarray(posture_rad, dtype=np.float64).tolist()
    offsets = np.asarray(offsets_rad, dtype=np.float64).tolist()
    want = [p + o for p, o in zip(posture, offsets, strict=True)]
    out = [_clip(w, a, b) for w, a, b in zip(want, lo, hi, strict=True)]
    cut = [w - o for w, o in zip(want, out, strict=True)]
    for a, b in pairs:
        out[b] += cut[a]
        out[a] += cut[b]
    return np.array([_clip(x, a, b) for x, a, b in zip(out, lo, hi, strict=True)])


def _clip(x: float, lo: float, hi: float) -> float:
    """`np.clip` of one float: max with `lo`, then min with `hi`; NaN stays NaN."""
    if x != x:  # NaN
        return x
    x = x if x > lo else lo
    return x if x < hi else hi


class Breathing:
    """Animacy: per joint, the sum of two slow incommensurate sinusoids with seeded random phases.

    Each sinusoid has half the joint's amplitude, so a joint sways by at most its amplitude.
    """

    def __init__(
        self,
        amplitudes_rad: Floats,
        frequencies_hz: Sequence[float],
        seed: int,
        enabled: bool = True,
    ) -> None:
        self.amplitudes_rad = np.asarray(amplitudes_rad, dtype=np.float64)
        self.omegas = 2.0 * math.pi * np.asarray(frequencies_hz, dtype=np.float64)
        if len(self.omegas) < 1:
            raise ValueError("breathing has no frequencies (expected at least one, in Hz)")
        rng = np.random.default_rng(seed)
        self.phases = rng.uniform(0.0, 2.0 * math.pi, size=(len(self.amplitudes_rad), len(self.omegas)))
        self.enabled = enabled
        self._amplitudes: list[float] = self.amplitudes_rad.tolist()
        self._omegas: list[float] = self.omegas.tolist()
        self._phases: list[list[float]] = self.phases.tolist()

    @classmethod
    def from_config(cls, config: BreathingConfig) -> Breathing:
        return cls(np.radians(config.amplitudes_deg), config.frequencies_hz, config.seed, config.enabled)

    def offsets(self, now: float) -> FloatArray:
        if not self.enabled:
            return np.zeros(len(self.amplitudes_rad))
        # Plain floats, every controller tick: per joint, sin(ω·t + φ) summed in order, as NumPy sums a row.
        count = len(self._omegas)
        offsets = []
        for amplitude, phases in zip(self._amplitudes, self._phases, strict=True):
            terms = [math.sin(omega * now + phase) for omega, phase in zip(self._omegas, phases, strict=True)]
            wave = terms[0]
            for term in terms[1:]:
                wave += term
            offsets.append(amplitude * wave / count)
        return np.array(offsets)
