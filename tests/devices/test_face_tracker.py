"""Face tracking: the One Euro filter, choosing and holding the face, 3D accuracy, and the asyncio task."""

from __future__ import annotations

import asyncio
import logging
import math
import threading
from collections.abc import Callable
from functools import cache

import cv2
import numpy as np
import pytest

from avantsatie.clock import ManualClock
from avantsatie.config import CameraConfig, CameraTwinConfig, load_config
from avantsatie.devices.camera.faces import EYE_LINE_FRACTION, Face
from avantsatie.devices.camera.mode import CameraMode
from avantsatie.devices.camera.model import CameraModel
from avantsatie.devices.camera.sim import SimCamera, TwinDevice
from avantsatie.devices.camera.tracker import (
    CameraState,
    FaceTracker,
    FaceTracking,
    OneEuroFilter,
    run_face_tracking,
)
from avantsatie.messages import FaceTarget, HeadPose

FPS = 30.0
Point = tuple[float, float, float]

# A level camera at face height: faces straight ahead at any range.
LEVEL = CameraConfig(position_m=(0.0, 1.6, 0.0), pitch_deg=0.0)


# --- One Euro filter -------------------------------------------------------------------------


def filter_ramp(beta: float, speed_m_s: float = 0.9, seconds: float = 3.0) -> float:
    """How far behind a point moving at constant speed the filtered estimate ends up."""
    one_euro = OneEuroFilter(1.0, beta)
    out = np.zeros(3)
    t = 0.0
    for i in range(int(seconds * FPS)):
        t = i / FPS
        out = one_euro(t, (speed_m_s * t, 0.0, 0.0))
    return speed_m_s * t - float(out[0])


def filter_jitter(beta: float, sigma_m: float = 0.02) -> float:
    """The filtered estimate's spread on a still point measured with noise of `sigma_m`."""
    rng = np.random.default_rng(1)
    one_euro = OneEuroFilter(1.0, beta)
    outputs = [one_euro(i / FPS, rng.normal(0.0, sigma_m, 3)) for i in range(600)]
    return float(np.std(np.array(outputs[60:])[:, 0]))


def test_filter_passes_the_first_sample_and_holds_a_constant() -> None:
    one_euro = OneEuroFilter(1.0, 0.5)
    assert one_euro(0.0, (1.0, 2.0, 3.0)) == pytest.approx((1.0, 2.0, 3.0))
    for i in range(1, 30):
        assert one_euro(i / FPS, (1.0, 2.0, 3.0)) == pytest.approx((1.0, 2.0, 3.0))


def test_filter_removes_most_jitter_from_a_still_face() -> None:
    assert filter_jitter(0.5) < 0.4 * 0.02


def test_filter_lags_a_walking_face_by_a_few_centimetres_and_beta_shortens_the_lag() -> None:
    with_beta, without = filter_ramp(0.5), filter_ramp(0.0)
    assert 0.0 < with_beta < 0.12
    assert with_beta < 0.75 * without
    assert filter_jitter(0.0) <= filter_jitter(0.5)  # the price: a little more jitter


def test_filter_ignores_a_repeated_timestamp_and_restarts_after_reset() -> None:
    one_euro = OneEuroFilter(1.0, 0.5)
    one_euro(0.0, (0.0, 0.0, 0.0))
    first = one_euro(0.1, (1.0, 0.0, 0.0))
    assert one_euro(0.1, (5.0, 0.0, 0.0)) == pytest.approx(first)
    one_euro.reset()
    assert one_euro(0.2, (5.0, 0.0, 0.0)) == pytest.approx((5.0, 0.0, 0.0))


def test_filter_refuses_bad_parameters() -> None:
    with pytest.raises(ValueError, match="cutoffs must be > 0 Hz"):
        OneEuroFilter(0.0, 0.5)
    with pytest.raises(ValueError, match="beta must be ≥ 0"):
        OneEuroFilter(1.0, -1.0)


# --- Choosing and holding the face (boxes, no images) ------------------------------------------


@cache
def level_camera() -> CameraModel:
    return CameraModel.from_config(LEVEL)


def box_at(point: Point, width_m: float = 0.15) -> Face:
    """The box the detector would draw for a face with its eyes at `point`."""
    camera = level_camera()
    u, v = camera.project(point) or (math.nan, math.nan)
    w = camera.width_px_at(point, width_m)
    return Face(u - w / 2, v - EYE_LINE_FRACTION * w, w, w)


