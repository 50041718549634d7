"""`python -m avantsatie servos calibrate`: jog the Adelino's joints from the keyboard, write the calibration.

One joint at a time, in raw pulse widths (the calibration being made is not trusted yet): the others hold
their current centre. Keys:

    1..5   select joint J1..J5            + / -   jog by the step        < / >   step ÷ / × (1–100 µs)
    c      this pulse is 0 rad (centre)   p       this pulse is +90°     m       this pulse is −90°
    l      the lowest safe angle (min)    u       the highest safe angle (max)
    w      write [[servos.joints]] into the config file (comments and the rest of the file kept)
    q      quit (unwritten changes are dropped, and said so)

`p`/`m` give the µs per radian on each side (and `inverted` when +90° lies below the centre); `l`/`u` give
min_rad/max_rad through them. The file is edited with tomlkit, which keeps every other line as it was.
The pure part is `CalibrationSession` (keys → pulses and calibration); `run_calibration` drives the board.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import math
import os
import sys
import termios
import tty
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, replace
from pathlib import Path

import tomlkit

from avantsatie.clock import MonotonicClock
from avantsatie.config import AdelinoJointConfig, Backend, Config, load_config
from avantsatie.devices.servos import adelino_protocol as ap
from avantsatie.errors import EXIT_CONFIG, ConfigError, DeviceError

STEPS_US = (1, 5, 10, 25, 50, 100)
QUARTER_TURN_RAD = math.pi / 2
# The keys of a `[[servos.joints]]` table that the calibration makes (a JointDraft's fields, in order).
CALIBRATION_KEYS = ("center_pwm", "pwm_per_rad_pos", "pwm_per_rad_neg", "inverted", "min_rad", "max_rad")


@dataclass(frozen=True, slots=True)
class JointDraft:
    """One joint's calibration as it is being made (named as in the config: it is written back there)."""

    center_pwm: int
    pwm_per_rad_pos: float
    pwm_per_rad_neg: float
    inverted: bool
    min_rad: float
    max_rad: float

    @classmethod
    def from_config(cls, joint: AdelinoJointConfig) -> JointDraft:
        return cls(*(getattr(joint, key) for key in CALIBRATION_KEYS))

    def to_rad(self, pulse_us: int) -> float:
        offset = (self.center_pwm - pulse_us) if self.inverted else (pulse_us - self.center_pwm)
        return offset / (self.pwm_per_rad_pos if offset >= 0 else self.pwm_per_rad_neg)


class CalibrationSession:
    """The keys' meaning, without I/O: which joint, the pulse each joint is at, the drafts."""

    def __init__(self, drafts: list[JointDraft]) -> None:
        self.drafts = drafts
        self.pulses = [d.center_pwm for d in drafts]
        self.joint = 0
        self.step_index = 2
        self.dirty = False
        self.done = False

    @property
    def step_us(self) -> int:
        return STEPS_US[self.step_index]

    def handle(self, key: str) -> str:
        """Apply one key; returns a line saying what happened (the terminal shows it)."""
        j, draft, pulse = self.joint, self.drafts[self.joint], self.pulses[self.joint]
        if key in "12345" and key:
            self.joint = int(key) - 1
            return f"J{self.joint + 1} selected at {self.pulses[self.joint]} µs"
        if key in ("+", "="):
            return self._jog(+self.step_us)
        if key in ("-", "_"):
            return self._jog(-self.step_us)
        if key in ("<", ">"):
            delta = 1 if key == ">" else -1
            self.step_index = min(len(STEPS_US) - 1, max(0, self.step_index + delta))
            return f"step {self.step_us} µs"
        if key == "c":
            return self._set(j, replace(draft, center_pwm=pulse), f"J{j + 1} centre = {pulse} µs")
        if key in ("p", "m"):
            offset = pulse - draft.center_pwm
            if abs(offset) < 50:
                return f"J{j + 1}: {pulse} µs is too near the centre {draft.center_pwm} µs for ±90° (jog on)"
            scale = abs(offset) / QUARTER_TURN_RAD
            inverted = (offset < 0) if key == "p" else (offset > 0)
            field = "pwm_per_rad_pos" if key == "p" else "pwm_per_rad_neg"
            if key == "p":
                changed = replace(draft, inverted=inverted, pwm_per_rad_pos=round(scale, 1))
            else:
                changed = replace(draft, inverted=inverted, pwm_per_rad_neg=round(scale, 1))
            return self._set(j, changed, f"J{j + 1} {field} = {scale:.1f} µs/rad, inverted = {inverted}")
        if key in ("l", "u"):
            angle = round(draft.to_rad(pulse), 4)
            field = "min_rad" if key == "l" else "max_rad"
            changed = replace(draft, min_rad=angle) if key == "l" else replace(draft, max_rad=angle)
            if changed.min_rad >= changed.max_rad:
                return (
                    f"J{j + 1}: {field} {angle} rad would not leave min_rad below max_rad (jog the other way)"
                )
            return self._set(j, changed, f"J{j + 1} {field} = {angle} rad ({math.degrees(angle):.1f}°)")
        if key == "q":
            self.done = True
            return "quit" + (" (unwritten changes dropped)" if self.dirty else "")
        return (
            f"key {key!r}: 1-5 joint, +/- jog, </> step, c centre, p +90°, m -90°, l min, u max,"
            " w write, q quit"
        )

    def _jog(self, delta: int) -> str:
        j = self.joint
        self.pulses[j] = min(ap.PULSE_MAX_US, max(ap.PULSE_MIN_US, self.pulses[j] + delta))
        return (
            f"J{j + 1} at {self.pulses[j]} µs ({math.degrees(self.drafts[j].to_rad(self.pulses[j])):+.1f}°)"
        )

    def _set(self, joint: int, draft: JointDraft, message: str) -> str:
        self.drafts[joint] = draft
        self.dirty = True
        return message


