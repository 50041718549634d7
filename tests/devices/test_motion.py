"""What moves in the simulated camera's view: a player walking sideways, whose face the detector cannot
see, is still seen move, along the right bearing; a player standing still, or the light changing, is not."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from avantsatie.config import load_config
from avantsatie.devices.camera.faces import FaceDetector
from avantsatie.devices.camera.model import CameraModel
from avantsatie.devices.camera.motion import GAP_S, MotionCue
from avantsatie.devices.camera.sim import SimCamera
from avantsatie.messages import BodyMotion, HeadPose

CONFIG = load_config().camera
CAMERA = CameraModel.from_config(CONFIG)
FPS = 30.0
WALK_M_S = 0.9
DEPTH_Z_M = 1.6  # the white keys' row


def walking_sideways(x_m: float) -> HeadPose:
    """A player on the keys' row, turned towards +X to walk there, looking down at the next key."""
    return HeadPose((x_m, 1.6, DEPTH_Z_M), math.pi / 2, math.radians(-30.0), math.radians(-25.0))


def crossing_x(seen: BodyMotion, bearing: int = 0) -> float:
    """Where the bearing crosses the keys' row."""
    ox, _, oz = seen.origin_m
    bx, _, bz = seen.bearings[bearing]
    return ox + bx * (DEPTH_Z_M - oz) / bz


@pytest.mark.parametrize("start_x_m", [-1.4, -0.3, 0.6, 1.3])
def test_a_player_walking_sideways_is_seen_moving_along_its_bearing(start_x_m: float) -> None:
    camera = SimCamera(CONFIG, lambda: None, seed=5)
    cue = MotionCue(CAMERA)
    first = camera.render(walking_sideways(start_x_m))
    assert FaceDetector(CONFIG.detect_scale).detect(first) == []  # turned away: no face to find
    seen: list[tuple[float, BodyMotion]] = []
    for i in range(6):
        t = i / FPS
        x = start_x_m + WALK_M_S * t
        moving = cue.update(camera.render(walking_sideways(x)), t)
        if moving is not None:
            seen.append((x, moving))
    assert len(seen) >= 3  # from the frame GAP_S after the first on
    for x, moving in seen:
        assert len(moving.bearings) == 1
        middle_x = x - WALK_M_S * GAP_S / 2  # the blob spans the body then and now
        assert crossing_x(moving) == pytest.approx(middle_x, abs=0.06)
        assert math.hypot(*moving.forward) == pytest.approx(1.0) and moving.forward[1] == 0.0


def test_a_player_standing_still_is_not_seen_moving() -> None:
    camera = SimCamera(CONFIG, lambda: None, seed=5)
    cue = MotionCue(CAMERA)
    head = walking_sideways(0.4)
    assert all(cue.update(camera.render(head), i / FPS) is None for i in range(6))


@pytest.mark.parametrize("gain", [0.7, 0.93, 1.08, 1.3])
def test_a_change_of_light_is_no_walker_and_hides_none(gain: float) -> None:
    """The projector's light steps (by much or a little) between two frames: a player standing still is not
    seen moving, and a walking one is still seen, where they are."""
    for walking in (False, True):
        camera = SimCamera(CONFIG, lambda: None, seed=5)
        cue = MotionCue(CAMERA)
        xs = [0.2 + (0.03 * i if walking else 0.0) for i in range(6)]
        frames = [camera.render(walking_sideways(x)) for x in xs]
        for i in (3, 4, 5):
            frames[i] = cv2.convertScaleAbs(frames[i], alpha=gain)  # the light changed at frame 3
        results = [cue.update(frame, i / FPS) for i, frame in enumerate(frames)]
        if not walking:
            assert results == [None] * 6
            continue
        for i in (3, 4):  # compared across the step
            moving = results[i]
            assert moving is not None and len(moving.bearings) == 1
            assert crossing_x(moving) == pytest.approx(xs[i] - 0.03, abs=0.06)


def test_spectators_walking_behind_the_piano_are_not_the_player_moving() -> None:
    """Two spectators walk behind the play area (their feet on the floor, in view, 4.8 m and more from the
    lens); the player stands still. Their blobs are left out beyond player_max_distance_m (4.6 m), seen
    without that bound; a player walking in front of them is still seen."""
    room = CONFIG.model_copy(update={"sim": CONFIG.sim.model_copy(update={"spectators": 2})})
    for bound_m, player_walks in ((math.inf, False), (CONFIG.player_max_distance_m, False),
                                  (CONFIG.player_max_distance_m, True)):  # fmt: skip
        camera = SimCamera(room, lambda: None, seed=5)
        cue = MotionCue(CAMERA, bound_m)
        results = []
        for i in range(8):
            x = -0.6 + (WALK_M_S * i / FPS if player_walks else 0.0)
            results.append(cue.update(camera.render(walking_sideways(x)), i / FPS))
        seen = [r for r in results if r is not None]
        if math.isinf(bound_m):
            assert len(seen) >= 5 and all(len(r.bearings) >= 1 for r in seen)  # the spectators move
        elif not player_walks:
            assert seen == []
        else:
            assert len(seen) >= 5 and all(len(r.bearings) == 1 for r in seen)  # the player alone


def test_the_first_frames_have_nothing_to_compare_with() -> None:
    cue = MotionCue(CAMERA)
    frame = np.zeros((CONFIG.height, CONFIG.width, 3), np.uint8)
    assert cue.update(frame, 0.0) is None
    assert cue.update(frame, 1 / FPS) is None  # not yet GAP_S after the first
