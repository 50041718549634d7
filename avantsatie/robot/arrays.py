"""Joint vectors as the robot code passes them: numpy arrays in the hot paths, plain sequences at the edges
(config, tests). `Floats` accepts either, so a signature says what it reads, not how it is stored."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeAlias

import numpy as np
import numpy.typing as npt

FloatArray: TypeAlias = npt.NDArray[np.float64]
Floats: TypeAlias = Sequence[float] | npt.NDArray[np.floating]
