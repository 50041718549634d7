"""The simulated camera renders the play area so that the real detector finds the face where the head is."""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

from avantsatie.config import CameraConfig, load_config
from avantsatie.devices.camera.faces import FaceDetector
from avantsatie.devices.camera.sim import SimCamera, face_shown, face_turn_rad
from avantsatie.messages import HeadPose


@cache
def configured() -> CameraConfig:
    return load_config().camera


def sim(noise_sigma: float = 3.0) -> SimCamera:
    """A camera of its own per test: a shared one's noise and frame count would depend on which tests ran
    before in the same process (the order a parallel run deals them), and some faces are found only on
    some noise."""
    return SimCamera(configured(), lambda: None, noise_sigma=noise_sigma)


def test_frames_are_bgr_of_the_configured_size() -> None:
    frame = sim().render((0.0, 1.6, 1.7))
    assert frame.dtype == np.uint8
    assert frame.shape == (configured().height, configured().width, 3)


def test_the_empty_room_has_structure_but_no_face() -> None:
    frame = sim().render(None)
    assert frame.std() > 10  # floor, walls, light: not a flat image
    assert FaceDetector(1.0).detect(frame) == []


@pytest.mark.parametrize(
    "eyes",
    [
        (0.0, 1.6, 1.2),
        (-1.75, 1.6, 1.2),
        (1.75, 1.75, 2.2),
        (-1.0, 1.45, 2.2),
        (0.5, 1.6, 1.7),
        (1.75, 1.6, 1.2),
    ],
)
def test_the_detector_finds_the_face_where_the_head_is(eyes: tuple[float, float, float]) -> None:
    camera = sim()
    expected_w = camera.camera.width_px_at(eyes, configured().face_width_m)
    u, v = camera.camera.project(eyes) or (np.nan, np.nan)
    detector = FaceDetector(configured().detect_scale)
    found = []
    for _ in range(3):  # three frames (the noise differs); a webcam detector misses a frame now and then
        faces = detector.detect(camera.render(eyes))
        found += [face for face in faces if abs(face.eyes_px[0] - u) < 0.15 * face.w]
        assert len(faces) <= 1
    assert found, f"no face found at {eyes}"
    for face in found:
        assert face.eyes_px[1] == pytest.approx(v, abs=0.15 * expected_w)
        assert face.w == pytest.approx(expected_w, rel=0.15)


def test_the_face_shrinks_with_distance() -> None:
    camera = sim()
    detector = FaceDetector(1.0)
    near = detector.detect(camera.render((0.0, 1.6, 1.2)))
    far = detector.detect(camera.render((0.0, 1.6, 2.9)))
    assert len(near) == 1 and len(far) == 1
    distance = lambda z: float(np.linalg.norm(np.subtract((0.0, 1.6, z), configured().position_m)))  # noqa: E731
    assert near[0].w / far[0].w == pytest.approx(distance(2.9) / distance(1.2), rel=0.12)


@pytest.mark.parametrize(
    ("eyes", "body_in_view"),
    [((0.0, 1.6, -3.0), False), ((6.0, 1.6, 1.0), False), ((-9.0, 1.6, 2.0), False), ((0.0, 4.5, 1.0), True)],
)
def test_no_face_is_drawn_when_the_head_is_out_of_view(
    eyes: tuple[float, float, float], body_in_view: bool
) -> None:
    """Behind the camera, beside or above the view: no face. A body still in view (legs) is drawn."""
    camera = sim(noise_sigma=0.0)
    empty = camera.render(None)
    frame = camera.render(eyes)
    assert FaceDetector(1.0).detect(frame) == []
    assert np.array_equal(frame, empty) is not body_in_view


def test_grab_reads_the_head_at_frame_time() -> None:
    where: list[HeadPose | None] = [None]
    camera = SimCamera(configured(), lambda: where[0], noise_sigma=0.0)
    empty = camera.grab()
    where[0] = HeadPose((0.0, 1.6, 1.7))
    with_player = camera.grab()
    where[0] = HeadPose((0.0, 1.6, 1.7), pitch_rad=math.radians(-30.0))
    looking_down = camera.grab()
    where[0] = None
    assert not np.array_equal(empty, with_player)
    assert not np.array_equal(with_player, looking_down)
    assert np.array_equal(camera.grab(), empty)