def write_calibration(path: Path, drafts: list[JointDraft]) -> None:
    """Replace the calibration keys of each [[servos.joints]] table in place; everything else is kept.

    Raises:
        ConfigError: the file has not got one [[servos.joints]] table per joint.
    """
    document = tomlkit.parse(path.read_text(encoding="utf-8"))
    tables = document.get("servos", {}).get("joints")
    if tables is None or len(tables) != len(drafts):
        raise ConfigError(
            [f"{path}: servos.joints: not {len(drafts)} tables (expected one per joint to update)"]
        )
    for table, draft in zip(tables, drafts, strict=True):
        for key in CALIBRATION_KEYS:
            table[key] = getattr(draft, key)
    path.write_text(tomlkit.dumps(document), encoding="utf-8")


async def run_calibration(
    config: Config, keys: AsyncIterator[str], say: Callable[[str], None], *, sim: bool = False
) -> int:
    """Drive the board from `keys` until `q` (or the keys end); `w` writes the config file. Exit code."""
    from avantsatie.devices.servos.adelino_board import AdelinoBoard
    from avantsatie.devices.servos.factory import open_servo_bus

    servos = config.servos
    if sim:
        servos = servos.model_copy(update={"backend": Backend.SIM})
    drafts = [JointDraft.from_config(j) for j in servos.joints if isinstance(j, AdelinoJointConfig)]
    session = CalibrationSession(drafts)
    board = await open_servo_bus(servos, config.robot.joints, MonotonicClock())
    assert isinstance(board, AdelinoBoard)
    async with board:
        await board.start()
        held = board.last_state.widths_us if board.last_state is not None else ()
        say(f"board on {board.port}: it held {list(held)} µs; each joint now goes to its centre")
        await board.write_widths(session.pulses)
        say(session.handle("?"))
        async for key in keys:
            if key == "w":
                write_calibration(config.source, session.drafts)
                session.dirty = False
                say(f"calibration written to {config.source}")
            else:
                say(session.handle(key))
            await board.write_widths(session.pulses)
            if session.done or not board.online:
                break
        if not board.online:
            say(f"board offline: {board.offline_reason}")
            return 1
    return 0


async def _terminal_keys() -> AsyncIterator[str]:
    """Single key presses from the terminal, without Enter (raw mode, restored on exit)."""
    fd = sys.stdin.fileno()
    queue: asyncio.Queue[str] = asyncio.Queue()
    loop = asyncio.get_running_loop()
    saved = termios.tcgetattr(fd)
    tty.setcbreak(fd)
    loop.add_reader(fd, lambda: queue.put_nowait(os.read(fd, 1).decode(errors="ignore")))
    try:
        while True:
            yield await queue.get()
    finally:
        loop.remove_reader(fd)
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)


def add_servos_parser(
    sub: argparse._SubParsersAction, add_config: Callable[[argparse.ArgumentParser], None]
) -> None:
    servos = sub.add_parser(
        "servos",
        help="the servos: `servos calibrate` jogs the Adelino's joints and writes their calibration",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=__doc__.split("\n\n", 1)[1] if __doc__ else None,
    )
    actions = servos.add_subparsers(dest="servos_command", metavar="ACTION", required=True)
    calibrate = actions.add_parser(
        "calibrate",
        help="jog one joint at a time from the keyboard; `w` writes [[servos.joints]] into the config",
    )
    add_config(calibrate)
    calibrate.add_argument(
        "--sim", action="store_true", help="calibrate the simulated board (to try the keys)"
    )


def cmd_servos(args: argparse.Namespace, config_path: Callable[[Path | None], Path]) -> int:
    try:
        config = load_config(config_path(args.config))
    except ConfigError as err:
        for line in err.problems:
            print(line, file=sys.stderr)
        return EXIT_CONFIG
    if config.servos.protocol != "adelino":
        print(
            f'{config.source}: servos.protocol: {config.servos.protocol!r} (expected "adelino": only the'
            " Adelino board is calibrated here; Dynamixel servos use offset_deg and direction)",
            file=sys.stderr,
        )
        return EXIT_CONFIG
    if not sys.stdin.isatty():
        print("servos calibrate: needs a terminal to read single key presses", file=sys.stderr)
        return EXIT_CONFIG
    try:
        return asyncio.run(run_calibration(config, _terminal_keys(), print, sim=args.sim))
    except DeviceError as err:
        print(f"servos calibrate: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        with contextlib.suppress(Exception):
            print("interrupted: nothing written since the last w", file=sys.stderr)
        return 130
