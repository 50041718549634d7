"""`run`'s command-line values are input too: checked before anything opens or moves.

Each check returns one line, `--option: what is wrong (expected …)`, or None; `cli.cmd_run` prints it and
exits 2. Nothing here creates a file or a folder: a refused run leaves no half-made session behind.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from pathlib import Path

from avantsatie.config import Backend, Config


def speed_factor(text: str) -> float:
    """argparse type of `--speed`: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number (expected a number > 0)") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed (expected a finite number > 0)")
    return value


def real_robot_speed(config: Config, servo_port: str | None, speed: float) -> str | None:
    """docs/design.md §8 ◆: a real servo bus runs in real time only (the robot runs on the game clock)."""
    if speed == 1.0:
        return None
    real = f"--servo-port {servo_port}" if servo_port is not None else None
    if real is None and config.servos.backend is Backend.REAL:
        real = f'servos.backend = "real" in {config.source}'
    if real is None:
        return None
    return (
        f"--speed: {speed:g} with a real robot ({real}) is not allowed (expected --speed 1: a real robot is"
        " never sped up)"
    )


def unwritable_folder(path: Path, option: str) -> str | None:
    """Why `path` cannot become (or be) a writable folder, or None; creates nothing that stays."""
    existing = path
    while not existing.exists():  # the nearest ancestor that exists: where mkdir would start
        if existing.parent == existing:
            break
        existing = existing.parent
    if not existing.is_dir():
        what = "is a file" if existing == path else f"is under {existing}, which is a file"
        return f"{option}: {path} {what} (expected a folder it can write in)"
    try:
        fd, probe = tempfile.mkstemp(prefix=".avantsatie-probe-", dir=existing)
    except OSError as err:
        why = f"cannot write in {existing}: {err.strerror}"
        return f"{option}: {path}: {why} (expected a folder it can write in)"
    os.close(fd)
    os.unlink(probe)
    return None
