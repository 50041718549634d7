"""Face tracking: which face the robot follows, where it is in the robot frame, and the task that runs it.

The pure core is `FaceTracker.update(faces, t)`: choose the largest face (the nearest: the player stands
on the piano, spectators behind it; a face beyond `player_max_distance_m` is never taken, nor one markedly
deeper in the view than the player followed lately, `FARTHER_SHARE`: someone behind them while the
player looks down at the keys), then stick to
the one nearest to where the followed face was — unless another face is markedly nearer the lens
(`SWITCH_NEARER_M`): that is the player, and the followed one someone else taken while the player's face
was unseen; turn its box into a 3D point (camera pose and field of
view, distance from the face's width); smooth it with a One Euro filter; hold it through short
losses and report it lost after `lost_timeout_s`. `run_face_tracking` is the thin asyncio shell:
one frame per 1/fps game seconds, grabbed, detected and tracked in a worker thread; the same frames
also show which bodies move (`MotionCue`), for a player whose face the detector cannot see.
"""

from __future__ import annotations

import asyncio
import logging
import math
import statistics
from collections import deque
from collections.abc import Callable, Sequence

import cv2
import numpy as np

from avantsatie.clock import Clock, ticks
from avantsatie.config import CameraConfig
from avantsatie.devices.camera.faces import NEAR_SEARCH_MARGIN, Face, FaceDetector
from avantsatie.devices.camera.feed import frame_period_s
from avantsatie.devices.camera.mode import CameraMode
from avantsatie.devices.camera.model import CameraModel, FrameSource
from avantsatie.devices.camera.motion import MotionCue
from avantsatie.messages import BodyMotion, FaceTarget, Vec3

logger = logging.getLogger(__name__)

GATE_M = 0.5  # a face this far from the followed one (plus how far a person can walk since) is someone else
SWITCH_NEARER_M = 0.8  # a face this much nearer the lens than the followed one is the player's
# A face this much deeper in the view (its distance along the lens's axis, which walking along the piano
# hardly changes; as a share: the distance from a face's width is ~10 % off frame to frame, 15 % long on a
# face pitched away) than the player is someone behind them, not the player looking up again. The
# player's depth is the median of the faces followed in the last PLAYER_MEMORY_S: a false detection, or a
# spectator taken for a while, moves it little. After that long unseen, a new player may stand anywhere.
FARTHER_SHARE = 0.2
PLAYER_MEMORY_S = 10.0
NEARER_CHECK_FRAMES = 15  # while following, the whole frame is searched this often for a nearer face (2×/s)
# With no face where one was (the room empty, or the player looking down at the keys), the whole frame is
# searched on every third frame only (10 times a second at 30 fps): one search costs as much as ~8 around
# a face (docs/benchmarks.md), and on every frame it took a whole core in an empty room. A newcomer is
# found within three frames; a face that comes back near where it was, at the next frame.
FULL_SEARCH_FRAMES = 3
MAX_WALK_M_S = 2.5  # the fastest a player moves, for that gate
# The distance comes from the median box width of the last few frames: the cascade now and then
# boxes a face 15 % small for one frame (clutter behind it), which would throw it 0.4 m back.
WIDTH_MEDIAN_FRAMES = 3
# Around the followed face the detector searches a face width, plus as far as a walking player gets
# since it was last seen (frames are sparse when the CPU lags or the clock runs fast), up to a limit
# beyond which searching the whole frame costs about the same.
SEARCH_WALK_M_S = 1.5
MAX_SEARCH_REACH = 4.0