def tracker(lost_timeout_s: float = 1.5, max_range_m: float = math.inf) -> FaceTracker:
    return FaceTracker(
        level_camera(),
        face_width_m=0.15,
        lost_timeout_s=lost_timeout_s,
        min_cutoff_hz=1.0,
        beta=0.5,
        max_range_m=max_range_m,
    )


def test_nothing_is_reported_before_a_face_is_seen() -> None:
    faces = tracker()
    assert faces.update([], 0.0) is None
    assert faces.update([], 1.0) is None


def test_a_face_box_becomes_its_point_in_the_robot_frame() -> None:
    target = tracker().update([box_at((0.4, 1.5, 2.0))], 0.0)
    assert target is not None and target.visible
    assert target.position_m == pytest.approx((0.4, 1.5, 2.0), abs=1e-3)


def test_the_largest_face_is_chosen_then_the_nearest_is_followed() -> None:
    faces = tracker()
    near_big, far_small = (0.3, 1.6, 1.5), (-0.6, 1.6, 3.0)
    first = faces.update([box_at(far_small), box_at(near_big)], 0.0)
    assert first is not None and first.position_m == pytest.approx(near_big, abs=1e-3)
    faces = tracker()
    faces.update([box_at(far_small)], 0.0)  # alone at first: followed
    bigger_newcomer = (0.5, 1.6, 2.5)  # nearer, but not markedly (a spectator's distance is far behind)
    for i in range(1, 10):  # the followed face walks a little; a bigger one stands nearer the camera
        moved = (-0.6 + 0.02 * i, 1.6, 3.0)
        target = faces.update([box_at(bigger_newcomer), box_at(moved)], i / FPS)
        assert target is not None and target.position_m[2] > 2.5
    assert faces.tracked == box_at(moved)


def test_short_losses_are_held_and_long_ones_reported_lost() -> None:
    faces = tracker(lost_timeout_s=1.0)
    seen = faces.update([box_at((0.0, 1.6, 2.0))], 0.0)
    assert seen is not None
    held = faces.update([], 0.9)
    assert held == FaceTarget(seen.position_m, 0.9, visible=True)
    lost = faces.update([], 1.1)
    assert lost == FaceTarget(seen.position_m, 1.1, visible=False)
    assert faces.tracked is None
    assert faces.update([], 2.0) == FaceTarget(seen.position_m, 2.0, visible=False)
    behind = faces.update([box_at((0.5, 1.6, 2.9))], 2.05)  # someone well behind where the player was
    assert behind == FaceTarget(seen.position_m, 2.05, visible=False)
    back = faces.update([box_at((0.5, 1.6, 2.9)), box_at((1.0, 1.6, 2.1))], 2.1)  # walked along the piano
    assert back is not None and back.visible and back.position_m == pytest.approx((1.0, 1.6, 2.1), abs=1e-3)


def test_someone_else_far_away_does_not_take_over_until_the_face_is_lost() -> None:
    """Farther than the followed player could have walked since: someone else, not followed while held."""
    faces = tracker(lost_timeout_s=0.5)
    seen = faces.update([box_at((-1.0, 1.6, 2.0))], 0.0)
    assert seen is not None
    stranger = box_at((1.5, 1.6, 2.0))
    for t in (0.2, 0.45):
        assert faces.update([stranger], t) == FaceTarget(seen.position_m, t, visible=True)
    after = faces.update([stranger], 0.6)
    assert (
        after is not None and after.visible and after.position_m == pytest.approx((1.5, 1.6, 2.0), abs=1e-3)
    )


def test_the_followed_face_is_found_again_after_a_short_loss() -> None:
    faces = tracker(lost_timeout_s=1.0)
    faces.update([box_at((0.0, 1.6, 2.0))], 0.0)
    faces.update([], 0.3)
    again = faces.update([box_at((0.3, 1.6, 2.0)), box_at((-1.5, 1.6, 1.2))], 0.6)  # walked 0.3 m meanwhile
    assert again is not None and again.visible
    assert 0.0 < again.position_m[0] < 0.3  # the same face, filtered: no jump to the bigger stranger


