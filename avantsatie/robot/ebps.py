"""Example-based posture synthesis (EBPS): authored postures per expression and gaze direction.

The paper's EBPS condition: for each expression, a table of postures for horizontal gaze directions
−70°…70° in 10° steps × vertical 0° and 80°; at run time the posture for a direction is only
*interpolated* between the nearest authored directions (bilinear in azimuth and elevation, clamped
to the table's range) — no IK. `build_table` derives a table from ERIK (each entry is ERIK's answer
for that expression and direction), `save_table` writes it as TOML that an animator can then edit
by hand, and `load_table` reads it back with `check`-style errors.

Directions: azimuth is the turn about +Y from +Z (forward), positive towards +X (the robot's left);
elevation is up from the horizontal plane.
"""

from __future__ import annotations

import functools
import itertools
import logging
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, TextIO

import numpy as np
import numpy.typing as npt

from avantsatie.config import Config, RobotConfig, read_toml
from avantsatie.errors import ConfigError
from avantsatie.messages import Expression, Vec3
from avantsatie.robot import Chain, Erik
from avantsatie.robot import rotations as rot
from avantsatie.robot.arrays import Floats
from avantsatie.robot.expressions import Expressions

logger = logging.getLogger(__name__)

FloatArray = npt.NDArray[np.float64]
Progress = Callable[[int, int], None]

FORMAT = "avantsatie-ebps"
VERSION = 1
AZIMUTHS_DEG: tuple[float, ...] = tuple(float(a) for a in range(-70, 71, 10))
ELEVATIONS_DEG: tuple[float, ...] = (0.0, 80.0)
_GRID_TOLERANCE_DEG = 1e-6
_LIMIT_TOLERANCE_DEG = 1e-6
_ENTRY_KEYS = ("azimuth_deg", "elevation_deg", "angles_deg")


class DirectionSolver(Protocol):
    """What the build needs of ERIK: a posture that keeps `posture_rad`'s shape and faces `target`."""

    def solve(self, posture_rad: object, target: object) -> Any: ...


def direction_angles(direction: Sequence[float]) -> tuple[float, float]:
    """(azimuth, elevation) in radians of a gaze direction in the robot frame."""
    x, y, z = (float(c) for c in direction)
    return math.atan2(x, z), math.atan2(y, math.hypot(x, z))


def direction_from_angles(azimuth_rad: float, elevation_rad: float) -> Vec3:
    """The unit direction with this azimuth and elevation."""
    c = math.cos(elevation_rad)
    return (c * math.sin(azimuth_rad), math.sin(elevation_rad), c * math.cos(azimuth_rad))


def _bracket(grid: FloatArray, value: float) -> tuple[int, int, float]:
    """Indices of the grid points around `value` (clamped to the grid) and the weight of the upper one."""
    if len(grid) == 1 or value <= grid[0]:
        return 0, 0, 0.0
    if value >= grid[-1]:
        last = len(grid) - 1
        return last, last, 0.0
    hi = int(np.searchsorted(grid, value, side="right"))
    lo = hi - 1
    return lo, hi, (value - grid[lo]) / (grid[hi] - grid[lo])


@dataclass(frozen=True, slots=True)
class EbpsTable:
    """Postures (radians) per expression on an azimuth × elevation grid: `postures[e][i_el, i_az, joint]`."""

    joints: tuple[str, ...]
    azimuths_rad: FloatArray
    elevations_rad: FloatArray
    postures: Mapping[Expression, FloatArray]

    def posture(self, expression: Expression, direction: Sequence[float]) -> FloatArray:
        """The posture for `expression` facing `direction`: bilinear between the 4 nearest entries."""
        azimuth, elevation = direction_angles(direction)
        a0, a1, wa = _bracket(self.azimuths_rad, azimuth)
        e0, e1, we = _bracket(self.elevations_rad, elevation)
        grid = self.postures[expression]
        low = (1.0 - wa) * grid[e0, a0] + wa * grid[e0, a1]
        high = (1.0 - wa) * grid[e1, a0] + wa * grid[e1, a1]
        return (1.0 - we) * low + we * high

    def blend(self, mix: Mapping[Expression, float], direction: Sequence[float]) -> FloatArray:
        """The weighted mix of the expressions' postures for `direction` (an expression crossfade)."""
        total = np.zeros(len(self.joints))
        for expression, weight in mix.items():
            if weight:
                total += weight * self.posture(expression, direction)
        return total