class OneEuroFilter:
    """The One Euro filter (Casiez, Roussel & Vogel, CHI 2012) on a vector, with timestamps.

    A low-pass filter whose cutoff rises with speed: `min_cutoff_hz` when still (no jitter), plus
    `beta` per unit of speed (m/s for positions), so a moving face is followed with little lag.
    """

    def __init__(self, min_cutoff_hz: float, beta: float, derivative_cutoff_hz: float = 1.0) -> None:
        if not min_cutoff_hz > 0 or not derivative_cutoff_hz > 0:
            raise ValueError(f"cutoffs must be > 0 Hz, got {min_cutoff_hz} and {derivative_cutoff_hz}")
        if beta < 0:
            raise ValueError(f"beta must be ≥ 0, got {beta}")
        self.min_cutoff_hz = min_cutoff_hz
        self.beta = beta
        self.derivative_cutoff_hz = derivative_cutoff_hz
        self.reset()

    def reset(self) -> None:
        self._value: np.ndarray | None = None
        self._speed = np.zeros(0)
        self._t = 0.0

    def __call__(self, t: float, value: Sequence[float] | np.ndarray) -> np.ndarray:
        x = np.asarray(value, dtype=float)
        if self._value is None:
            self._value, self._speed, self._t = x.copy(), np.zeros_like(x), t
            return x.copy()
        dt = t - self._t
        if dt <= 0:  # a second sample at the same instant carries no new timing: keep the estimate
            return self._value.copy()
        derivative = (x - self._value) / dt
        self._speed = self._speed + _smoothing(self.derivative_cutoff_hz, dt) * (derivative - self._speed)
        cutoff_hz = self.min_cutoff_hz + self.beta * float(np.linalg.norm(self._speed))
        self._value = self._value + _smoothing(cutoff_hz, dt) * (x - self._value)
        self._t = t
        return self._value.copy()


def _smoothing(cutoff_hz: float, dt: float) -> float:
    """The exponential smoothing factor of a first-order low-pass at `cutoff_hz`, for a step of `dt`."""
    tau = 1.0 / (2.0 * math.pi * cutoff_hz)
    return 1.0 / (1.0 + tau / dt)


class FaceTracker:
    """Follows one face through a stream of detections; `update` once per frame, in frame order."""

    def __init__(
        self,
        camera: CameraModel,
        *,
        face_width_m: float,
        lost_timeout_s: float,
        min_cutoff_hz: float,
        beta: float,
        max_range_m: float = math.inf,
    ) -> None:
        if not face_width_m > 0:
            raise ValueError(f"face width {face_width_m} m is not positive (expected about 0.15 m)")
        if not lost_timeout_s > 0:
            raise ValueError(f"lost timeout {lost_timeout_s} s is not positive (expected e.g. 1.5 s)")
        self.camera = camera
        self.face_width_m = face_width_m
        self.lost_timeout_s = lost_timeout_s
        self.max_range_m = max_range_m
        self._filter = OneEuroFilter(min_cutoff_hz, beta)
        self._widths: deque[float] = deque(maxlen=WIDTH_MEDIAN_FRAMES)
        self.tracked: Face | None = None  # the followed face's box when last seen; None when following no one
        self._measured: np.ndarray | None = None  # its unfiltered position when last seen
        self.seen_t = 0.0  # when the followed face was last seen
        self._depths: deque[tuple[float, float]] = deque()  # (t, depth) of the faces followed lately

        self._estimate: Vec3 | None = None  # filtered position: what is published

    @classmethod
    def from_config(cls, config: CameraConfig, camera: CameraModel | None = None) -> FaceTracker:
        return cls(
            camera or CameraModel.from_config(config),
            face_width_m=config.face_width_m,
            lost_timeout_s=config.lost_timeout_s,
            min_cutoff_hz=config.filter_min_cutoff_hz,
            beta=config.filter_beta,
            max_range_m=config.player_max_distance_m,
        )

    def locate(self, face: Face) -> np.ndarray:
        """The point between the face's eyes in the robot frame."""
        u, v = face.eyes_px
        return np.array(self.camera.locate(u, v, face.w, self.face_width_m))

    def update(self, faces: Sequence[Face], t: float) -> FaceTarget | None:
        """The followed face after a frame taken at game time `t` with these detections.

        None until a face has been seen at all; afterwards a FaceTarget every frame: the filtered
        position while seen, the last one held while unseen up to the timeout, then `visible` False.
        """
        points = [self.locate(face) for face in faces]
        while self._depths and self._depths[0][0] < t - PLAYER_MEMORY_S:
            self._depths.popleft()
        player_depth = statistics.median(d for _, d in self._depths) if self._depths else None
        near = [
            i
            for i, (r, p) in enumerate(zip(self._ranges(points), points, strict=True))
            if r <= self.max_range_m  # not behind the piano
            and (player_depth is None or self._depth(p) <= player_depth * (1.0 + FARTHER_SHARE))  # nor them
        ]
        faces, points = [faces[i] for i in near], [points[i] for i in near]
        if self.tracked is not None and self._measured is not None and self._estimate is not None:
            gate_m = GATE_M + MAX_WALK_M_S * (t - self.seen_t)
            distances = [float(np.linalg.norm(p - self._measured)) for p in points]
            nearest = int(np.argmin(distances)) if distances else -1
            ranges = self._ranges(points)
            followed_range = float(np.linalg.norm(self._measured - np.asarray(self.camera.position_m)))
            closest = int(np.argmin(ranges)) if ranges else -1
            if closest >= 0 and ranges[closest] < followed_range - SWITCH_NEARER_M:
                logger.info("face: switching to one %.1f m nearer the lens", followed_range - ranges[closest])
                self._filter.reset()
                self._widths.clear()
                return self._follow(faces[closest], points[closest], t)
            if nearest >= 0 and distances[nearest] <= gate_m:
                return self._follow(faces[nearest], points[nearest], t)
            if t - self.seen_t <= self.lost_timeout_s:
                return FaceTarget(self._estimate, t, visible=True)  # a short loss: hold
            logger.info("face lost: unseen for %.1f s", t - self.seen_t)
            self.tracked, self._measured = None, None
        if faces:
            largest = max(range(len(faces)), key=lambda i: faces[i].area_px2)
            self._filter.reset()
            self._widths.clear()
            target = self._follow(faces[largest], points[largest], t)
            logger.info("face found at (%.2f, %.2f, %.2f) m", *target.position_m)
            return target
        if self._estimate is None:
            return None
        return FaceTarget(self._estimate, t, visible=False)

    def _ranges(self, points: Sequence[np.ndarray]) -> list[float]:
        origin = np.asarray(self.camera.position_m)
        return [float(np.linalg.norm(p - origin)) for p in points]

    def _depth(self, point: np.ndarray) -> float:
        """How far in front of the lens, along its axis."""
        return float(np.dot(point - np.asarray(self.camera.position_m), self.camera.rotation[2]))

    def _follow(self, face: Face, point: np.ndarray, t: float) -> FaceTarget:
        self.tracked, self._measured, self.seen_t = face, point, t
        self._widths.append(face.w)
        u, v = face.eyes_px
        steady = self.camera.locate(u, v, statistics.median(self._widths), self.face_width_m)
        self._depths.append((t, self._depth(np.asarray(steady))))
        x, y, z = self._filter(t, steady)
        self._estimate = (float(x), float(y), float(z))
        return FaceTarget(self._estimate, t, visible=True)


