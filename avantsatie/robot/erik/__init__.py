"""ERIK-style expressive IK: aim an expressive posture, keep its shape, stay inside the joint limits.

Given an expressive posture (joint angles) and where to look, `Erik(chain).solve(posture, target)`
returns joint angles that look there, keep the posture's shape as well as they can and stay inside
the limits, on any serial chain of 1-DoF revolute joints (`Chain`, from config or from a URDF).
After Ribeiro & Paiva, "Expressive Inverse Kinematics Solving in Real-time for Virtual and Robotic
Interactive Characters" (arXiv:1909.13875, 2019): ERIK's error function (Eq. 19–22), joint limit
model, BWCD, extensions and CCD trick around a shape-aware descent (not the paper's Alg. 3; what
each phase is for, and what switching it off costs, is in docs/robot.md).

Targets: a unit quaternion (w, x, y, z) asks the effector's frame to take that orientation; a
3-vector asks only that its direction (the last segment, the face's forward) point along it, the
roll left free. Errors: orientation Z = √(1 − cos(gap/2)); posture, per swing joint i, a^i·|d_Ψ − d_Θ|
with d = (1 − cos bend)/2 and the bend between the joint's unit pointing axis and its parent's,
normalised by Σ a^i; `error` = w_O·orientation + w_P·posture.

Modules: `parameters` (the hyperparameters, the answer), `model` (the chain's data, targets, the
error function), `limits` (SafeAngle, SafeTwist), `aim` and `search` (warp, settle, BWCD, CCD),
`slide` and `linalg` (full orientations: the slide and the polish), `solver` (the front end).
"""

from avantsatie.robot.erik.parameters import ErikParameters, Solution
from avantsatie.robot.erik.solver import Erik

__all__ = ["Erik", "ErikParameters", "Solution"]