@functools.lru_cache(maxsize=32)
def mirror_signs(chain: Chain) -> FloatArray | None:
    """What ERIK's twist symmetry does to each joint above the base (1: kept, −1: negated), or None if the
    chain has no such symmetry (see `mirrored`).

    The symmetry is the chain's, not a posture's: half a turn of the base about its axis commutes with
    every joint parallel to that axis and reverses every perpendicular one, so the mirror's effector frame
    is the posture's own turned by π about the base axis, and it faces the same way for every posture or
    for none (whether that half turn keeps the effector's pointing axis). So it is checked once per chain
    by forward kinematics, on one posture, and kept (the branch keeper asks every tick).
    """
    base = chain.joints[0]
    if not base.is_twister:
        return None
    signs = []
    for joint in chain.joints[1:]:
        along = abs(float(np.dot(joint.axis, base.axis)))
        if along < 1e-9:
            signs.append(-1.0)
        elif along < 1.0 - 1e-9:
            return None
        else:
            signs.append(1.0)
    out = np.array(signs)
    out.flags.writeable = False
    posture = [0.3 + 0.1 * k for k in range(len(chain))]  # any posture: no joint at a special angle
    image = [posture[0] + math.pi, *(sign * a for sign, a in zip(signs, posture[1:], strict=True))]
    a, b = chain.effector_direction_of(posture), chain.effector_direction_of(image)
    return out if rot.dot(a, b) > 1.0 - 1e-9 else None


def mirrored(chain: Chain, angles_rad: FloatArray) -> FloatArray | None:
    """The other posture with the same shape in space: the base twister half a turn round and every joint
    above it that is perpendicular to its axis negated (ERIK's twist symmetry); None if the chain has no
    such symmetry (`mirror_signs`). Not clamped to the limits."""
    signs = mirror_signs(chain)
    if signs is None:
        return None
    out = np.array(angles_rad, dtype=np.float64)
    out[0] = math.remainder(out[0] + math.pi, 2.0 * math.pi)
    out[1:] *= signs
    return out


def _on_posture_branch(chain: Chain, angles_rad: FloatArray, posture_rad: FloatArray) -> FloatArray:
    """Of a solution and its mirror (clamped into the limits), the one bent like the expression posture.

    ERIK may answer a direction with either mirror image (near a base-yaw limit only one fits); every
    entry of a table must bend the same way, or interpolating between neighbours would average two
    opposite shapes. Where the posture's own image does not fit, its clamped version looks a little off
    the authored direction, as an animator's posture there would.
    """
    other = mirrored(chain, angles_rad)
    if other is None:
        return angles_rad
    bending = np.array([not j.is_twister for j in chain.joints])
    candidates = [angles_rad, chain.clamp(other)]
    return min(candidates, key=lambda c: float(np.linalg.norm((c - posture_rad)[bending])))


def build_table(
    solver: DirectionSolver,
    postures: Mapping[Expression, Floats],
    joints: Sequence[str],
    azimuths_deg: Sequence[float] = AZIMUTHS_DEG,
    elevations_deg: Sequence[float] = ELEVATIONS_DEG,
    progress: Progress | None = None,
    chain: Chain | None = None,
) -> EbpsTable:
    """Derive a table from ERIK: for each expression and authored direction, ERIK's solution.

    With `chain`, each entry is the solution's mirror image that bends like the expression posture, so
    the whole table bends one way (see `_on_posture_branch`). `progress(done, total)` is called after
    each entry (for a progress bar).
    """
    azimuths = np.radians(np.asarray(azimuths_deg, dtype=np.float64))
    elevations = np.radians(np.asarray(elevations_deg, dtype=np.float64))
    total = len(postures) * len(azimuths) * len(elevations)
    done = 0
    grids: dict[Expression, FloatArray] = {}
    for expression in Expression:
        if expression not in postures:
            raise ValueError(f"no posture for {expression.value} (expected one per expression)")
        posture = np.asarray(postures[expression], dtype=np.float64)
        grid = np.zeros((len(elevations), len(azimuths), len(joints)))
        for i, elevation in enumerate(elevations):
            for k, azimuth in enumerate(azimuths):
                solution = solver.solve(posture, direction_from_angles(float(azimuth), float(elevation)))
                angles = np.asarray(solution.angles_rad, dtype=np.float64)
                grid[i, k] = angles if chain is None else _on_posture_branch(chain, angles, posture)
                done += 1
                if progress is not None:
                    progress(done, total)
        grids[expression] = grid
    return EbpsTable(tuple(joints), azimuths, elevations, grids)