NO_FRAMES_S = 1.0  # game seconds without a frame before the camera is reported down


class CameraState:
    """Whether the camera delivers: down after `NO_FRAMES_S` without a frame, up at the next one."""

    def __init__(self, on_status: Callable[[bool, str], None] | None) -> None:
        self.on_status = on_status
        self.connected: bool | None = None
        self._last_frame_t: float | None = None

    def frame(self, got: bool, t: float, mode: object = None) -> None:
        if got:
            self._last_frame_t = t
            if self.connected is not True:
                self._say(
                    True, f"camera: {mode.describe()}" if isinstance(mode, CameraMode) else "camera: frames"
                )
            return
        since = self._last_frame_t
        if self.connected is not False and (since is None or t - since > NO_FRAMES_S):
            self._say(False, f"camera: no frame for {NO_FRAMES_S:.0f} s (unplugged, or the wrong device)")
            self._last_frame_t = t if since is None else since

    def _say(self, connected: bool, detail: str) -> None:
        self.connected = connected
        (logger.info if connected else logger.warning)("%s", detail)
        if self.on_status is not None:
            self.on_status(connected, detail)


class FaceTracking:
    """One frame's work, done in the worker thread: grab, detect, track; and what moved (`moving`).

    While a face is followed the detector looks only around it (cheap); the whole frame is
    searched when there is none, or when it was not found where it was, on every
    `FULL_SEARCH_FRAMES`-th frame.
    """

    def __init__(self, config: CameraConfig) -> None:
        # OpenCV on one thread (process-wide): the tracking is one worker thread's work and keeps to one
        # core, leaving the others to the loop and the recorder; OpenCV's own threads cost 20 % more CPU
        # per search (73 against 60 ms of CPU a whole-frame search, timed by hand here) for a quicker answer.
        cv2.setNumThreads(1)
        self.config = config
        self.camera = CameraModel.from_config(config)
        self.detector = FaceDetector(config.detect_scale)
        self.tracker = FaceTracker.from_config(config, self.camera)
        self.motion = MotionCue(self.camera, config.player_max_distance_m)
        self.moving: BodyMotion | None = None  # the bodies that moved in the last frame
        self.frames = 0
        self.full_searches = 0  # whole-frame searches because the followed face was not where it was
        self._full_search_frame = -FULL_SEARCH_FRAMES  # the frame of the last whole-frame search
        self.nearer_checks = 0  # whole-frame searches for a nearer face (the player, among spectators)
        self.on_frame: Callable[[np.ndarray, float], None] | None = None  # a tap: each grabbed frame, its t

    def step(self, source: FrameSource, t: float) -> FaceTarget | None:
        """Grab a frame from `source` (it is taken to show game time `t`) and track it."""
        frame = source.grab()
        if frame is None:  # camera gone or reconnecting: the face goes unseen
            self.moving = None
            return self.tracker.update([], t)
        if self.on_frame is not None:
            self.on_frame(frame, t)
        return self.track(frame, t)

    def track(self, frame: np.ndarray, t: float) -> FaceTarget | None:
        """Detect the faces in one frame and update the tracker with them (and `moving`)."""
        height, width = frame.shape[:2]
        if (width, height) != (self.camera.width_px, self.camera.height_px):
            self._model_frames_of(width, height)
        self.frames += 1
        followed = self.tracker.tracked
        faces: list[Face] = []
        if followed is not None and self.frames % NEARER_CHECK_FRAMES == 0:
            self.nearer_checks += 1
            self._full_search_frame = self.frames  # a whole-frame search too: none again on this frame
            faces = self.detector.detect(frame)
        elif followed is not None:
            walked_m = SEARCH_WALK_M_S * max(0.0, t - self.tracker.seen_t)
            reach = min(MAX_SEARCH_REACH, NEAR_SEARCH_MARGIN + walked_m / self.tracker.face_width_m)
            faces = self.detector.detect_near(frame, followed, reach)
        if not faces and self.frames - self._full_search_frame >= FULL_SEARCH_FRAMES:
            self.full_searches += 1
            self._full_search_frame = self.frames
            faces = self.detector.detect(frame)
        self.moving = self.motion.update(frame, t)
        return self.tracker.update(faces, t)

    def _model_frames_of(self, width: int, height: int) -> None:
        """The camera gives frames of another size than configured: model those (the configured pose and
        horizontal field of view, the frame's own size and aspect), never a stretched frame."""
        logger.warning(
            "face tracking: frames are %d×%d, not the configured %d×%d; modelling the camera at %d×%d",
            width, height, self.camera.width_px, self.camera.height_px, width, height,
        )  # fmt: skip
        self.camera = CameraModel.from_config(
            self.config.model_copy(update={"width": width, "height": height})
        )
        self.tracker.camera = self.camera
        self.motion = MotionCue(self.camera, self.config.player_max_distance_m)


