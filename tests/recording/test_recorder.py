"""The session recorder, fed frames and sound at given session times (no wall clock): what it writes."""

from __future__ import annotations

import csv
import itertools
import logging
import math
from pathlib import Path

import numpy as np
import pytest

from avantsatie.config import RecordingConfig
from avantsatie.recording.encoder import AUDIO_RATE_HZ
from avantsatie.recording.recorder import FRAMES_FILE, THIN_FPS, SessionRecorder, thinned

from .helpers import decoded_frames, decoded_sound

FPS = 15.0
# The tests feed frames faster than real time: none may be dropped, nor thinned (thinned_out is tested
# on its own).
UNHURRIED: dict[str, float] = {"queue_s": 1000.0, "behind_s": math.inf}


def frame(value: int, size: tuple[int, int] = (320, 240)) -> np.ndarray:
    return np.full((size[1], size[0], 3), value, dtype=np.uint8)


def rows(folder: Path) -> list[tuple[int, float]]:
    with open(folder / FRAMES_FILE, encoding="utf-8") as f:
        reader = csv.reader(f)
        assert next(reader) == ["frame", "t_s"]
        return [(int(i), float(t)) for i, t in reader]


@pytest.mark.parametrize(("codec", "name"), [("h264", "video.mp4"), ("vp9", "video.webm")])
def test_every_frame_is_in_the_file_at_its_session_time(tmp_path: Path, codec: str, name: str) -> None:
    recorder = SessionRecorder(tmp_path, RecordingConfig(video=True, codec=codec), FPS, **UNHURRIED)  # type: ignore[arg-type]
    times = [2.0 + k / FPS + (0.013 if k % 3 == 0 else 0.0) for k in range(45)]  # irregular, as a camera is
    for k, t in enumerate(times):
        recorder.frame(frame(40 + 4 * k), t)
    summary = recorder.close()
    assert summary.file == name and summary.frames == 46 and summary.dropped == 0 and summary.stopped is None
    decoded = decoded_frames(tmp_path / name)
    assert decoded[0][0] == 0.0 and decoded[0][1].max() < 20  # the black lead frame: the file starts at 0 s
    assert [t for t, _ in decoded[1:]] == pytest.approx(times, abs=0.0011)  # to the millisecond
    assert rows(tmp_path) == [(0, 0.0)] + [(k + 1, round(t, 4)) for k, t in enumerate(times)]  # every frame
    brightness = [float(picture.mean()) for _, picture in decoded[1:]]
    assert all(b2 > b1 for b1, b2 in itertools.pairwise(brightness))  # in order, none lost


