"""Shared fixtures: configs written to a temp folder, the simulated piano reset between tests; what the
tests that run the program in a subprocess share (its environment, a short two-level game)."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest

from avantsatie.config import DEFAULT_CONFIG, PACKAGE_DATA

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

REPO = Path(__file__).resolve().parent.parent
CONFIG_TEXT = DEFAULT_CONFIG.read_text(encoding="utf-8")
ADELINO_CONFIG = DEFAULT_CONFIG.with_name("adelino.toml")

# The program in a subprocess: headless, silent, this checkout's package.
SUBPROCESS_ENV = {
    **os.environ,
    "SDL_VIDEODRIVER": "dummy",
    "SDL_AUDIODRIVER": "dummy",
    "PYGAME_HIDE_SUPPORT_PROMPT": "1",
    "PYTHONPATH": str(REPO),
}
# A whole game in a few dozen seconds: two one-part levels (`write_config(FAST_GAME, scores=SHORT_SCORES)`).
SHORT_SCORES = {
    "level_one": 'title = "Level One"\ncomposer = "Test"\n[[parts]]\nnotes = ["E4", "A4"]\n',
    "level_two": 'title = "Level Two"\ncomposer = "Test"\n[[parts]]\nnotes = ["F#4", "C5"]\n',
}
FAST_GAME = {
    'pieces = ["ode_to_joy", "gymnopedie_1"]': 'pieces = ["level_one", "level_two"]',
    "instruction_page_s = 7.0": "instruction_page_s = 2.0",
    "level_transition_s = 4.0": "level_transition_s = 2.0",
    "closing_s = 8.0": "closing_s = 2.0",
    'highest_note = "C6"': 'highest_note = "C5"',
}

# A one-part, two-note piece and a game around it of a few seconds: a day of sessions in one test.
TINY = 'title = "Tiny"\ncomposer = "Test"\ntempo_bpm = 240\n\n[[parts]]\nnotes = ["E4", "G4"]\n'
SHORT = {
    'pieces = ["ode_to_joy", "gymnopedie_1"]': 'pieces = ["tiny"]',
    "instruction_pages = 3": "instruction_pages = 1",
    "instruction_page_s = 7.0": "instruction_page_s = 1.0",
    "closing_s = 8.0": "closing_s = 1.0",
    "level_transition_s = 4.0": "level_transition_s = 1.0",
    "abandon_after_s = 120.0": "abandon_after_s = 60.0",
}

WriteConfig = Callable[..., Path]


@pytest.fixture
def write_config(tmp_path: Path) -> WriteConfig:
    """Write config.toml (with text replacements and additions) and a scores folder into tmp_path.

    `scores` maps a piece name to its TOML text; without it the repository's scores are copied. `base` is
    the shipped config to start from (default config.toml; ADELINO_CONFIG for the Adelino board).
    """

    def write(
        replace: dict[str, str] | None = None,
        append: str = "",
        scores: dict[str, str] | None = None,
        name: str = "config.toml",
        base: Path = DEFAULT_CONFIG,
    ) -> Path:
        text = base.read_text(encoding="utf-8")
        for old, new in (replace or {}).items():
            assert old in text, f"test setup: {old!r} not in {base.name}"
            text = text.replace(old, new, 1)
        folder = tmp_path / "scores"
        folder.mkdir(exist_ok=True)
        if scores is None:
            for file in (PACKAGE_DATA / "assets" / "scores").glob("*.toml"):
                (folder / file.name).write_text(file.read_text(encoding="utf-8"), encoding="utf-8")
        else:
            for piece, body in scores.items():
                (folder / f"{piece}.toml").write_text(body, encoding="utf-8")
        text = text.replace('scores_dir = "assets/scores"', 'scores_dir = "scores"')
        text = text.replace(
            'ebps_table = "assets/robot/ebps.toml"', f'ebps_table = "{PACKAGE_DATA}/assets/robot/ebps.toml"'
        )
        path = tmp_path / name
        path.write_text(text + append, encoding="utf-8")
        return path

    return write


@pytest.fixture(autouse=True)
def _fresh_sim_piano() -> None:
    from avantsatie.devices.piano import sim as sim_piano

    sim_piano.reset()