async def run_face_tracking(
    config: CameraConfig,
    source: FrameSource,
    clock: Clock,
    publish: Callable[[FaceTarget], None],
    publish_motion: Callable[[BodyMotion], None] | None = None,
    on_status: Callable[[bool, str], None] | None = None,
    on_frame: Callable[[np.ndarray, float], None] | None = None,
) -> None:
    """Track faces from `source` until cancelled, publishing every FaceTarget (a latest-value signal)
    and, to `publish_motion`, the bodies seen moving; `on_frame(frame, t)` sees every frame grabbed
    (in the worker thread: the session recorder, which must not block).

    One frame per `frame_period_s` (1/fps in real time) on absolute deadlines of `clock`; grabbing and
    detection run in a worker thread, so the loop never blocks. When the work takes longer than a
    period (a slow CPU) frames are skipped, never queued. Owns `source`: closes it on exit.
    `on_status(connected, detail)` hears when frames stop for `NO_FRAMES_S` and when they come back.
    """
    tracking = await asyncio.to_thread(FaceTracking, config)  # loading the cascade would stall the loop
    tracking.on_frame = on_frame
    logger.info(
        "face tracking: %d×%d at %.0f fps, detection at scale %.2f (faces from %.0f px)",
        config.width, config.height, config.fps, config.detect_scale, tracking.detector.min_face_px,
    )  # fmt: skip
    try:
        state = CameraState(on_status)
        async for _tick in ticks(clock, frame_period_s(clock, config.fps)):
            frames = tracking.frames
            target = await asyncio.to_thread(tracking.step, source, clock.now())
            state.frame(tracking.frames > frames, clock.now(), getattr(source, "mode", None))
            if target is not None:
                publish(target)
            if publish_motion is not None and tracking.moving is not None:
                publish_motion(tracking.moving)
    finally:
        source.close()
