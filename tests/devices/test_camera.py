"""The pinhole camera model, the configured camera's view of the piano, and the OpenCV capture source."""

from __future__ import annotations

import logging
import math
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from avantsatie.config import Backend, CameraConfig, load_config
from avantsatie.devices.camera.faces import FaceDetector
from avantsatie.devices.camera.factory import open_camera_source
from avantsatie.devices.camera.mode import CameraMode
from avantsatie.devices.camera.model import CameraModel
from avantsatie.devices.camera.opencv import OpenCVCamera, device_kind
from avantsatie.devices.camera.sim import SimCamera


def model(**changes: object) -> CameraModel:
    settings = {"width": 1280, "height": 720, "position_m": (0.0, 1.0, 0.0), "pitch_deg": 0.0, "yaw_deg": 0.0}
    settings.update(changes)
    return CameraModel.from_config(CameraConfig(**settings))  # type: ignore[arg-type]


def test_axes_follow_the_robot_frame() -> None:
    camera = model()
    u0, v0 = camera.project((0.0, 1.0, 2.0))
    assert (u0, v0) == pytest.approx((640.0, 360.0))
    left = camera.project((0.5, 1.0, 2.0))  # +X is the robot's left: the image's left as the camera looks out
    up = camera.project((0.0, 1.5, 2.0))
    assert left is not None and left[0] < 640.0
    assert up is not None and up[1] < 360.0


def test_field_of_view_sets_the_focal_length() -> None:
    camera = model(horizontal_fov_deg=90.0)
    assert camera.focal_px == pytest.approx(640.0)
    edge = camera.project((-2.0, 1.0, 2.0))  # 45° to the right: the right edge of the image
    assert edge is not None and edge[0] == pytest.approx(1280.0)


def test_yaw_and_pitch_turn_the_lens() -> None:
    turned = model(yaw_deg=90.0)  # towards +X
    assert turned.project((3.0, 1.0, 0.0)) == pytest.approx((640.0, 360.0))
    raised = model(pitch_deg=30.0)
    ahead = (0.0, 1.0 + 2.0 * math.tan(math.radians(30.0)), 2.0)
    assert raised.project(ahead) == pytest.approx((640.0, 360.0))


def test_points_behind_the_lens_do_not_project() -> None:
    camera = model()
    assert camera.project((0.0, 1.0, -1.0)) is None
    assert np.isnan(camera.project_many(np.array([[0.0, 1.0, -1.0]]))).all()


finite = st.floats(allow_nan=False, allow_infinity=False)


@given(
    u=st.floats(0, 1280),
    v=st.floats(0, 720),
    range_m=st.floats(0.5, 6.0),
    yaw=st.floats(-60, 60),
    pitch=st.floats(-30, 30),
    fov=st.floats(40, 100),
)
@settings(max_examples=60, deadline=None)
def test_rays_and_projection_are_inverse(
    u: float, v: float, range_m: float, yaw: float, pitch: float, fov: float
) -> None:
    camera = model(yaw_deg=yaw, pitch_deg=pitch, horizontal_fov_deg=fov)
    point = np.asarray(camera.position_m) + camera.rays(np.array(u), np.array(v)) * range_m
    assert camera.project(point) == pytest.approx((u, v), abs=1e-6)


@given(
    u=st.floats(80, 1200),
    v=st.floats(80, 640),
    range_m=st.floats(0.8, 5.0),
    width_m=st.floats(0.1, 0.2),
    fov=st.floats(50, 100),
)
@settings(max_examples=60, deadline=None)
def test_locate_inverts_apparent_width(
    u: float, v: float, range_m: float, width_m: float, fov: float
) -> None:
    """Distance from size: a face's image width gives back where it is, to a millimetre, even at the edges."""
    camera = model(horizontal_fov_deg=fov, pitch_deg=-10.0)
    point = np.asarray(camera.position_m) + camera.rays(np.array(u), np.array(v)) * range_m
    width_px = camera.width_px_at(point, width_m)
    assert camera.locate(u, v, width_px, width_m) == pytest.approx(tuple(point), abs=1e-3)


def test_locate_refuses_a_non_positive_width() -> None:
    with pytest.raises(ValueError, match="face width 0 px is not positive"):
        model().locate(640, 360, 0, 0.15)


def test_apparent_width_shrinks_with_distance() -> None:
    camera = model()
    near = camera.width_px_at((0.0, 1.0, 1.0), 0.15)
    far = camera.width_px_at((0.0, 1.0, 3.0), 0.15)
    assert near == pytest.approx(camera.focal_px * 0.15, rel=1e-3)
    assert near / far == pytest.approx(3.0, rel=1e-3)