def test_a_camera_without_the_asked_size_is_recorded_at_the_size_it_gives(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    recorder = SessionRecorder(
        tmp_path, RecordingConfig(video=True), FPS, expected_size=(1280, 720), **UNHURRIED
    )
    with caplog.at_level(logging.WARNING):
        for k in range(5):
            recorder.frame(frame(100, (641, 361)), k / FPS)
        recorder.frame(frame(100, (320, 240)), 1.0)  # it changed size mid-session: scaled to the file's
        summary = recorder.close()
    assert summary.size_px == (640, 360) and summary.frames == 6
    assert "641×361 frames (asked for 1280×720)" in caplog.text
    assert {p.shape for _, p in decoded_frames(tmp_path / "video.mp4")} == {(360, 640, 3)}


def test_a_filling_disk_stops_the_recording_first_and_leaves_a_playable_file(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    checks: list[float] = []

    def disk_free(_: Path) -> int:  # checked once a second of frames: at 0, 1 and 2 s the disk is full
        checks.append(len(checks))
        return 2_000_000_000 if len(checks) < 3 else 400_000_000

    recorder = SessionRecorder(
        tmp_path, RecordingConfig(video=True, min_free_mb=500), FPS, disk_free=disk_free, **UNHURRIED
    )
    with caplog.at_level(logging.ERROR):
        for k in range(60):
            recorder.frame(frame(k * 4), k / FPS)
        summary = recorder.close()
    assert summary.stopped is not None and "400 MB free" in summary.stopped
    assert "recording stopped (the session goes on)" in caplog.text
    assert summary.frames == 30 and len(checks) == 3  # frames 0..29: the check at 2.0 s stopped it
    times = [t for t, _ in decoded_frames(tmp_path / "video.mp4")]
    assert len(times) == 30 and times[-1] == pytest.approx(29 / FPS, abs=1e-3)
    recorder.frame(frame(1), 10.0)  # after the stop, frames are turned away at once
    assert recorder.close().frames == 30


def test_the_sound_is_in_the_same_file_in_sync_with_the_pictures(tmp_path: Path) -> None:
    recorder = SessionRecorder(tmp_path, RecordingConfig(video=True), FPS, sound=True, **UNHURRIED)
    onset_s = 2.0
    block = AUDIO_RATE_HZ // 50  # 20 ms blocks, as a microphone delivers them
    for k in range(int(4.0 * FPS)):
        t = 1.0 + k / FPS
        recorder.frame(frame(230 if t >= onset_s else 10), t)
    samples = np.arange(int(1.0 * AUDIO_RATE_HZ), int(4.0 * AUDIO_RATE_HZ))
    tone = np.where(
        samples >= onset_s * AUDIO_RATE_HZ, 0.5 * np.sin(2 * np.pi * 440 * samples / AUDIO_RATE_HZ), 0
    )
    for i in range(0, len(samples), block):
        recorder.sound(tone[i : i + block].astype(np.float32), samples[i] / AUDIO_RATE_HZ)
    summary = recorder.close()
    assert summary.sound
    start, sound = decoded_sound(tmp_path / "video.mp4")
    loud = np.flatnonzero(np.abs(sound) > 0.2)
    heard_s = start + loud[0] / AUDIO_RATE_HZ
    seen_s = next(t for t, picture in decoded_frames(tmp_path / "video.mp4") if picture.mean() > 128)
    assert heard_s == pytest.approx(onset_s, abs=0.03)  # AAC's priming delay is in the file's edit list
    assert seen_s == pytest.approx(onset_s, abs=1 / FPS)


def test_a_failing_write_stops_the_recording_and_close_still_returns(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from avantsatie.recording.encoder import VideoFile

    real = VideoFile.frame

    def full_disk(self: VideoFile, bgr: np.ndarray, t_s: float) -> bool:
        if self.frames >= 10:
            raise OSError(28, "No space left on device")
        return real(self, bgr, t_s)

    monkeypatch.setattr(VideoFile, "frame", full_disk)
    recorder = SessionRecorder(tmp_path, RecordingConfig(video=True), FPS, **UNHURRIED)
    for k in range(30):
        recorder.frame(frame(k * 8), k / FPS)
    summary = recorder.close()
    assert summary.frames == 10 and summary.stopped is not None and "No space left" in summary.stopped
    assert len(decoded_frames(tmp_path / "video.mp4")) == 10  # what was written still plays


def test_a_writer_behind_encodes_thin_fps_until_it_catches_up() -> None:
    behind_at = 7  # half a second of frames at 15 fps
    for fps in (15.0, 30.0):
        due, kept = -math.inf, []
        for k in range(1, round(2 * fps) + 1):  # 2 s of frames, the writer behind all along
            t = k / fps
            skip, due = thinned(behind_at, behind_at, t, due)
            kept += [] if skip else [t]
        assert len(kept) / 2.0 == pytest.approx(THIN_FPS, abs=0.5), fps  # ≥ 10 a second of session time
        assert all(b - a >= 1.0 / fps - 1e-9 for a, b in itertools.pairwise(kept))
        caught_up = [thinned(behind_at - 1, behind_at, kept[-1] + k / fps, due)[0] for k in range(1, 4)]
        assert caught_up == [False, False, False]  # caught up: every frame again
