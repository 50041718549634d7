"""The robot: chain and forward kinematics, ERIK, EBPS, expressions, motion filter, layers, controller.

`Chain`, `Joint`, `Pose`, `Erik` and `Solution` need only NumPy and pydantic (ERIK as a library);
`Expressions` and `classify_expression` read the installation's config, so they load on first use
(config.py itself validates `[robot.erik]` into `ErikParameters`).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from avantsatie.robot.chain import Chain, Joint, Pose
from avantsatie.robot.erik import Erik, ErikParameters, Solution

if TYPE_CHECKING:
    from avantsatie.robot.expressions import Expressions, classify_expression

__all__ = [
    "Chain",
    "Erik",
    "ErikParameters",
    "Expressions",
    "Joint",
    "Pose",
    "Solution",
    "classify_expression",
]

_LAZY = {"Expressions": "avantsatie.robot.expressions", "classify_expression": "avantsatie.robot.expressions"}


def __getattr__(name: str) -> object:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'avantsatie.robot' has no attribute {name!r}")
