"""Faces in webcam frames: OpenCV's Haar frontal-face cascade, run on a downscaled grey frame.

opencv-python-headless < 5 ships the cascade (OpenCV 5 removed it, docs/dependencies.md). Its
smallest face is its 24 × 24 window, so running it on the frame scaled by `scale` is both what
makes it fast and what bounds the faces it can see: at least 24 / scale pixels of the full frame
(30 px at the default 0.8). The whole-frame search goes by octaves: OpenCV's detectMultiScale
steps its window by 2 pixels while the window is under twice its size and by 1 pixel beyond (four
times the work), so each octave searches only sizes up to just under twice the window, and the next
octave runs on a frame scaled down by that much (its smallest size repeats the last one). The
octaves' raw candidate boxes are then grouped together as detectMultiScale groups its own
(`cv2.groupRectangles`, same threshold and tolerance), so a face at an octave's seam keeps its
neighbours: on the configured camera's frames this finds as many faces as one plain search.
Once a face is known, `detect_near` looks again only around it, at the scale that suits its size,
which is many times cheaper than searching the whole frame.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

DEFAULT_CASCADE = "haarcascade_frontalface_default.xml"
# Where the eyes lie in the cascade's box, as a fraction of its height from the top edge (measured on
# skimage's astronaut photograph with OpenCV's eye cascade: eyes 36 px below the top of a 95 px box).
EYE_LINE_FRACTION = 0.38
NEAR_SEARCH_MARGIN = 1.0  # by default detect_near searches this many face widths around the known face
# detect_near scales the region so the known face is about this wide. The cascade's box is not a
# fixed fraction of a face at every size (at 40–60 px it comes out up to 9 % wider than at 30–35 px),
# so searching at one size makes the box, and the distance taken from it, consistent.
NEAR_FACE_PX = 35.0
NEAR_SIZE_RANGE = (0.7, 1.45)  # … and accepts faces from this much smaller to this much larger
DEFAULT_SCALE = 0.8  # whole-frame searches on the frame at 0.8: faces from 24 / 0.8 = 30 px
GROUP_EPS = 0.2  # detectMultiScale's own tolerance for grouping candidate boxes into one face
GROUP_UNITS_PER_PX = (
    8  # groupRectangles takes integer boxes: group in 1/8 px so scaled boxes keep their precision
)


@dataclass(frozen=True, slots=True)
class Face:
    """A face box in full-frame pixels: top-left corner (x, y), width and height (sub-pixel after scaling)."""

    x: float
    y: float
    w: float
    h: float

    @property
    def center_px(self) -> tuple[float, float]:
        return (self.x + self.w / 2.0, self.y + self.h / 2.0)

    @property
    def eyes_px(self) -> tuple[float, float]:
        """The point between the eyes (the gaze target), estimated from the box."""
        return (self.x + self.w / 2.0, self.y + EYE_LINE_FRACTION * self.h)

    @property
    def area_px2(self) -> float:
        return self.w * self.h


class FaceDetector:
    """Finds frontal faces in BGR (or grey) uint8 frames; boxes come back in full-frame pixels.

    `scale` shrinks the frame before the search (0.5 = a quarter of the pixels; the smallest face
    found is 24 / scale px); `min_face_px` and `max_face_px` (full-frame pixels) skip sizes that
    cannot occur, which also saves time.
    """

    def __init__(
        self,
        scale: float = DEFAULT_SCALE,
        *,
        min_face_px: float = 0.0,
        max_face_px: float | None = None,
        scale_factor: float = 1.1,
        min_neighbors: int = 4,
        cascade: str | Path = DEFAULT_CASCADE,
    ) -> None:
        if not 0.0 < scale <= 1.0:
            raise ValueError(f"detection scale {scale} is not in (0, 1] (expected e.g. 0.5 for half size)")
        if not scale_factor > 1.0:
            raise ValueError(f"scale_factor {scale_factor} is not above 1 (expected e.g. 1.1)")
        if min_neighbors < 0:
            raise ValueError(f"min_neighbors {min_neighbors} is negative (expected 0 or more, e.g. 4)")
        path = Path(cascade)
        if not path.is_absolute() and not path.exists():
            path = Path(os.path.join(cv2.data.haarcascades, str(cascade)))  # type: ignore[attr-defined]
        if not path.is_file():
            raise FileNotFoundError(
                f"face cascade {cascade} not found (expected an OpenCV Haar cascade XML,"
                f" e.g. {DEFAULT_CASCADE}, which opencv-python-headless<5 ships)"
            )
        self._cascade = cv2.CascadeClassifier(str(path))
        if self._cascade.empty():
            raise ValueError(f"face cascade {path} could not be loaded (expected an OpenCV Haar cascade XML)")
        window_w, _ = self._cascade.getOriginalWindowSize()
        self.window_px = int(window_w)
        self.scale = scale
        self.scale_factor = scale_factor
        self.min_neighbors = min_neighbors
        self.min_face_px = max(float(min_face_px), self.window_px / scale)
        if max_face_px is not None and max_face_px < self.min_face_px:
            raise ValueError(
                f"max_face_px {max_face_px} is below the smallest face this detector can find,"
                f" {self.min_face_px:.0f} px (expected a larger maximum or a larger scale)"
            )
        self.max_face_px = max_face_px
        # Window sizes per octave: 1, f, f², … while under twice the window (stride 2 in OpenCV).
        levels = 1 + math.floor(math.log(2.0 - 1e-9) / math.log(scale_factor))
        self.octave_span = scale_factor ** (levels - 1)  # the largest size of an octave / its smallest
        self.octave_ratio = self.octave_span if levels > 1 else scale_factor  # frame scale, octave to octave

    def detect(self, frame_bgr: np.ndarray) -> list[Face]:
        """Every face in the frame, largest first."""
        grey = _grey(frame_bgr)
        candidates: list[Face] = []
        scale = self.scale
        while min(grey.shape) * scale >= self.window_px:
            low = self.window_px / scale  # this octave's sizes in full-frame pixels
            high = low * self.octave_span
            if self.max_face_px is not None and low > self.max_face_px:
                break
            if high >= self.min_face_px:
                top = high if self.max_face_px is None else min(high, self.max_face_px)
                lowest = max(low, self.min_face_px)
                candidates += self._search(grey, 0, 0, scale, lowest, top, self.scale_factor, neighbours=0)
            scale /= self.octave_ratio
        return self._group(candidates)

    def _group(self, candidates: list[Face]) -> list[Face]:
        """Faces where at least `min_neighbors` + 1 candidate boxes agree, largest first."""
        if self.min_neighbors == 0:
            return sorted(candidates, key=lambda f: f.area_px2, reverse=True)
        q = GROUP_UNITS_PER_PX
        boxes = [[round(f.x * q), round(f.y * q), round(f.w * q), round(f.h * q)] for f in candidates]
        grouped, _weights = cv2.groupRectangles(boxes, self.min_neighbors, GROUP_EPS)
        faces = [
            Face(bx / q, by / q, bw / q, bh / q) for bx, by, bw, bh in np.asarray(grouped).reshape(-1, 4)
        ]
        return sorted(faces, key=lambda f: f.area_px2, reverse=True)

    def detect_near(self, frame_bgr: np.ndarray, near: Face, reach: float = NEAR_SEARCH_MARGIN) -> list[Face]:
        """Faces of about `near`'s size within `reach` face widths of it, largest first (cheap to run)."""
        if not reach >= 0:
            raise ValueError(f"reach {reach} is negative (expected face widths around the face, e.g. 1.0)")
        grey = _grey(frame_bgr)
        height, width = grey.shape
        margin = reach * near.w * NEAR_SIZE_RANGE[1]
        x0, y0 = max(0, math.floor(near.x - margin)), max(0, math.floor(near.y - margin))
        x1 = min(width, math.ceil(near.x + near.w + margin))
        y1 = min(height, math.ceil(near.y + near.h + margin))
        if x1 - x0 < self.window_px or y1 - y0 < self.window_px:
            return []
        lo, hi = NEAR_SIZE_RANGE
        # The known face at about NEAR_FACE_PX, but never so small that the smallest accepted size
        # drops below the cascade's window.
        scale = min(1.0, max(NEAR_FACE_PX / near.w, self.window_px / (near.w * lo)))
        return self._search(grey[y0:y1, x0:x1], x0, y0, scale, near.w * lo, near.w * hi, 1.05)

    def _search(
        self,
        grey: np.ndarray,
        x0: int,
        y0: int,
        scale: float,
        min_px: float,
        max_px: float | None,
        scale_factor: float,
        neighbours: int | None = None,
    ) -> list[Face]:
        """Faces (or, with `neighbours` 0, raw candidate boxes) in `grey` scaled by `scale`."""
        height, width = grey.shape
        if scale < 1.0:
            size = (max(1, round(width * scale)), max(1, round(height * scale)))
            small = cv2.resize(grey, size, interpolation=cv2.INTER_AREA)
        else:
            small = grey
        sx, sy = small.shape[1] / width, small.shape[0] / height
        min_side = max(self.window_px, math.floor(min_px * sx))
        kwargs: dict[str, Any] = {"minSize": (min_side, min_side)}
        if max_px is not None:
            max_side = max(min_side, math.ceil(max_px * sx))
            kwargs["maxSize"] = (max_side, max_side)
        boxes = self._cascade.detectMultiScale(
            small,
            scaleFactor=scale_factor,
            minNeighbors=self.min_neighbors if neighbours is None else neighbours,
            **kwargs,
        )
        faces = [
            Face(x0 + float(bx) / sx, y0 + float(by) / sy, float(bw) / sx, float(bh) / sy)
            for bx, by, bw, bh in np.asarray(boxes).reshape(-1, 4)
        ]
        return sorted(faces, key=lambda f: f.area_px2, reverse=True)


_FRAME_EXPECTED = "expected a uint8 image: height × width × 3 BGR, or height × width grey"


def _grey(frame: np.ndarray) -> np.ndarray:
    if not isinstance(frame, np.ndarray) or frame.dtype != np.uint8:
        kind = frame.dtype if isinstance(frame, np.ndarray) else type(frame).__name__
        raise ValueError(
            f"frame is {kind} (expected a uint8 image: height × width × 3 BGR, or height × width grey)"
        )
    if frame.ndim == 2:
        return frame
    if frame.ndim == 3 and frame.shape[2] == 3:
        return cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
    raise ValueError(
        f"frame has shape {frame.shape} (expected height × width × 3 BGR, or height × width grey)"
    )
