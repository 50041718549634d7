"""A full disk mid-session: the robot goes safe, the screen says the installation is out of order, one
line on stderr names the folder and says it is full, exit 1, no traceback; no file is left torn."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pygame
import pytest

from avantsatie.config import DEFAULT_CONFIG, Condition, load_config
from avantsatie.errors import DiskFull
from avantsatie.files import write_atomic
from avantsatie.game.session import SessionLog, read_events
from avantsatie.messages import DeviceStatus, ScreenKind, ScreenState
from avantsatie.screen.draw import draw_screen
from avantsatie.screen.layout import FontBook
from avantsatie.screen.projector import ROBOT_VIEW_ASPECT
from avantsatie.screen.texts import texts_for
from avantsatie.study.plan import Status, StudyPlan, parse_plan
from tests.conftest import REPO, SUBPROCESS_ENV, WriteConfig

HARNESS = str(REPO / "tests" / "disk_full_harness.py")


class FullAfter:
    """`os.write` that lets `budget` more bytes through (the last write cut short), then fails: ENOSPC."""

    def __init__(self, budget: int) -> None:
        self.budget = budget
        self._write = os.write

    def __call__(self, fd: int, data: bytes | memoryview) -> int:
        if self.budget <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        written = self._write(fd, bytes(data[: self.budget]))
        self.budget -= written
        return written


def test_a_full_disk_mid_line_leaves_every_whole_event_and_no_torn_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    log = SessionLog.create(tmp_path, "P01", "erik", 1, "digest", durable=False)
    for i in range(3):
        log.write("guess", float(i), note=60 + i)
    monkeypatch.setattr(os, "write", FullAfter(10))  # the 4th line gets 10 bytes in, then the disk is full
    with pytest.raises(DiskFull, match=rf"{tmp_path} is full \(no space left on device\)"):
        log.write("guess", 3.0, note=63)
    log.write("session_end", 4.0)  # after the disk filled up: dropped and counted, not raised again
    monkeypatch.undo()
    log.close()
    raw = (log.folder / "events.jsonl").read_bytes()
    assert raw.endswith(b"\n") and raw.count(b"\n") == 3  # truncated back to the last whole event
    assert [e["note"] for e in read_events(log.folder)] == [60, 61, 62]
    assert (log.count, log.dropped) == (3, 2)


def test_a_summary_the_full_disk_refuses_leaves_the_old_one_whole_and_no_temp_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    log = SessionLog.create(tmp_path, "P01", "erik", 1, "digest", durable=False)
    first = log.write_summary([], completed=False, exit_reason="first")
    monkeypatch.setattr(os, "write", FullAfter(40))
    with pytest.raises(DiskFull):
        log.write_summary([], completed=True, exit_reason="second, which does not fit")
    monkeypatch.undo()
    assert json.loads(first.read_text(encoding="utf-8"))["exit_reason"] == "first"
    assert sorted(p.name for p in log.folder.iterdir()) == ["events.jsonl", "summary.json"]
    log.close()


def test_the_plan_the_full_disk_refuses_is_the_old_plan(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    plan = StudyPlan.create(tmp_path / "study", 3, list(Condition), seed=1)
    before = plan.path.read_text(encoding="utf-8")
    monkeypatch.setattr(os, "write", FullAfter(30))
    with pytest.raises(OSError, match="No space left"):
        plan.take_next()
    monkeypatch.undo()
    assert plan.path.read_text(encoding="utf-8") == before
    assert [p.name for p in plan.folder.iterdir() if p.name.endswith(".tmp")] == []
    with pytest.raises(OSError, match="No space left"):  # and write_atomic itself, for any file
        monkeypatch.setattr(os, "write", FullAfter(3))
        write_atomic(plan.path, "participant,condition,status\n")
    monkeypatch.undo()
    assert plan.path.read_text(encoding="utf-8") == before


def test_the_out_of_order_screen_hides_the_game_and_says_so() -> None:
    config = load_config(DEFAULT_CONFIG)
    pygame.font.init()
    surface = pygame.Surface((480, 270))
    texts, fonts = texts_for(config, "en"), FontBook()
    drawn = draw_screen(
        surface, ScreenState(ScreenKind.GUESSING), DeviceStatus(out_of_order=True), texts, fonts
    )
    assert drawn.screen == [] and drawn.overlay and not drawn.overflows
    other = pygame.Surface((480, 270))
    draw_screen(other, ScreenState(ScreenKind.CLOSING), DeviceStatus(out_of_order=True), texts, fonts)
    assert pygame.image.tobytes(surface, "RGB") == pygame.image.tobytes(other, "RGB")  # no game behind it
    plain = pygame.Surface((480, 270))
    draw_screen(plain, ScreenState(ScreenKind.GUESSING), DeviceStatus(), texts, fonts)
    assert pygame.image.tobytes(surface, "RGB") != pygame.image.tobytes(plain, "RGB")


# ---- through the real program ---------------------------------------------------------------------
@contextlib.contextmanager
def small_tmpfs(folder: Path, size_kb: int) -> Iterator[Path]:
    folder.mkdir()
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size_kb}k", "tmpfs", str(folder)], capture_output=True
    )
    if done.returncode != 0:
        pytest.skip(
            f"cannot mount a tmpfs here ({done.stderr.decode().strip()}): the injected case covers it"
        )
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], check=False)


def fill(folder: Path, leave_kb: int) -> None:
    """Leave `leave_kb` free on the file system of `folder`."""
    stat = os.statvfs(folder)
    free = stat.f_bavail * stat.f_frsize
    (folder / "filler").write_bytes(b"\0" * max(0, free - leave_kb * 1024))


@pytest.mark.slow
@pytest.mark.parametrize("how", ["tmpfs", "injected"])
def test_run_on_a_disk_that_fills_up_mid_session(tmp_path: Path, write_config: WriteConfig, how: str) -> None:
    config = write_config()
    goals, frames = tmp_path / "goals.csv", tmp_path / "frames"
    env = {**SUBPROCESS_ENV, "AVANTSATIE_TEST_GOALS": str(goals)}
    with contextlib.ExitStack() as stack:
        if how == "tmpfs":
            disk = stack.enter_context(small_tmpfs(tmp_path / "disk", 256))
        else:
            disk = tmp_path / "disk"
            disk.mkdir()
        study, sessions = disk / "study", disk / "sessions"
        done = subprocess.run(
            [sys.executable, "-m", "avantsatie", "study", "new", str(study), "--participants", "3"],
            env=SUBPROCESS_ENV,
            capture_output=True,
        )
        assert done.returncode == 0, done.stderr
        plan_before = (study / "assignment.csv").read_text(encoding="utf-8")
        if how == "tmpfs":
            fill(disk, leave_kb=24)
        else:
            env |= {"AVANTSATIE_TEST_FULL_AFTER": str(24 * 1024), "AVANTSATIE_TEST_FULL_DIR": str(disk)}
        run = subprocess.run(
            [
                sys.executable, HARNESS, "run", "--config", str(config), "--sim", "--headless",
                "--autoplay", "trial-and-error", "--seed", "2", "--speed", "30", "--study", str(study),
                "--sessions", "0", "--session-dir", str(sessions), "--record", str(frames),
            ],
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )  # fmt: skip
        assert run.returncode == 1, run.stderr
        assert "Traceback" not in run.stderr and "Logging error" not in run.stderr
        full = [line for line in run.stderr.splitlines() if "full" in line or "no space" in line.lower()]
        assert len(full) == 1 and str(sessions) in full[0] and "is full" in full[0], run.stderr
        folders = sorted(p for p in sessions.iterdir() if p.is_dir())  # the disk fills in one of them
        for folder in folders:
            assert (folder / "events.jsonl").read_bytes().endswith(b"\n")  # no torn line
            assert read_events(folder)[0]["type"] == "session_start"
            if (folder / "summary.json").exists():
                json.loads((folder / "summary.json").read_text(encoding="utf-8"))  # whole, or absent
        assert len(read_events(folders[-1])) > 20
        rows = parse_plan((study / "assignment.csv").read_text(encoding="utf-8"), study / "assignment.csv")
        assert len(rows) == 3 and plan_before.count("unused") == 3  # old or new, never half
        last = rows[
            len(folders) - 1
        ]  # the session the disk filled up in: running if its outcome found no room
        assert last.status in (Status.RUNNING, Status.FAILED), rows
        assert not [p for p in disk.rglob("*.tmp")]
    lines = goals.read_text(encoding="utf-8").splitlines()
    header, final = lines[0].split(","), lines[-1].split(",")
    assert [v for h, v in zip(header, final, strict=True) if h.endswith("_torque")] == ["0"] * 5  # safe
    last_frame = sorted(frames.glob("frame_*.png"))[-1]
    assert out_of_order_shown(last_frame, config)


def out_of_order_shown(png: Path, config_path: Path) -> bool:
    """The projector's part of the last recorded frame is the out-of-order screen, pixel for pixel."""
    config = load_config(config_path)
    frame = pygame.image.load(str(png))
    height = frame.get_height()
    width = frame.get_width() - min(frame.get_width() // 2, round(height * ROBOT_VIEW_ASPECT))
    pygame.font.init()
    expected = pygame.Surface((width, height))
    draw_screen(
        expected,
        ScreenState(ScreenKind.START),
        DeviceStatus(out_of_order=True),
        texts_for(config, None),
        FontBook(),
    )
    shown = frame.subsurface(pygame.Rect(0, 0, width, height))
    return bool(pygame.image.tobytes(shown, "RGB") == pygame.image.tobytes(expected, "RGB"))
