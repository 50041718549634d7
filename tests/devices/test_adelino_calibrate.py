"""`servos calibrate` through the simulated board with scripted keystrokes: jogs, sets, writes the file."""

from __future__ import annotations

import asyncio
import dataclasses
import math
import subprocess
import sys
from collections.abc import AsyncIterator
from pathlib import Path

import pytest

from avantsatie.config import DEFAULT_CONFIG, AdelinoJointConfig, load_config
from avantsatie.devices.servos import adelino_board
from avantsatie.devices.servos.adelino_calibrate import (
    CALIBRATION_KEYS,
    CalibrationSession,
    JointDraft,
    run_calibration,
)


def adelino_copy(tmp_path: Path) -> Path:
    path = tmp_path / "adelino.toml"
    path.write_text(DEFAULT_CONFIG.with_name("adelino.toml").read_text(encoding="utf-8"), encoding="utf-8")
    return path


async def scripted(keys: str) -> AsyncIterator[str]:
    for key in keys:
        yield key


def test_a_draft_reads_and_writes_exactly_the_configs_calibration_keys() -> None:
    joint = load_config(DEFAULT_CONFIG.with_name("adelino.toml")).servos.joints[2]
    assert isinstance(joint, AdelinoJointConfig)
    assert tuple(f.name for f in dataclasses.fields(JointDraft)) == CALIBRATION_KEYS
    draft = dataclasses.asdict(JointDraft.from_config(joint))
    assert draft == {key: getattr(joint, key) for key in CALIBRATION_KEYS}


def test_the_keys_make_a_calibration() -> None:
    session = CalibrationSession([JointDraft(1500, 600.0, 600.0, False, -1.5, 1.5) for _ in range(5)])
    session.handle("2")
    for _ in range(3):
        session.handle("-")  # 10 µs steps
    assert session.pulses[1] == 1470
    session.handle("c")
    session.handle(">")  # 25 µs
    for _ in range(40):
        session.handle("-")
    assert session.pulses[1] == 470 + 30  # the firmware's floor, 500 µs
    message = session.handle("p")  # +90° lies below the centre: the servo is inverted
    assert session.drafts[1].inverted and session.drafts[1].pwm_per_rad_pos == round(970 / (math.pi / 2), 1)
    assert "inverted = True" in message
    session.handle("+")
    session.handle("u")
    assert session.drafts[1].max_rad == pytest.approx(session.drafts[1].to_rad(525), abs=1e-4)
    assert session.handle("q").endswith("(unwritten changes dropped)") and session.done


async def test_calibrate_jogs_the_simulated_board_and_writes_only_the_calibration(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = adelino_copy(tmp_path)
    before = path.read_text(encoding="utf-8")
    config = load_config(path)
    seen: list[tuple[int, ...]] = []
    original = adelino_board.AdelinoBoard.write_widths

    async def spy(self: adelino_board.AdelinoBoard, widths: object) -> tuple[int, ...]:
        sent = await original(self, widths)  # type: ignore[arg-type]
        await asyncio.sleep(0.005)  # the frame crosses the pty
        seen.append(tuple(self.peer.target_us) if self.peer is not None else ())  # type: ignore[attr-defined]
        return sent

    monkeypatch.setattr(adelino_board.AdelinoBoard, "write_widths", spy)
    lines: list[str] = []
    code = await run_calibration(config, scripted("3++++c" + "+" * 50 + "p" + "wq"), lines.append, sim=True)
    assert code == 0, lines
    assert any(f"calibration written to {path}" in line for line in lines)
    assert max(s[2] for s in seen) >= 1525 + 40 + 400  # the simulated J3 really was jogged
    after = path.read_text(encoding="utf-8")
    joints = load_config(path).servos.joints
    assert all(isinstance(j, AdelinoJointConfig) for j in joints)
    assert joints[2].center_pwm == 1565 and joints[2].pwm_per_rad_pos == round(500 / (math.pi / 2), 1)
    assert joints[0] == load_config(DEFAULT_CONFIG.with_name("adelino.toml")).servos.joints[0]
    for line in before.splitlines():  # every comment and every other line is kept
        if line.startswith("#") or not any(
            k in line for k in ("center_pwm", "pwm_per_rad", "min_rad", "max_rad")
        ):
            assert line in after.splitlines(), line
    proc = subprocess.run(
        [sys.executable, "-m", "avantsatie", "check", "--config", str(path)], capture_output=True
    )
    assert proc.returncode == 0, proc.stderr


def test_the_authors_file_keeps_pos_and_neg_by_the_pulses_side_and_is_read_as_it_means() -> None:
    from avantsatie.devices.servos.adelino_calibration import JointCalibration

    # An inverted joint: +1 rad lies below the centre. The author's file names that side "neg".
    authors = AdelinoJointConfig(center_pwm=1500, pwm_per_rad_pos=700.0, pwm_per_rad_neg=600.0, inverted=True)
    ours = JointCalibration.from_config("j", authors, "pulse")
    assert ours.to_pulse_us(1.0) == 1500 - 600 and ours.to_pulse_us(-1.0) == 1500 + 700
    as_ours = JointCalibration.from_config("j", authors, "angle")  # the same numbers, read as ours
    assert as_ours.to_pulse_us(1.0) == 1500 - 700
    upright = authors.model_copy(update={"inverted": False})  # not inverted: both conventions agree
    assert JointCalibration.from_config("j", upright, "pulse") == JointCalibration.from_config("j", upright)
    draft = JointDraft.from_config(authors, "pulse")
    assert (draft.pwm_per_rad_pos, draft.pwm_per_rad_neg) == (600.0, 700.0)  # ours: by the angle's side
    assert draft.in_file("pulse")["pwm_per_rad_pos"] == 700.0  # written back as the author's file keeps it
