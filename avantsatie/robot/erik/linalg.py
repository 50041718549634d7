"""The slide's small linear algebra: a least-squares step under the linearised orientation, with bounds.

J is 3 × N, its columns the joints' world axes (J Δ = the rotation vector still to make). The step
minimises a diagonal quadratic subject to J Δ = turn, in closed form through J's 3 × 3 system; an
active set holds the joints that a step would take past a bound.
"""

from __future__ import annotations

from avantsatie.robot.rotations import Vec3

_SINGULAR = 1e-12
_TINY_STEP = 1e-12


def active_set_step(
    diagonal: list[float],
    pull: list[float],
    axes: list[Vec3],
    turn: Vec3,
    room: tuple[list[float], list[float]],
) -> list[float] | None:
    """`constrained_step` with every joint's turn kept within its room (room_lo ≤ Δ_k ≤ room_hi).

    Joints with no room on a side start held there (freed again if the step pulls them inwards), a
    joint the step would take past its bound is held at it, and the rest are solved again; when the
    joints left free cannot meet the orientation, the last step inside the bounds. None if the
    orientation cannot be met at all.
    """
    room_lo, room_hi = room
    n = len(axes)
    held: list[float | None] = [None] * n
    side = [0] * n  # −1/+1: held on the lower/upper bound it sat on
    for k in range(n):
        if room_lo[k] >= -_TINY_STEP:
            held[k], side[k] = 0.0, -1
        elif room_hi[k] <= _TINY_STEP:
            held[k], side[k] = 0.0, 1
    step: list[float] | None = None
    for _ in range(2 * n):
        solved = constrained_step(diagonal, pull, axes, turn, held)
        if solved is None:
            if step is None:
                return None
            # the joints left free cannot meet the orientation: the last step, inside the bounds
            return [
                min(max(t, min(lo, 0.0)), max(hi, 0.0))
                for t, lo, hi in zip(step, room_lo, room_hi, strict=True)
            ]
        step, multipliers = solved
        if not _update_held(step, multipliers, pull, axes, room, held, side):
            break
    return step


def _update_held(
    step: list[float],
    multipliers: Vec3,
    pull: list[float],
    axes: list[Vec3],
    room: tuple[list[float], list[float]],
    held: list[float | None],
    side: list[int],
) -> bool:
    """Hold the free joints `step` takes past a bound, free the held ones it pulls inwards; True if any."""
    l0, l1, l2 = multipliers
    changed = False
    for k, turn_k in enumerate(step):
        if held[k] is None:
            lo, hi = room[0][k], room[1][k]
            if turn_k < lo - _TINY_STEP or turn_k > hi + _TINY_STEP:
                held[k] = min(max(turn_k, min(lo, 0.0)), max(hi, 0.0))
                changed = True
        elif side[k]:
            x, y, z = axes[k]
            if side[k] * (pull[k] + x * l0 + y * l1 + z * l2) < 0.0:  # it pulls away from the bound
                held[k], side[k] = None, 0
                changed = True
    return changed


def constrained_step(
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
