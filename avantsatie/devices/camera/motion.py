"""What moves in the camera's view: people walking, from the difference between two frames.

A frontal-face detector loses a player who turns sideways to walk to the next key, and one who looks
down at it; the camera still sees the body move. `MotionCue.update(frame, t)` differences the frame
with the one `GAP_S` before it (grey, at a quarter of the size), keeps the pixels that changed by
more than `THRESHOLD` grey levels (sensor noise is a few), joins them into blobs and returns each
blob's horizontal bearing from the lens (`BodyMotion`), largest first. Only direction: how far away
the body is cannot be told from a blob, so the player estimate keeps the depth it last knew.

A body standing still does not show. The room's light (the projector's screens) and the camera's exposure
change every pixel by the same factor: the earlier frame is scaled by that factor first (the median ratio
of the two frames; pixels at the sensor's ends, which cannot follow it, are left out), so a light step is
no walker; when more than `MAX_CHANGED_SHARE` of the frame still changed at once, nothing is reported.
Other people walking are blobs too. Those whose feet the lens sees on the floor beyond `max_range_m` (the
spectators behind the piano; a player near enough to be on it has their feet below the frame or nearer)
are left out; of the rest the player estimate takes the one nearest to where its player was.
"""

from __future__ import annotations

import math
from collections import deque

import cv2
import numpy as np

from avantsatie.devices.camera.model import CameraModel
from avantsatie.messages import BodyMotion, Vec3

SCALE = 0.25  # frames are compared at this fraction of their size (a body is still ~40 px wide)
GAP_S = 0.066  # … with the frame this long before (two frames at 30 fps: a walker moves ~6 cm)
THRESHOLD = 12  # grey levels: a change this large is not sensor noise (σ ≈ 3 per frame)
MIN_AREA_PX = 200  # blobs smaller than this (at SCALE) are noise or a hand, not a body
MAX_CHANGED_SHARE = 0.25  # more of the frame than this changed at once: the light, not a walker
MAX_BLOBS = 4
LIT_GREY = (16, 240)  # pixels darker or brighter than this (in either frame) do not follow a change of light
BOTTOM_EDGE_PX = 2  # a blob reaching this close to the frame's bottom (at SCALE) has its feet below it
_OPEN = np.ones((2, 2), np.uint8)
# A walker changes only along its outline (the edges move; a plain shirt's middle looks the same), so
# the changed pixels are joined across about a body's width (25 px at SCALE: 0.35 m at 3 m).
_JOIN = cv2.getStructuringElement(cv2.MORPH_RECT, (25, 15))


class MotionCue:
    """Bearings of the moving blobs in a stream of frames; `update` once per frame, in frame order."""

    def __init__(self, camera: CameraModel, max_range_m: float = math.inf) -> None:
        self.camera = camera
        self.max_range_m = max_range_m
        self._frames: deque[tuple[float, np.ndarray]] = deque()
        fx, _, fz = (float(a) for a in camera.rotation[2])  # the lens's forward axis, levelled
        n = float(np.hypot(fx, fz))
        self.forward: Vec3 = (fx / n, 0.0, fz / n)

    def update(self, frame_bgr: np.ndarray, t: float) -> BodyMotion | None:
        """The moving blobs between the frame `GAP_S` ago and this one (taken at game time `t`); None
        until there is an earlier frame, or when nothing (or too much) moved."""
        grey = cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2GRAY)
        return self.update_grey(cv2.resize(grey, None, fx=SCALE, fy=SCALE, interpolation=cv2.INTER_AREA), t)

    def update_grey(self, small: np.ndarray, t: float) -> BodyMotion | None:
        """`update` on the frame already grey and at SCALE."""
        earlier: tuple[float, np.ndarray] | None = None
        while self._frames and self._frames[0][0] <= t - GAP_S + 1e-6:
            earlier = self._frames.popleft()
        self._frames.append((t, small))
        if earlier is None:
            return None
        self._frames.appendleft(earlier)  # kept until a later frame is old enough to replace it
        t0, before = earlier
        lit = cv2.bitwise_and(cv2.inRange(before, *LIT_GREY), cv2.inRange(small, *LIT_GREY))
        gain = _light_gain(before, small, lit)
        if abs(gain - 1.0) > 0.01:
            before = cv2.convertScaleAbs(before, alpha=gain)
        changed = cv2.threshold(cv2.absdiff(before, small), THRESHOLD, 255, cv2.THRESH_BINARY)[1]
        changed = cv2.bitwise_and(changed, lit)
        if cv2.countNonZero(changed) > MAX_CHANGED_SHARE * changed.size:
            return None
        mask = cv2.morphologyEx(cv2.morphologyEx(changed, cv2.MORPH_OPEN, _OPEN), cv2.MORPH_CLOSE, _JOIN)
        count, _, stats, _ = cv2.connectedComponentsWithStats(mask)
        bottom_px = small.shape[0] - BOTTOM_EDGE_PX
        blobs = sorted(
            (
                stats[i]
                for i in range(1, count)
                if stats[i][cv2.CC_STAT_AREA] >= MIN_AREA_PX and not self._beyond_range(stats[i], bottom_px)
            ),
            key=lambda s: -int(s[cv2.CC_STAT_AREA]),
        )[:MAX_BLOBS]
        if not blobs:
            return None
        u = np.array([(b[cv2.CC_STAT_LEFT] + b[cv2.CC_STAT_WIDTH] / 2) / SCALE for b in blobs])
        v = np.array([(b[cv2.CC_STAT_TOP] + b[cv2.CC_STAT_HEIGHT] / 2) / SCALE for b in blobs])
        bearings = []
        for ray in self.camera.rays(u, v):
            n = float(np.hypot(ray[0], ray[2]))
            bearings.append((float(ray[0]) / n, 0.0, float(ray[2]) / n))
        return BodyMotion(self.camera.position_m, self.forward, tuple(bearings), (t0 + t) / 2)

    def _beyond_range(self, blob: np.ndarray, bottom_px: int) -> bool:
        """Whether the blob's lowest point, taken as feet on the floor, is farther than `max_range_m`
        (along the floor); a blob reaching the frame's bottom has its feet below it: near."""
        low = int(blob[cv2.CC_STAT_TOP] + blob[cv2.CC_STAT_HEIGHT])
        if low >= bottom_px or math.isinf(self.max_range_m):
            return False
        u = (blob[cv2.CC_STAT_LEFT] + blob[cv2.CC_STAT_WIDTH] / 2) / SCALE
        ray = self.camera.rays(np.array([u]), np.array([low / SCALE]))[0]
        if ray[1] >= 0:
            return True  # its lowest point at or above the lens's height: no feet on the floor in view
        height_m = float(self.camera.position_m[1])
        return height_m / -float(ray[1]) * float(np.hypot(ray[0], ray[2])) > self.max_range_m


def _light_gain(before: np.ndarray, now: np.ndarray, lit: np.ndarray) -> float:
    """The factor the light changed every pixel by, from `before` to `now`: the median ratio of the pixels
    that can show it (a walker changes a minority of them)."""
    picked = lit > 0
    if int(np.count_nonzero(picked)) < 100:
        return 1.0
    return float(np.median(now[picked].astype(np.float32) / before[picked].astype(np.float32)))