def facing_lens(eyes: tuple[float, float, float], pitch_deg: float = 0.0, turn_deg: float = 0.0) -> HeadPose:
    """A head at `eyes` turned (yaw) towards the camera, plus `turn_deg`, pitched `pitch_deg` from level."""
    cx, _, cz = configured().position_m
    yaw = math.atan2(cx - eyes[0], eyes[2] - cz) + math.radians(turn_deg)
    return HeadPose(eyes, yaw_rad=yaw, pitch_rad=math.radians(pitch_deg))


def frames_with_a_face(head: HeadPose, frames: int = 1) -> int:
    camera = sim()
    detector = FaceDetector(configured().detect_scale)
    return sum(bool(detector.detect(camera.render(head))) for _ in range(frames))


def test_a_face_pitched_a_little_is_found_and_one_looking_down_at_the_keys_is_lost() -> None:
    """As the project's detector does with a pitched real photograph: found to 40°, lost from 50°."""
    eyes = (1.0, 1.6, 2.2)
    assert frames_with_a_face(facing_lens(eyes, pitch_deg=-10.0), frames=2) >= 1  # 19° below the lens
    at_feet = math.degrees(math.atan2(-eyes[1], 0.6))  # the key it stands on, 0.6 m ahead: −69°
    assert frames_with_a_face(facing_lens(eyes, pitch_deg=at_feet)) == 0
    assert frames_with_a_face(facing_lens(eyes, pitch_deg=-45.0)) == 0  # 54° from the lens: lost already


def test_a_face_turned_away_is_not_drawn_but_the_head_is() -> None:
    eyes = (0.0, 1.6, 2.3)
    camera = sim(noise_sigma=0.0)
    behind = camera.render(facing_lens(eyes, turn_deg=180.0))
    assert frames_with_a_face(facing_lens(eyes, turn_deg=180.0)) == 0
    assert frames_with_a_face(facing_lens(eyes, turn_deg=20.0), frames=2) >= 1  # a small turn shows it
    u, v = camera.camera.project(eyes) or (0.0, 0.0)
    hair = behind[round(v), round(u)].astype(int)
    assert np.abs(hair - (52, 62, 84)).max() < 12  # the back of the head, in hair, where the face was


def test_the_turn_from_the_lens_is_measured_from_the_line_of_sight() -> None:
    camera = sim().camera
    eyes = (1.0, 1.6, 2.2)
    yaw, pitch = face_turn_rad(camera, facing_lens(eyes))
    assert yaw == pytest.approx(0.0, abs=1e-9)
    lens_above_deg = math.degrees(math.atan2(2.2 - 1.6, math.hypot(1.0, 2.2 + 1.5)))
    assert math.degrees(pitch) == pytest.approx(-lens_above_deg)
    assert face_shown(camera, facing_lens(eyes, pitch_deg=-40.0))
    assert not face_shown(camera, facing_lens(eyes, pitch_deg=-70.0))
    assert not face_shown(camera, facing_lens(eyes, turn_deg=-120.0))


def test_a_turned_face_is_foreshortened() -> None:
    """The face's drawn width shrinks about as the cosine of the turn (the photograph is flat)."""
    camera = sim(noise_sigma=0.0)
    empty = camera.render(None).astype(int)
    eyes = (0.0, 1.6, 2.3)

    def drawn_width_px(head: HeadPose) -> int:
        _, v = camera.camera.project(eyes) or (0.0, 0.0)
        row = np.abs(camera.render(head).astype(int) - empty).sum(axis=2)[round(v)]
        return int(np.count_nonzero(row > 30))

    square, turned = drawn_width_px(facing_lens(eyes)), drawn_width_px(facing_lens(eyes, turn_deg=60.0))
    assert turned / square == pytest.approx(math.cos(math.radians(60.0)), abs=0.12)


def test_sensor_noise_changes_every_frame_and_stays_small() -> None:
    camera = sim()
    first, second = camera.render(None), camera.render(None)
    difference = first.astype(float) - second.astype(float)
    assert np.abs(difference).max() > 0
    assert 2.0 < difference.std() < 8.0  # two frames of σ = 3 grey-level noise


def test_the_same_seed_renders_the_same_frames() -> None:
    a = SimCamera(configured(), lambda: None, seed=7)
    b = SimCamera(configured(), lambda: None, seed=7)
    assert np.array_equal(a.render((0.3, 1.6, 1.5)), b.render((0.3, 1.6, 1.5)))


def test_a_bad_face_width_is_refused() -> None:
    with pytest.raises(ValueError, match=r"face width -0\.1 m is not positive"):
        SimCamera(configured(), lambda: None, face_width_m=-0.1)