def piano_eye_points() -> list[tuple[float, float, float]]:
    """A standing player's eyes anywhere on the floor piano (x ±1.75 m, z 1.2–2.2 m), short to tall."""
    return [
        (float(x), float(y), float(z))
        for x in np.linspace(-1.75, 1.75, 15)
        for z in np.linspace(1.2, 2.2, 5)
        for y in (1.45, 1.6, 1.75)
    ]


def view_problems(config: CameraConfig) -> list[str]:
    """Why a camera would miss a standing player's face somewhere on the piano (empty: it never does)."""
    camera = CameraModel.from_config(config)
    smallest_px = FaceDetector(config.detect_scale).min_face_px
    half = config.face_width_m / 2
    problems = []
    for eyes in map(np.array, piano_eye_points()):
        right, up = camera.facing_axes(eyes)
        box = [eyes + sx * half * right + sy * half * up for sx in (-1, 1) for sy in (-1.2, 1)]
        corners = camera.project_many(np.stack(box))
        if np.isnan(corners).any() or not all(camera.contains(u, v) for u, v in corners):
            problems.append(f"face at {eyes} leaves the image")
            continue
        if camera.width_px_at(eyes, config.face_width_m) < smallest_px:
            problems.append(f"face at {eyes} is too small")
        top, bottom = camera.project(eyes + up * half), camera.project(eyes - up * half)
        assert top is not None and bottom is not None
        roll_deg = math.degrees(math.atan2(bottom[0] - top[0], bottom[1] - top[1]))
        if abs(roll_deg) >= 10.0:
            problems.append(f"face at {eyes} is tilted {roll_deg:.0f}° in the image")
    return problems


def test_configured_camera_sees_every_face_on_the_piano_upright_and_detectable() -> None:
    assert view_problems(load_config().camera) == []


def test_a_camera_at_the_robots_base_would_not() -> None:
    base = CameraConfig(
        width=640, height=480, position_m=(0.0, 0.12, 0.08), pitch_deg=12.0, horizontal_fov_deg=70.0
    )
    assert len(view_problems(base)) > 100
    wide = base.model_copy(
        update={"width": 1280, "height": 720, "pitch_deg": 40.0, "horizontal_fov_deg": 96.0}
    )
    assert any("tilted" in problem for problem in view_problems(wide))


def write_video(path: Path, frames: list[np.ndarray], fps: float = 30.0) -> None:
    height, width = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (width, height))
    assert writer.isOpened()
    for frame in frames:
        writer.write(frame)
    writer.release()


def file_config(path: Path | str, width: int = 640, height: int = 480) -> CameraConfig:
    return CameraConfig(backend=Backend.REAL, device=str(path), width=width, height=height, fps=30.0)


def grab_within(source: OpenCVCamera, timeout_s: float = 5.0) -> np.ndarray | None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        frame = source.grab(timeout_s=0.1)
        if frame is not None:
            return frame
    return None


def face_video_frames(count: int = 6) -> list[np.ndarray]:
    config = CameraConfig(
        width=640, height=480, position_m=(0.0, 1.6, 0.0), pitch_deg=0.0, horizontal_fov_deg=60.0
    )
    sim = SimCamera(config, lambda: None)
    return [sim.render((0.1 * i - 0.25, 1.6, 1.2)) for i in range(count)]


def test_a_video_file_plays_in_a_loop_in_its_own_thread(tmp_path: Path) -> None:
    path = tmp_path / "faces.avi"
    write_video(path, face_video_frames())
    with OpenCVCamera(file_config(path), speed=4.0) as source:
        frames = [grab_within(source) for _ in range(10)]  # more than the file holds: it loops
        assert source.connected
    assert all(frame is not None and frame.shape == (480, 640, 3) for frame in frames)
    detector = FaceDetector(0.5)
    assert all(len(detector.detect(frame)) == 1 for frame in frames if frame is not None)


def test_frames_keep_the_size_the_camera_gives(tmp_path: Path) -> None:
    path = tmp_path / "small.avi"
    write_video(path, [np.full((240, 320, 3), 90, np.uint8)] * 3)
    with OpenCVCamera(file_config(path)) as source:
        frame = grab_within(source)
        assert source.mode is not None and (source.mode.width_px, source.mode.height_px) == (320, 240)
    assert frame is not None and frame.shape == (240, 320, 3)  # 4:3 stays 4:3, never stretched


