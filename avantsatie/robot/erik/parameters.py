"""ERIK's hyperparameters (one list: `[robot.erik]` in config.toml validates into it) and its answer."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field, ValidationError

FloatArray = npt.NDArray[np.float64]
Count = Annotated[int, Field(strict=True, ge=1, le=200)]


class ErikParameters(BaseModel):
    """ERIK's hyperparameters Λ and extensions Ξ (arXiv:1909.13875, §3.6 and §3.9); read-only.

    threshold: Threshold_ε; a solution whose combined error is at most this ends the search.
    orientation_weight, posture_weight: w_O and w_P of the combined error (Eq. 19).
    max_ccd_iterations: MaxCCDIterations, the sweeps of BWCD and of CCD.
    ccd_precision: BWCD/CCD stop when (1 − cos φ)/2 of the aim error φ is at most this: 1e-7 (0.036°;
        the paper gives no value, docs/robot.md says why this one).
    error_aggravation: a of the posture error (weight a^i for joint i; 1 = uniform).
    symmetric_endpoint: Ξ_SymmetricEndpoint, the effector turned by π about its axis counts as no error.
    avoid_edges, edge_margin_deg: Ξ_AvoidEdges, every written angle kept this far inside the limits.
        Off by default: it keeps the aim from targets that need a joint at its limit (docs/robot.md);
        the game's config turns it on, so no servo goal sits on its limit.
    ccd_trick: on a miss, CCD from the solution, the zero pose and a dozen spread poses.
    shape_aware: the warp and the settle take the joint buying the most aim per posture error first
        (off: the paper's BWCD alone, root to tip).
    polish: for a quaternion target, the slide and the polish along the self-motion (off: the search alone).
    branches: when the answer changes the posture a lot (a direction target's by more than 0.02, the
        slide's by more than 0.1), the search or the slide again from the posture with its swing joints
        bent the other way (the same bends, other aims).
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    threshold: Annotated[float, Field(gt=0)] = 0.04
    orientation_weight: Annotated[float, Field(ge=0)] = 1.0
    posture_weight: Annotated[float, Field(ge=0)] = 0.2
    max_ccd_iterations: Count = 10
    ccd_precision: Annotated[float, Field(gt=0, le=1)] = 1e-7
    error_aggravation: Annotated[float, Field(gt=0)] = 1.5
    symmetric_endpoint: bool = False
    avoid_edges: bool = False
    edge_margin_deg: Annotated[float, Field(ge=0, le=10)] = 1.15
    ccd_trick: bool = True
    shape_aware: bool = True
    polish: bool = True
    branches: bool = True

    @classmethod
    def of(cls, **values: object) -> ErikParameters:
        """The parameters from keyword arguments, or a one-line ValueError naming the first bad one."""
        unknown = sorted(set(values) - set(cls.model_fields))
        if unknown:
            raise ValueError(
                f"unknown hyperparameter {unknown[0]!r} (expected one of {sorted(cls.model_fields)})"
            )
        try:
            return cls.model_validate(values)
        except ValidationError as error:
            first = error.errors()[0]
            name = ".".join(str(part) for part in first["loc"])
            raise ValueError(f"{name} is {first['input']!r} (expected: {first['msg'].lower()})") from None


@dataclass(frozen=True, slots=True)
class Solution:
    """One solution: joint angles inside the limits and the error terms of ERIK's Eq. 19–22.

    `error` = w_O·orientation_error + w_P·posture_error; `converged` is `error <= threshold`;
    `iterations` counts the candidate solutions the solver scored before it stopped (1: the first
    was good enough).
    """

    angles_rad: FloatArray
    orientation_error: float
    posture_error: float
    error: float
    iterations: int
    converged: bool


def aim_angle_rad(ccd_precision: float) -> float:
    """The aim error φ at which (1 − cos φ)/2 equals `ccd_precision`."""
    return 2.0 * math.asin(math.sqrt(min(1.0, ccd_precision)))