def test_bad_tracker_settings_are_refused() -> None:
    with pytest.raises(ValueError, match="face width 0 m is not positive"):
        FaceTracker(level_camera(), face_width_m=0, lost_timeout_s=1, min_cutoff_hz=1, beta=0)
    with pytest.raises(ValueError, match="lost timeout 0 s is not positive"):
        FaceTracker(level_camera(), face_width_m=0.15, lost_timeout_s=0, min_cutoff_hz=1, beta=0)


# --- Real detector on simulated frames ----------------------------------------------------------


def track_still(config: CameraConfig, point: Point, frames: int = 30) -> FaceTarget | None:
    """A second of a still player (the whole frame is searched ten times in it)."""
    sim = SimCamera(config, lambda: None, seed=3)
    tracking = FaceTracking(config)
    target = None
    for i in range(frames):
        target = tracking.track(sim.render(point), i / FPS) or target
    return target


@pytest.mark.parametrize("range_m", [1.0, 2.0, 3.0])
@pytest.mark.parametrize(("azimuth_deg", "elevation_deg"), [(0.0, 0.0), (-25.0, 8.0), (28.0, -8.0)])
def test_the_3d_estimate_is_within_15_cm_at_1_to_3_m(
    range_m: float, azimuth_deg: float, elevation_deg: float
) -> None:
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    point = (
        range_m * math.sin(az) * math.cos(el),
        1.6 + range_m * math.sin(el),
        range_m * math.cos(az) * math.cos(el),
    )
    target = track_still(LEVEL, point)
    assert target is not None and target.visible
    error_m = float(np.linalg.norm(np.subtract(target.position_m, point)))
    assert error_m < 0.15, f"{error_m:.3f} m off at {point}"


def walk(config: CameraConfig, speed_m_s: float = 0.9) -> tuple[np.ndarray, FaceTracking]:
    """Track a player walking across the piano (x −1.5 → 1.5 m at z 1.7 m); errors against the truth."""
    sim = SimCamera(config, lambda: None, seed=5)
    tracking = FaceTracking(config)
    errors = []
    for i in range(int(3.0 / speed_m_s * FPS)):
        t = i / FPS
        truth = (-1.5 + speed_m_s * t, 1.6, 1.7)
        target = tracking.track(sim.render(truth), t)
        assert target is not None and target.visible, f"lost the face at {truth}"
        errors.append(np.subtract(target.position_m, truth))
    return np.array(errors), tracking


def test_a_walking_player_is_followed_with_little_lag_and_jitter() -> None:
    errors, tracking = walk(load_config().camera)
    settled = errors[10:]
    lag_m = -float(np.mean(settled[:, 0]))  # walking towards +x: the estimate trails behind
    jitter_m = np.std(np.diff(settled, axis=0), axis=0) / math.sqrt(2)  # frame-to-frame wobble
    assert 0.0 < lag_m < 0.15
    assert float(np.median(np.linalg.norm(settled, axis=1))) < 0.15
    assert jitter_m[0] < 0.02 and jitter_m[1] < 0.02 and jitter_m[2] < 0.05
    assert tracking.full_searches <= 3  # after finding the face, only the region around it is searched


def test_with_no_face_in_sight_the_whole_frame_is_searched_every_third_frame_around_it_every_frame() -> None:
    sim = SimCamera(LEVEL, lambda: None, seed=2)
    tracking = FaceTracking(LEVEL)
    frame = 0

    def track(point: Point | None) -> FaceTarget | None:
        nonlocal frame
        target = tracking.track(sim.render(point), frame / FPS)
        frame += 1
        return target

    for _ in range(int(FPS)):  # a second of the empty room: a whole-frame search every third frame
        assert track(None) is None
    assert tracking.full_searches == 10
    player = (0.2, 1.6, 2.0)
    found_after = next(i for i in range(1, 7) if (target := track(player)) is not None and target.visible)
    assert found_after <= 3  # within a search period of walking in
    searches = tracking.full_searches + tracking.nearer_checks
    for _ in range(9):  # the face unseen (looking down) for 0.3 s, then back where it was
        track(None)
    assert 3 <= tracking.full_searches + tracking.nearer_checks - searches <= 4  # not on each of the 9 frames
    back = track(player)
    assert back is not None and back.visible and tracking.tracker.seen_t == (frame - 1) / FPS  # found near it