class StandInCapture:
    """A webcam as OpenCV's V4L2 backend shows it: takes what it can of what is asked, says what it gives."""

    def __init__(self, gives: dict[int, float], opened: bool = True) -> None:
        self.props: dict[int, float] = {}
        self.gives = gives
        self.opened = opened
        self.asked: list[tuple[int, float]] = []
        self.source: object = None
        self.api = -1

    def __call__(self, source: object, api: int) -> StandInCapture:
        self.source, self.api = source, api
        return self

    def isOpened(self) -> bool:
        return self.opened

    def set(self, prop: int, value: float) -> bool:
        self.asked.append((prop, value))
        self.props[prop] = self.gives.get(prop, value)
        return True

    def get(self, prop: int) -> float:
        return self.props.get(prop, self.gives.get(prop, 0.0))

    def read(self) -> tuple[bool, np.ndarray]:
        time.sleep(0.01)
        w, h = int(self.get(cv2.CAP_PROP_FRAME_WIDTH)), int(self.get(cv2.CAP_PROP_FRAME_HEIGHT))
        return True, np.zeros((h, w, 3), np.uint8)

    def release(self) -> None:
        pass


def test_a_device_path_is_opened_through_v4l2_asking_mjpg_and_what_it_gives_is_read_back(
    caplog: pytest.LogCaptureFixture,
) -> None:
    yuyv = cv2.VideoWriter.fourcc(*"YUYV")
    capture = StandInCapture({cv2.CAP_PROP_FRAME_WIDTH: 640, cv2.CAP_PROP_FRAME_HEIGHT: 480,
                              cv2.CAP_PROP_FPS: 10.0, cv2.CAP_PROP_FOURCC: yuyv})  # fmt: skip
    config = CameraConfig(backend=Backend.REAL, device="/dev/null", auto_exposure=False, exposure=120.0)
    with caplog.at_level(logging.INFO), OpenCVCamera(config, open_capture=capture) as source:
        frame = grab_within(source)
    assert capture.source == "/dev/null" and capture.api == cv2.CAP_V4L2  # a path, as a device
    assert capture.asked[0] == (cv2.CAP_PROP_FOURCC, cv2.VideoWriter.fourcc(*"MJPG"))  # MJPG asked first
    assert (cv2.CAP_PROP_FRAME_WIDTH, 1280) in capture.asked and (cv2.CAP_PROP_FPS, 30.0) in capture.asked
    assert (cv2.CAP_PROP_AUTO_EXPOSURE, 1.0) in capture.asked and (
        cv2.CAP_PROP_EXPOSURE,
        120.0,
    ) in capture.asked
    assert source.mode == CameraMode(640, 480, 10.0, "YUYV")
    assert frame is not None and frame.shape == (480, 640, 3)
    assert "gives 640×480 YUYV at 10 fps" in caplog.text
    assert "gives 10 fps (expected at least 20" in caplog.text and "sends YUYV, not the MJPG" in caplog.text
    assert "not the 1280×720 asked" in caplog.text


def test_a_missing_device_path_is_waited_for_not_played_as_a_file(caplog: pytest.LogCaptureFixture) -> None:
    config = CameraConfig(backend=Backend.REAL, device="/dev/v4l/by-id/usb-none-video-index0")
    assert device_kind(config.device) == "device" and device_kind(3) == device_kind("3") == "index"
    with caplog.at_level(logging.WARNING), OpenCVCamera(config, reconnect_s=0.05) as source:
        assert source.grab(timeout_s=0.2) is None
    assert "no such device (unplugged?)" in caplog.text


def test_a_fixed_exposure_needs_its_value() -> None:
    with pytest.raises(ValueError, match="no exposure is set"):
        CameraConfig(auto_exposure=False)


def test_a_missing_camera_is_reported_and_reconnected_when_it_appears(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    path = tmp_path / "later.avi"
    with caplog.at_level(logging.WARNING), OpenCVCamera(file_config(path), reconnect_s=0.05) as source:
        assert source.grab(timeout_s=0.2) is None
        assert not source.connected
        assert f"camera {path}: video file not found; retrying" in caplog.text
        write_video(path, face_video_frames(3))
        frame = grab_within(source)
        assert frame is not None and source.connected


def test_an_absent_webcam_gives_no_frames_and_is_reported(caplog: pytest.LogCaptureFixture) -> None:
    config = CameraConfig(backend=Backend.REAL, device=97, width=640, height=480)
    with caplog.at_level(logging.WARNING):
        source = OpenCVCamera(config, reconnect_s=0.05)
        assert source.grab(timeout_s=0.3) is None
        assert not source.connected
        source.close()
    assert "camera 97: cannot be opened" in caplog.text


def test_open_camera_source_builds_what_the_config_asks_for(tmp_path: Path) -> None:
    sim_config = CameraConfig(width=320, height=240)
    with pytest.raises(ValueError, match="simulated camera needs head_pose"):
        open_camera_source(sim_config)
    sim = open_camera_source(sim_config, head_pose=lambda: None)
    assert isinstance(sim, SimCamera)
    frame = sim.grab()
    assert frame is not None and frame.shape == (240, 320, 3)
    real = open_camera_source(file_config(tmp_path / "none.avi"))
    try:
        assert isinstance(real, OpenCVCamera)
    finally:
        real.close()