def _interpolation_residuals(
    chain: Chain, azimuth: float, rows: FloatArray, elevations: FloatArray, samples: int
) -> FloatArray:
    """Face direction minus wanted direction, for postures interpolated between consecutive rows."""
    out = []
    for i in range(len(elevations) - 1):
        for w in np.linspace(0.0, 1.0, samples + 1, endpoint=i == len(elevations) - 2):
            posture = (1.0 - w) * rows[i] + w * rows[i + 1]
            wanted = direction_from_angles(azimuth, float((1.0 - w) * elevations[i] + w * elevations[i + 1]))
            out.append(chain.forward(posture).effector_direction - np.asarray(wanted))
    return np.concatenate(out) if out else np.zeros(0)


def refine_for_interpolation(
    table: EbpsTable,
    chain: Chain,
    shape_weight: float = 0.1,
    samples: int = 8,
    iterations: int = 30,
    progress: Progress | None = None,
) -> EbpsTable:
    """Adjust each azimuth's column of postures so the postures *between* its rows face the in-between
    directions too, staying close to ERIK's answers (least squares, Gauss-Newton, within the limits).

    Joint angles do not interpolate into directions linearly: blending the 0° and 80° postures of a
    column can look 10–25° off at 40°. The paper's animators designed their postures for this; here
    the fit does it, trading `shape_weight` (rad of posture per unit of direction error) for accuracy.
    """
    count = len(table.joints)
    lo, hi = (
        np.tile(chain.min_rad, len(table.elevations_rad)),
        np.tile(chain.max_rad, len(table.elevations_rad)),
    )
    columns = len(table.postures) * len(table.azimuths_rad)
    done = 0
    refined: dict[Expression, FloatArray] = {}
    for expression, grid in table.postures.items():
        out = grid.copy()
        for k, azimuth in enumerate(table.azimuths_rad):
            start = grid[:, k, :].reshape(-1)

            def residuals(x: FloatArray, az: float = float(azimuth), x0: FloatArray = start) -> FloatArray:
                rows = x.reshape(-1, count)
                fit = _interpolation_residuals(chain, az, rows, table.elevations_rad, samples)
                return np.concatenate([fit, shape_weight * (x - x0)])

            x = start.copy()
            for _ in range(iterations):
                r = residuals(x)
                jacobian = np.empty((len(r), len(x)))
                for j in range(len(x)):
                    dx = np.zeros(len(x))
                    dx[j] = 1e-6
                    jacobian[:, j] = (residuals(x + dx) - r) / 1e-6
                step = np.linalg.lstsq(jacobian, -r, rcond=None)[0]
                x = np.clip(x + step, lo, hi)
                if float(np.linalg.norm(step)) < 1e-8:
                    break
            out[:, k, :] = x.reshape(-1, count)
            done += 1
            if progress is not None:
                progress(done, columns)
        refined[expression] = out
    return EbpsTable(table.joints, table.azimuths_rad, table.elevations_rad, refined)


def _number_list(values: FloatArray, decimals: int) -> str:
    return "[" + ", ".join(f"{round(float(v), decimals) + 0.0:.{decimals}f}" for v in values) + "]"


def table_to_toml(table: EbpsTable, source: str = "") -> str:
    """The table as commented TOML: one line per authored posture, angles in degrees."""
    lines = [
        "# EBPS posture table: example-based posture synthesis (the paper's EBPS condition).",
        "# For each expression, one posture per authored gaze direction: `angles_deg` holds one angle",
        "# per joint (in `joints` order, degrees). Azimuth turns about +Y from +Z (forward), positive",
        "# towards the robot's left (+X); elevation is up from the horizontal. At run time the posture",
        "# for a gaze direction is interpolated between the nearest authored directions (bilinear,",
        "# clamped to the table's range): no IK. Edit the angles by hand to author the postures;",
        "# `python -m avantsatie check` reports any problem with this file.",
    ]
    if source:
        lines.append(f"# Generated by `python -m avantsatie ebps build` from ERIK ({source}).")
    lines += [
        "",
        f'format = "{FORMAT}"',
        f"version = {VERSION}",
        "joints = [" + ", ".join(f'"{name}"' for name in table.joints) + "]",
        f"azimuths_deg = {_number_list(np.degrees(table.azimuths_rad), 1)}",
        f"elevations_deg = {_number_list(np.degrees(table.elevations_rad), 1)}",
    ]
    for expression in Expression:
        lines += ["", f"{expression.value} = ["]
        grid = table.postures[expression]
        for i, elevation in enumerate(table.elevations_rad):
            for k, azimuth in enumerate(table.azimuths_rad):
                az, el = math.degrees(azimuth), math.degrees(elevation)
                angles = _number_list(np.degrees(grid[i, k]), 3)
                lines.append(
                    f"    {{ azimuth_deg = {az:.1f}, elevation_deg = {el:.1f}, angles_deg = {angles} }},"
                )
        lines.append("]")
    return "\n".join(lines) + "\n"


