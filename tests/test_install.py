"""Installs like a product (docs/design.md §8 ◆): `init DIR` gives an editable installation; a non-editable
install runs from any directory with the packaged default config, and sessions go to ./sessions."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from avantsatie.cli import main
from avantsatie.config import PACKAGE_DATA
from tests.conftest import REPO

PIECE = """title = "Frère Jacques"
composer = "Traditional"
tempo_bpm = 100

[[parts]]
notes = ["C4", "D4", "E4", "C4"]
"""


def test_init_writes_an_editable_installation_where_a_new_piece_is_found(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    inst = tmp_path / "inst"
    assert main(["init", str(inst)]) == 0
    config = inst / "config.toml"
    assert sorted(p.name for p in (inst / "assets" / "scores").iterdir()) == [
        "gymnopedie_1.toml",
        "ode_to_joy.toml",
    ]
    assert config.read_text(encoding="utf-8") == (PACKAGE_DATA / "config.toml").read_text(encoding="utf-8")
    assert main(["check", "--config", str(config)]) == 0
    (inst / "assets" / "scores" / "frere_jacques.toml").write_text(PIECE, encoding="utf-8")
    text = config.read_text(encoding="utf-8")
    config.write_text(
        text.replace('pieces = ["ode_to_joy", "gymnopedie_1"]', 'pieces = ["ode_to_joy", "frere_jacques"]'),
        encoding="utf-8",
    )
    capsys.readouterr()
    assert main(["check", "--config", str(config)]) == 0
    assert "Frère Jacques" in capsys.readouterr().out


def test_a_piece_missing_from_the_installation_is_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    inst = tmp_path / "inst"
    assert main(["init", str(inst)]) == 0
    config = inst / "config.toml"
    text = config.read_text(encoding="utf-8")
    config.write_text(text.replace('"gymnopedie_1"]', '"gymnopedie_2"]'), encoding="utf-8")
    capsys.readouterr()
    assert main(["check", "--config", str(config)]) == 2
    err = capsys.readouterr().err
    assert f"{config.resolve()}: game.pieces: no score" in err and "gymnopedie_2" in err


def test_init_never_overwrites_a_config(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "config.toml").write_text("# mine\n", encoding="utf-8")
    assert main(["init", str(tmp_path)]) == 2
    assert "already exists" in capsys.readouterr().err
    assert (tmp_path / "config.toml").read_text(encoding="utf-8") == "# mine\n"


@pytest.mark.slow
def test_a_non_editable_install_runs_from_any_directory(tmp_path: Path) -> None:
    target, elsewhere = tmp_path / "site", tmp_path / "elsewhere"
    elsewhere.mkdir()
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(target), str(REPO)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    env = {**os.environ, "PYTHONPATH": str(target), "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy"}
    where = subprocess.run(
        [sys.executable, "-c", "import avantsatie.config as c; print(c.DEFAULT_CONFIG)"],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    assert where.startswith(str(target)), where  # the installed copy, not the checkout
    check = subprocess.run(
        [sys.executable, "-m", "avantsatie", "check"], cwd=elsewhere, env=env, capture_output=True, text=True
    )
    assert check.returncode == 0, check.stderr
    assert check.stdout.startswith(where)
    run = subprocess.Popen(
        [sys.executable, "-m", "avantsatie", "run", "--sim", "--headless", "--autoplay", "perfect"],
        cwd=elsewhere,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        while not list((elsewhere / "sessions").glob("*/events.jsonl")) and time.monotonic() < deadline:
            time.sleep(0.1)
        run.send_signal(signal.SIGINT)
        out, err = run.communicate(timeout=60)
    finally:
        run.kill()
    assert run.returncode == 130, err
    (session,) = (p for p in (elsewhere / "sessions").iterdir() if p.is_dir())
    assert (session / "summary.json").exists() and str(session) in out