def test_the_player_is_kept_among_spectators_nearest_first_then_continuity() -> None:
    faces = tracker(lost_timeout_s=0.5, max_range_m=3.0)  # the play area ends 3 m from this lens
    player, spectator = (0.2, 1.6, 1.6), (-1.0, 1.6, 3.6)
    first = faces.update([box_at(spectator), box_at(player)], 0.0)
    assert first is not None and first.position_m == pytest.approx(player, abs=1e-3)  # the nearest
    for i in range(1, 10):  # both walk a little: continuity keeps the player
        t = i / FPS
        target = faces.update([box_at((-1.0 + 0.02 * i, 1.6, 3.6)), box_at((0.2 + 0.01 * i, 1.6, 1.6))], t)
        assert target is not None and target.position_m[2] == pytest.approx(1.6, abs=0.05)
    # the player looks down at the keys (no face) long enough to be lost: the spectator is not taken …
    for i in range(10, 90):
        target = faces.update([box_at(spectator)], i / FPS)
        assert target is not None and target.position_m[2] == pytest.approx(1.6, abs=0.05)
    assert target is not None and not target.visible
    # … and the player's face, when it is back, is the one followed
    target = faces.update([box_at(spectator), box_at(player)], 90 / FPS)
    assert target is not None and target.visible and target.position_m == pytest.approx(player, abs=1e-3)


def test_in_the_twins_room_with_two_spectators_the_player_stays_the_one_tracked() -> None:
    """The simulated camera, two spectators walking behind the piano and the light changing; the player
    looks at the robot, then down at the keys for longer than the face is held (no face to find), then up
    again. Frame by frame (virtual time, fixed seeds) the tracker follows the player or holds or loses
    them — never a spectator, whose faces the detector finds all along."""
    fps = 15.0
    room = load_config().camera.model_copy(
        update={"fps": fps, "sim": CameraTwinConfig(spectators=2, light_swing=0.3)}
    )
    eyes = (0.3, 1.6, 1.6)
    looking: list[HeadPose] = []
    camera = SimCamera(room, lambda: looking[-1], seed=7)
    tracking = FaceTracking(room)
    on_spectator = on_player = 0
    for i in range(int(4.4 * fps)):
        t = i / fps
        down = 1.0 <= t < 3.4
        looking.append(HeadPose(eyes, 0.0, -1.0 if down else 0.0))
        spectators = camera.spectators_at(t)
        target = tracking.step(camera, t)
        if target is None or not target.visible or tracking.tracker.seen_t != t:
            continue  # held, lost, or nothing yet: no face taken this frame
        to_player = float(np.linalg.norm(np.subtract(target.position_m, eyes)))
        to_spectator = min(float(np.linalg.norm(np.subtract(target.position_m, s))) for s in spectators)
        on_spectator += to_spectator < to_player
        on_player += to_player < 0.3
    spectator_faces = tracking.detector.detect(camera.render(HeadPose(eyes, 0.0, -1.0)))
    assert spectator_faces, "the twin's spectators are in view and detectable"
    assert on_spectator == 0
    assert on_player >= 20  # the player, before and after looking down


def test_a_face_followed_first_gives_way_to_one_markedly_nearer() -> None:
    faces = tracker()  # someone at the back of the room, with no limit to the play area
    spectator, player = (-1.0, 1.6, 3.6), (0.2, 1.6, 1.6)
    for i in range(5):  # nobody on the piano yet: the spectator is the face there is
        target = faces.update([box_at(spectator)], i / FPS)
    assert target is not None and target.position_m[2] == pytest.approx(3.6, abs=0.05)
    target = faces.update([box_at(spectator), box_at(player)], 5 / FPS)  # the player steps on
    assert target is not None and target.position_m == pytest.approx(player, abs=1e-3)


def test_the_twins_room_has_spectators_behind_the_player_and_a_changing_light() -> None:
    config = load_config().camera
    room = config.model_copy(update={"sim": CameraTwinConfig(spectators=2, light_swing=0.3)})
    camera = SimCamera(room, lambda: None)
    spots = [camera.spectators_at(t) for t in (0.0, 3.0)]
    assert all(len(s) == 2 and all(z > 3.0 for _, _, z in s) for s in spots) and spots[0] != spots[1]
    lights = {round(camera.light_at(t), 3) for t in np.arange(0.0, 40.0, 1.0)}
    assert len(lights) > 3 and all(0.7 <= g <= 1.3 for g in lights)
    empty = SimCamera(config, lambda: None).render(None)
    crowded = camera.render(None)
    assert float(np.abs(crowded.astype(int) - empty.astype(int)).mean()) > 2.0  # people, and another light