def save_table(table: EbpsTable, path: Path, source: str = "") -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(table_to_toml(table, source), encoding="utf-8")


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _grid(data: dict[str, Any], key: str, file: Path, problems: list[str]) -> list[float] | None:
    values = data.get(key)
    if values is None:
        problems.append(f"{file}: {key}: missing (expected a list of angles in degrees, increasing)")
        return None
    if not isinstance(values, list) or not values or not all(_is_number(v) for v in values):
        problems.append(f"{file}: {key}: {values!r} is not a list of numbers (expected e.g. [0.0, 80.0])")
        return None
    if any(b <= a for a, b in itertools.pairwise(values)):
        problems.append(f"{file}: {key}: {values} is not increasing (expected strictly increasing angles)")
        return None
    return [float(v) for v in values]


def _index(grid: list[float], value: float) -> int | None:
    for i, g in enumerate(grid):
        if abs(g - value) <= _GRID_TOLERANCE_DEG:
            return i
    return None


def load_table(path: Path, robot: RobotConfig) -> EbpsTable:
    """Read and check a table written by `save_table` (or edited by hand) against the robot's joints.

    Raises:
        ConfigError: one `FILE: location: what is wrong (expected …)` line per problem.
    """
    data = read_toml(path)
    problems: list[str] = []
    known = ("format", "version", "joints", "azimuths_deg", "elevations_deg", *(e.value for e in Expression))
    for key in data:
        if key not in known:
            problems.append(f"{path}: {key}: unknown key (expected one of: {', '.join(known)})")
    if data.get("format") != FORMAT:
        problems.append(f'{path}: format: {data.get("format")!r} is not an EBPS table (expected "{FORMAT}")')
    if data.get("version") != VERSION:
        problems.append(f"{path}: version: {data.get('version')!r} is not supported (expected {VERSION})")
    names = tuple(j.name for j in robot.joints)
    if data.get("joints") != list(names):
        problems.append(
            f"{path}: joints: {data.get('joints')!r} do not match the robot's joints"
            f" (expected {list(names)}, as in [[robot.joints]], in order)"
        )
    azimuths = _grid(data, "azimuths_deg", path, problems)
    elevations = _grid(data, "elevations_deg", path, problems)
    if azimuths is None or elevations is None:
        raise ConfigError(problems)
    postures: dict[Expression, FloatArray] = {}
    for expression in Expression:
        grid = _load_expression(data, expression.value, path, robot, azimuths, elevations, problems)
        if grid is not None:
            postures[expression] = grid
    if problems:
        raise ConfigError(problems)
    return EbpsTable(names, np.radians(azimuths), np.radians(elevations), postures)


def _load_expression(
    data: dict[str, Any],
    key: str,
    file: Path,
    robot: RobotConfig,
    azimuths: list[float],
    elevations: list[float],
    problems: list[str],
) -> FloatArray | None:
    entries = data.get(key)
    expected = "a list of { azimuth_deg, elevation_deg, angles_deg } postures, one per authored direction"
    if entries is None:
        problems.append(f"{file}: {key}: missing (expected {expected})")
        return None
    if not isinstance(entries, list):
        problems.append(f"{file}: {key}: {type(entries).__name__} (expected {expected})")
        return None
    n = len(robot.joints)
    grid = np.full((len(elevations), len(azimuths), n), np.nan)
    first_at: dict[tuple[int, int], int] = {}
    before = len(problems)
    for index, entry in enumerate(entries):
        where = f"{file}: {key}[{index}]"
        if not isinstance(entry, dict):
            problems.append(
                f"{where}: {entry!r} (expected a table {{ azimuth_deg, elevation_deg, angles_deg }})"
            )
            continue
        for extra in entry.keys() - set(_ENTRY_KEYS):
            problems.append(f"{where}.{extra}: unknown key (expected one of: {', '.join(_ENTRY_KEYS)})")
        cell = _entry_cell(entry, where, azimuths, elevations, problems)
        angles = _entry_angles(entry, where, robot, problems)
        if cell is None or angles is None:
            continue
        if cell in first_at:
            problems.append(
                f"{where}: azimuth {azimuths[cell[1]]}°, elevation {elevations[cell[0]]}° is authored twice"
                f" (first at {key}[{first_at[cell]}]; expected each direction once)"
            )
            continue
        first_at[cell] = index
        grid[cell] = angles
    if len(problems) > before:
        return None
    for i, elevation in enumerate(elevations):
        for k, azimuth in enumerate(azimuths):
            if (i, k) not in first_at:
                problems.append(
                    f"{file}: {key}: no posture for azimuth {azimuth}°, elevation {elevation}°"
                    " (expected one for every azimuths_deg × elevations_deg direction)"
                )
    return None if len(problems) > before else grid


