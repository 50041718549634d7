"""A filmed session through the real program (every device simulated, the simulated camera's frames and the
twin microphone's tones recorded), then `review` on it, opened in headless Chromium: the videos load and
play, and seeking to a guess shows that moment in every video."""

from __future__ import annotations

import asyncio
import csv
import itertools
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from avantsatie.game.session import read_events
from tests.chromium import ARGS, CHROMIUM
from tests.conftest import FAST_GAME, SHORT_SCORES, SUBPROCESS_ENV

from .helpers import decoded_frames

RECORDING = {"\nvideo = false": "\nvideo = true", '\naudio_device = ""': '\naudio_device = "default"'}
SMALL_CAMERA = {"width = 1280\nheight = 720\nfps = 30.0": "width = 320\nheight = 240\nfps = 15.0"}


def program(*args: str, timeout: float = 240) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "avantsatie", *args],
        capture_output=True, text=True, env=SUBPROCESS_ENV, timeout=timeout,
    )  # fmt: skip


@pytest.fixture(scope="module")
def filmed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(config, session folder) of one short filmed game."""
    root = tmp_path_factory.mktemp("filmed")
    text = (Path(__file__).parents[2] / "avantsatie" / "data" / "config.toml").read_text(encoding="utf-8")
    for old, new in {**FAST_GAME, **SMALL_CAMERA, **RECORDING}.items():
        assert old in text
        text = text.replace(old, new, 1)
    scores = root / "scores"
    scores.mkdir()
    for piece, body in SHORT_SCORES.items():
        (scores / f"{piece}.toml").write_text(body, encoding="utf-8")
    from avantsatie.config import PACKAGE_DATA

    text = text.replace('scores_dir = "assets/scores"', 'scores_dir = "scores"')
    text = text.replace(
        'ebps_table = "assets/robot/ebps.toml"', f'ebps_table = "{PACKAGE_DATA}/assets/robot/ebps.toml"'
    )
    config = root / "config.toml"
    config.write_text(text, encoding="utf-8")
    done = program(
        "run", "--config", str(config), "--sim", "--headless", "--autoplay", "trial-and-error",
        "--seed", "3", "--speed", "2", "--session-dir", str(root / "s"),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    (folder,) = [p for p in (root / "s").iterdir() if p.is_dir()]
    return config, folder


@pytest.mark.slow
def test_the_session_folder_holds_the_video_its_frame_times_and_the_servo_goals(
    filmed: tuple[Path, Path],
) -> None:
    _, folder = filmed
    events = read_events(folder)
    recording = next(e for e in events if e["type"] == "recording")
    assert recording["video"] is True and recording["file"] == "video.mp4" and recording["sound"] is True
    assert recording["size_px"] == [320, 240] and recording["stopped"] is None
    with open(folder / "video_frames.csv", encoding="utf-8") as f:
        rows = [(int(i), float(t)) for i, t in list(csv.reader(f))[1:]]
    end_s = events[-1]["t"]
    times = [t for _, t in rows]
    assert rows[0] == (0, 0.0)  # the black lead frame: the camera starts after the robot is up
    assert len(rows) > 50 and all(0 <= a < b <= end_s for a, b in itertools.pairwise(times))
    decoded = decoded_frames(folder / "video.mp4")
    file_times = [t for t, _ in decoded]
    assert file_times == pytest.approx(
        times, abs=0.0011
    )  # one row per frame; the file's time is the session's
    assert [i for i, _ in rows] == list(range(len(rows)))
    header = (folder / "servo_goals.csv").read_text(encoding="utf-8").splitlines()[0]
    assert header.startswith("t_s,base_yaw_rad,")
    sessions = program("sessions", str(folder.parent))
    assert sessions.returncode == 0 and "video+sound" in sessions.stdout.splitlines()[1]


@pytest.mark.slow
def test_review_writes_the_page_and_its_videos_replaces_an_earlier_one_only_with_force(
    filmed: tuple[Path, Path], tmp_path: Path
) -> None:
    config, folder = filmed
    out = tmp_path / "review"
    done = program(
        "review", str(folder), "--out", str(out), "--config", str(config), "--fps", "5", "--width", "480"
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert {p.name for p in out.iterdir()} == {"review.html", "webcam.mp4", "robot.mp4", "screen.mp4"}
    page = (out / "review.html").read_text(encoding="utf-8")
    assert "http://" not in page and "https://" not in page  # self-contained
    refused = program("review", str(tmp_path), "--out", str(tmp_path / "x"))
    assert refused.returncode == 2 and refused.stderr.count("\n") == 1 and "no events.jsonl" in refused.stderr
    assert "Traceback" not in refused.stderr

    again = [
        "review",
        str(folder),
        "--out",
        str(out),
        "--config",
        str(config),
        "--fps",
        "2",
        "--width",
        "320",
    ]
    (out / "webcam.webm").write_bytes(b"an earlier review's video")  # of a VP9 session, say
    refused = program(*again)
    assert refused.returncode == 2 and refused.stderr.count("\n") == 1 and "--force" in refused.stderr
    assert (out / "webcam.webm").is_file() and (out / "review.html").read_text(encoding="utf-8") == page
    done = program(*again, "--force")
    assert done.returncode == 0, done.stderr[-2000:]
    assert {p.name for p in out.iterdir()} == {"review.html", "webcam.mp4", "robot.mp4", "screen.mp4"}
    assert decoded_frames(out / "robot.mp4")[0][1].shape[1] == 320  # drawn again, at the new width
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no half-written folder left
    (out / "notes.txt").write_text("a researcher's notes", encoding="utf-8")
    refused = program(*again, "--force")
    assert refused.returncode == 2 and "notes.txt, not a review" in refused.stderr
    assert (out / "notes.txt").is_file()  # never removed


@pytest.mark.slow
@pytest.mark.skipif(not CHROMIUM.exists() and not os.environ.get("CI"), reason=f"{CHROMIUM} not installed")
def test_in_chromium_the_videos_play_and_a_click_on_a_guess_seeks_every_video_there(
    filmed: tuple[Path, Path], tmp_path: Path
) -> None:
    config, folder = filmed
    out = tmp_path / "review"
    assert program("review", str(folder), "--out", str(out), "--config", str(config), "--fps", "5",
                   "--width", "480").returncode == 0  # fmt: skip
    guess = next(e for e in read_events(folder) if e["type"] == "guess")
    frames = decoded_frames(out / "webcam.mp4")
    expected = next(p for t, p in reversed(frames) if t <= guess["t"] + 1e-3)  # the frame showing then
    result = asyncio.run(_browse(out / "review.html", guess["t"]))
    assert result["errors"] == [] and result["count"] == 3
    assert all(d > 0 for d in result["durations"]) and result["first"] == "webcam"
    assert all(t > 0.3 for t in result["played"])  # each advanced while playing
    assert all(abs(t - guess["t"]) < 0.25 for t in result["seeked"])
    shown = np.array(result["pixels"], dtype=float).reshape(240, 320, 4)[:, :, :3]
    diff = np.abs(shown - expected[:, :, ::-1].astype(float)).mean()  # RGB in the browser, BGR decoded
    assert diff < 6.0, diff  # the webcam's picture of that moment (compression aside)
    assert result["now"] == f"{guess['t']:.1f} s"


async def _browse(page_path: Path, t: float) -> dict[str, Any]:
    from playwright.async_api import async_playwright

    async with async_playwright() as p:
        # The page is opened as a researcher opens it, from its file; reading its video's pixels back
        # (a canvas) needs file pages to count as one origin.
        browser = await p.chromium.launch(
            executable_path=str(CHROMIUM), args=[*ARGS, "--allow-file-access-from-files"]
        )
        try:
            page = await browser.new_page()
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            await page.goto(page_path.as_uri())
            await page.wait_for_function(
                "() => [...document.querySelectorAll('video')].every(v => v.readyState >= 2)", timeout=30_000
            )
            info = await page.evaluate(
                """async () => {
                  const vs = window.review.videos;
                  const r = {count: vs.length, durations: vs.map(v => v.duration),
                             first: vs[0].dataset.title};
                  await vs[0].play();
                  await new Promise(res => setTimeout(res, 1500));
                  vs[0].pause();
                  r.played = vs.map(v => v.currentTime);
                  return r;
                }"""
            )
            await page.click(f"#items li.guess[data-t='{round(t, 3)}']")
            await page.wait_for_function(
                "() => window.review.videos.every(v => !v.seeking && v.readyState >= 2)", timeout=30_000
            )
            info["seeked"] = await page.evaluate("() => window.review.videos.map(v => v.currentTime)")
            info["pixels"] = await page.evaluate(
                """() => { const v = window.review.videos[0]; const c = document.createElement('canvas');
                  c.width = v.videoWidth; c.height = v.videoHeight; const g = c.getContext('2d');
                  g.drawImage(v, 0, 0); return Array.from(g.getImageData(0, 0, c.width, c.height).data); }"""
            )
            info["now"] = await page.inner_text("#clock")
            info["errors"] = errors
            return info
        finally:
            await browser.close()


def test_timeline_items_carry_the_guess_its_hint_and_the_operator() -> None:
    from avantsatie.review.timeline import timeline

    events = [
        {"t": 1.0, "type": "guess", "level": 1, "part": 1, "note_number": 1, "played_name": "C5",
         "distance": 2, "assessment": "hot"},
        {"t": 1.0, "type": "robot", "gaze": "face", "key": None, "expression": "warm", "nod": False},
        {"t": 3.0, "type": "operator", "action": "pause", "detail": "paused"},
        {"t": 2.0, "type": "robot", "expression": "neutral", "nod": True},
    ]  # fmt: skip
    items = [(i.t_s, i.kind, i.label, i.tone) for i in timeline(events)]
    assert items == [
        (1.0, "guess", "L1 P1 #1: C5 (Hot, 2 st) → warm", "hot"),
        (2.0, "nod", "nod", ""),
        (3.0, "operator", "operator: pause (paused)", ""),
    ]
    _ = json.dumps([i.as_dict() for i in timeline(events)])