def test_a_camera_that_gives_4_3_where_16_9_was_asked_is_modelled_as_it_is_not_stretched() -> None:
    """The twin gives 640×480 for the asked 1280×720: the tracker models the frame it gets (4:3 stays 4:3)
    and finds the player where they are."""
    asked = LEVEL.model_copy(update={"width": 1280, "height": 720})
    gives = asked.model_copy(update={"sim": CameraTwinConfig(width=640, height=480, fps=15.0, fourcc="YUYV")})
    head = (0.35, 1.45, 1.6)
    camera = SimCamera(gives, lambda: head)
    assert camera.mode == CameraMode(640, 480, 15.0, "YUYV")
    tracking = FaceTracking(asked)
    targets = []
    for i in range(12):
        target = tracking.step(camera, i / FPS)  # grabs at 30 fps: half of them find no new frame
        targets.append(target)
    assert (tracking.camera.width_px, tracking.camera.height_px) == (640, 480) and tracking.frames == 6
    last = targets[-1]
    assert last is not None and last.visible
    assert float(np.linalg.norm(np.subtract(last.position_m, head))) < 0.1


def test_the_twin_is_asked_and_read_back_by_the_real_drivers_negotiation(
    caplog: pytest.LogCaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The twin's mode is what the webcam's own code (`negotiate`) asks of its device and reads back: MJPG
    first, the size, the rate, the exposure; its warnings are the webcam's, word for word."""
    asked: list[tuple[int, float]] = []
    original = TwinDevice.set

    def recording_set(self: TwinDevice, prop: int, value: float, /) -> bool:
        asked.append((prop, value))
        return original(self, prop, value)

    monkeypatch.setattr(TwinDevice, "set", recording_set)
    twin = CameraTwinConfig(width=640, height=480, fps=10.0, fourcc="YUYV")
    config = LEVEL.model_copy(update={"sim": twin, "auto_exposure": False, "exposure": 120.0})
    with caplog.at_level(logging.INFO):
        camera = SimCamera(config, lambda: None)
    assert asked[0] == (cv2.CAP_PROP_FOURCC, cv2.VideoWriter.fourcc(*"MJPG"))
    assert (cv2.CAP_PROP_FRAME_WIDTH, 1280) in asked and (cv2.CAP_PROP_EXPOSURE, 120.0) in asked
    assert camera.mode == CameraMode(640, 480, 10.0, "YUYV")
    frame = camera.render(None)
    assert frame.shape == (480, 640, 3)
    assert "gives 640×480 YUYV at 10 fps" in caplog.text and "not the 1280×720 asked" in caplog.text
    assert "gives 10 fps (expected at least 20" in caplog.text and "sends YUYV, not the MJPG" in caplog.text
    caplog.clear()
    with caplog.at_level(logging.INFO):
        as_asked = SimCamera(LEVEL, lambda: None)
    assert as_asked.mode == CameraMode(1280, 720, 30.0, "MJPG") and "WARNING" not in caplog.text


def test_the_twin_loses_frames_and_the_camera_state_says_when_none_come() -> None:
    lossy = LEVEL.model_copy(update={"sim": CameraTwinConfig(frame_loss=0.5)})
    camera = SimCamera(lossy, lambda: None, seed=3)
    got = sum(camera.grab() is not None for _ in range(200))
    assert 70 < got < 130 and camera.lost_frames == 200 - got
    said: list[tuple[bool, str]] = []
    state = CameraState(lambda up, detail: said.append((up, detail)))
    state.frame(True, 0.0, CameraMode(640, 480, 30.0, "MJPG"))
    state.frame(False, 0.5)  # a frame missed: nothing to say yet
    state.frame(False, 1.2)
    state.frame(False, 1.3)
    state.frame(True, 1.4)
    assert [up for up, _ in said] == [True, False, True]
    assert said[0][1] == "camera: 640×480 MJPG at 30 fps" and "no frame for 1 s" in said[1][1]


# --- The asyncio task ---------------------------------------------------------------------------


class WatchedSim:
    """A SimCamera that records the threads grabbing from it and whether it was closed."""

    def __init__(self, config: CameraConfig, head: Point | None) -> None:
        self.sim = SimCamera(config, lambda: head)
        self.threads: set[int] = set()
        self.closed = False

    def grab(self) -> np.ndarray | None:
        self.threads.add(threading.get_ident())
        return self.sim.grab()

    def close(self) -> None:
        self.closed = True


async def until(predicate: Callable[[], bool], limit_s: float = 20.0) -> None:
    """Wait for worker threads to get somewhere (the wall clock only bounds a hang, it decides nothing)."""
    async with asyncio.timeout(limit_s):
        while not predicate():
            await asyncio.sleep(0.002)


async def stop(task: asyncio.Task[None]) -> None:
    task.cancel()
    with pytest.raises(asyncio.CancelledError):
        await task


async def test_the_task_tracks_off_the_loop_publishes_and_closes_its_source() -> None:
    """On a virtual clock, one frame per period, each tracked in a worker thread."""
    config = load_config().camera
    head = (0.3, 1.6, 1.7)
    source = WatchedSim(config, head)
    clock = ManualClock()
    published: list[FaceTarget] = []
    task = asyncio.create_task(run_face_tracking(config, source, clock, published.append))
    for frame in range(6):
        await until(lambda n=frame: len(published) == n + 1)
        await clock.advance(1.0 / config.fps)
    await stop(task)
    assert [target.t for target in published] == pytest.approx([i / config.fps for i in range(6)])
    assert all(target.visible for target in published)
    assert float(np.linalg.norm(np.subtract(published[-1].position_m, head))) < 0.2
    assert threading.get_ident() not in source.threads  # grabbing and detection ran in worker threads
    assert source.closed


async def test_a_sped_up_clock_takes_frames_at_the_cameras_rate_of_wall_time() -> None:
    """At speed 4 a frame every 4 periods of game time: as many frames a wall second as in real time."""
    config = load_config().camera
    source = WatchedSim(config, (0.3, 1.6, 1.7))
    clock = ManualClock()
    clock.speed = 4.0  # a virtual clock that says it runs four times faster than the wall
    published: list[FaceTarget] = []
    task = asyncio.create_task(run_face_tracking(config, source, clock, published.append))
    for frame in range(12):  # a virtual frame period at a time: 12 periods, 3 frames
        await until(lambda n=frame: len(published) == n // 4 + 1)
        await clock.advance(1.0 / config.fps)
    await stop(task)
    assert [target.t for target in published] == pytest.approx([4 * i / config.fps for i in range(3)])


class GatedSim(WatchedSim):
    """Each grab waits for the test to let it through: a frame that takes as long as the test says."""

    def __init__(self, config: CameraConfig, head: Point | None) -> None:
        super().__init__(config, head)
        self.grabs = 0
        self.gate = threading.Semaphore(0)

    def grab(self) -> np.ndarray | None:
        self.grabs += 1
        self.gate.acquire(timeout=20.0)
        return super().grab()


async def test_a_frame_that_overruns_its_periods_skips_them_rather_than_queueing_them() -> None:
    config = load_config().camera
    period_s = 1.0 / config.fps
    source = GatedSim(config, (0.0, 1.6, 1.5))
    clock = ManualClock()
    published: list[FaceTarget] = []
    task = asyncio.create_task(run_face_tracking(config, source, clock, published.append))
    try:
        await until(lambda: source.grabs == 1)  # frame 0, still being worked on …
        await clock.advance(10.5 * period_s)  # … while ten periods go by
        source.gate.release()
        await until(lambda: source.grabs == 2)  # the next frame starts at once: it is due
        source.gate.release()
        await until(lambda: len(published) == 2)
        await clock.advance(period_s)  # a frame that skips sleeps until here; one that queues does not
        await until(lambda: source.grabs == 3)
        source.gate.release()
        await until(lambda: len(published) == 3)
    finally:
        source.gate.release(10)
        await stop(task)
    times = [target.t for target in published]
    assert times[0] == 0.0 and times[1] == pytest.approx(10.5 * period_s)
    assert times[2] > times[1] + 0.25 * period_s, times  # the nine missed frames were never run


async def test_a_camera_that_gives_nothing_reports_no_face() -> None:
    class Gone:
        def grab(self) -> None:
            return None

        def close(self) -> None:
            pass

    tracking = FaceTracking(LEVEL)
    assert tracking.step(Gone(), 0.0) is None