def _entry_cell(
    entry: dict[str, Any], where: str, azimuths: list[float], elevations: list[float], problems: list[str]
) -> tuple[int, int] | None:
    cell = []
    for key, grid in (("elevation_deg", elevations), ("azimuth_deg", azimuths)):
        value = entry.get(key)
        if not _is_number(value):
            problems.append(
                f"{where}.{key}: {value!r} (expected a number of degrees from the table's {key}s)"
            )
            return None
        assert isinstance(value, int | float)  # _is_number said so
        index = _index(grid, float(value))
        if index is None:
            problems.append(f"{where}.{key}: {value} is not on the grid (expected one of {grid})")
            return None
        cell.append(index)
    return cell[0], cell[1]


def _entry_angles(
    entry: dict[str, Any], where: str, robot: RobotConfig, problems: list[str]
) -> FloatArray | None:
    angles = entry.get("angles_deg")
    n = len(robot.joints)
    if not isinstance(angles, list) or len(angles) != n or not all(_is_number(a) for a in angles):
        problems.append(
            f"{where}.angles_deg: {angles!r} (expected {n} numbers, one angle in degrees per joint)"
        )
        return None
    ok = True
    for joint, angle in zip(robot.joints, angles, strict=True):
        if not joint.min_deg - _LIMIT_TOLERANCE_DEG <= angle <= joint.max_deg + _LIMIT_TOLERANCE_DEG:
            problems.append(
                f"{where}.angles_deg: {angle}° on joint {joint.name!r} is outside its limits"
                f" (expected {joint.min_deg}° … {joint.max_deg}°)"
            )
            ok = False
    return np.radians(np.asarray(angles, dtype=np.float64)) if ok else None


class ProgressBar:
    """A one-line text progress bar: `ebps build [########------------]  40/90`."""

    def __init__(self, label: str = "ebps build", width: int = 30, stream: TextIO | None = None) -> None:
        self.label = label
        self.width = width
        self.stream = stream if stream is not None else sys.stderr

    def __call__(self, done: int, total: int) -> None:
        filled = self.width * done // max(1, total)
        bar = "#" * filled + "-" * (self.width - filled)
        end = "\n" if done >= total else ""
        self.stream.write(f"\r{self.label} [{bar}] {done:>{len(str(total))}}/{total}{end}")
        self.stream.flush()


def ebps_build_main(config: Config, out_path: Path | None = None, progress: Progress | None = None) -> Path:
    """`python -m avantsatie ebps build`: derive a table from ERIK and write it (default: the configured one).

    Each posture is ERIK's answer for its expression and direction (on the posture's mirror branch),
    then each column is refined so that interpolating it faces the in-between directions too.

    Returns the path written. The file is read back through `load_table`, so it always passes `check`.
    """
    chain = Chain.from_config(config.robot)
    erik = Erik.from_config(chain, config.robot.erik)
    postures = Expressions.from_config(config.robot)
    path = out_path if out_path is not None else config.source.parent / config.robot.ebps_table
    names = [j.name for j in config.robot.joints]
    solves = len(Expression) * len(AZIMUTHS_DEG) * len(ELEVATIONS_DEG)
    total = solves + len(Expression) * len(AZIMUTHS_DEG)

    def report(offset: int) -> Progress:
        return lambda done, _: progress(offset + done, total) if progress is not None else None

    table = build_table(erik, postures, names, progress=report(0), chain=chain)
    table = refine_for_interpolation(table, chain, progress=report(solves))
    save_table(table, path, source=f"{config.source.name}, digest {config.digest}" if config.digest else "")
    load_table(path, config.robot)
    logger.info(
        "ebps: wrote %d postures to %s",
        len(Expression) * table.azimuths_rad.size * table.elevations_rad.size,
        path,
    )
    return path
