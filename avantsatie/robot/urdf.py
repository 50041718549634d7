"""URDF in and out: any robot's serial chain from a URDF file, and the configured robot as one.

Reading (`chain_from_urdf`, behind `Chain.from_urdf`) walks the kinematic tree from `base_link` to
`tip_link` with urdf_parser_py (the ROS reference parser; the `urdf` extra). URDF puts a fixed
rotation (`origin rpy`) in front of every joint; a `Chain` has none, so each joint's axis and the
next joint's offset are taken in the base frame at the zero pose (the rotation W_k = F_1 A_1 … F_k A_k
of the links equals M_k C_k, M_k the product of turns about the zero-pose axes C_i·axis_i and C_k =
F_1 … F_k, so positions and directions are the URDF's for every angle). Fixed joints fold into the
next offset; the last segment is the offset to `tip_link`; the first joint's offset from the base
link is the chain's `origin_m`. The effector frame is the last joint's (base-aligned at the zero
pose), not `tip_link`'s, which may be turned by its fixed rotations.

Writing (`urdf_text`, `python -m avantsatie robot urdf --out FILE`) uses the standard library: one
root link `base`, the configured joints as revolute joints in order with their limits, the face as
the tip link `face`, and a thin cylinder along each segment so a viewer shows the robot.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from avantsatie.errors import ConfigError
from avantsatie.robot import rotations as rot
from avantsatie.robot.chain import Chain, Joint
from avantsatie.robot.rotations import Quat, Vec3

if TYPE_CHECKING:
    from avantsatie.config import Config

BASE_LINK, TIP_LINK = "base", "face"
_TURNING = ("revolute", "continuous")
_LINK_RADIUS_M = 0.012


class _Transform:
    """A rigid transform (rotation, translation): what a chain of fixed URDF origins adds up to."""

    __slots__ = ("rotation", "translation")

    def __init__(self, rotation: Quat = rot.IDENTITY, translation: Vec3 = (0.0, 0.0, 0.0)) -> None:
        self.rotation, self.translation = rotation, translation

    def then(self, other: _Transform) -> _Transform:
        """This transform followed by `other` (expressed in this one's frame)."""
        moved = rot.qrotate(self.rotation, other.translation)
        return _Transform(rot.qmul(self.rotation, other.rotation), rot.add(self.translation, moved))


def _rpy_quat(rpy: Vec3) -> Quat:
    """URDF's fixed-axis roll, pitch, yaw: R = Rz(yaw)·Ry(pitch)·Rx(roll)."""
    roll, pitch, yaw = rpy
    return rot.qmul(
        rot.qmul(rot.qaxis_angle(rot.Z_AXIS, yaw), rot.qaxis_angle(rot.Y_AXIS, pitch)),
        rot.qaxis_angle(rot.X_AXIS, roll),
    )


@contextlib.contextmanager
def _quiet_parser() -> Iterator[Any]:
    """urdf_parser_py, with its warnings (unknown tags, printed to stderr) kept quiet."""
    try:
        from urdf_parser_py import urdf  # type: ignore[import-untyped]
        from urdf_parser_py.xml_reflection import core  # type: ignore[import-untyped]
    except ImportError:
        raise ConfigError(
            ["reading URDF needs urdf_parser_py (expected: pip install 'avantsatie[urdf]')"]
        ) from None
    saved = core.on_error
    core.on_error = lambda message: None
    try:
        yield urdf.URDF
    finally:
        core.on_error = saved


def _parse(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError([f"{path}: cannot read it ({err.strerror}; expected a URDF file)"]) from None
    with _quiet_parser() as urdf:
        try:
            return urdf.from_xml_string(text.encode("utf-8"))
        except (
            Exception
        ) as err:  # ParseError, ElementTree's ParseError, a missing attribute: all mean bad XML
            reason = " ".join(str(err).split())
            raise ConfigError(
                [f"{path}: not a valid URDF: {reason} (expected a <robot> with links and joints)"]
            ) from None


def _path_joints(robot: Any, path: Path, base_link: str, tip_link: str) -> list[Any]:
    """The joints from `base_link` down to `tip_link`, root first; ConfigError if there is no such path."""
    links = {link.name for link in robot.links}
    for role, name in (("base_link", base_link), ("tip_link", tip_link)):
        if name not in links:
            raise ConfigError(
                [f"{path}: link {name!r}: no such link (expected {role} one of {sorted(links)})"]
            )
    parent_joint: dict[str, Any] = {}
    for joint in robot.joints:
        if joint.child in parent_joint:
            other = parent_joint[joint.child].name
            raise ConfigError(
                [
                    f"{path}: joint {joint.name!r}: link {joint.child!r} already has parent joint {other!r}"
                    " (expected a tree: one parent per link)"
                ]
            )
        parent_joint[joint.child] = joint
    for joint in robot.joints:  # a joint whose parent descends from its child closes a cycle
        link, steps = joint.parent, 0
        while link in parent_joint and link != joint.child and steps <= len(parent_joint):
            link, steps = parent_joint[link].parent, steps + 1
        if link == joint.child:
            raise ConfigError(
                [f"{path}: joint {joint.name!r}: closes a cycle at link {joint.child!r} (expected a tree)"]
            )
    chain: list[Any] = []
    link = tip_link
    while link != base_link:
        joint = parent_joint.get(link)
        if joint is None:
            raise ConfigError(
                [
                    f"{path}: link {tip_link!r}: {base_link!r} is not among its ancestors"
                    f" (expected tip_link below base_link; the tree's root is {link!r})"
                ]
            )
        chain.append(joint)
        link = joint.parent
    return chain[::-1]


def _origin(joint: Any) -> _Transform:
    origin = joint.origin
    xyz = tuple(origin.xyz) if origin is not None and origin.xyz is not None else (0.0, 0.0, 0.0)
    rpy = tuple(origin.rpy) if origin is not None and origin.rpy is not None else (0.0, 0.0, 0.0)
    return _Transform(_rpy_quat(rpy), xyz)


def _limits(joint: Any, path: Path) -> tuple[float, float]:
    if joint.type == "continuous":
        return -math.pi, math.pi
    limit = joint.limit
    if limit is None or limit.lower is None or limit.upper is None:
        raise ConfigError(
            [f"{path}: joint {joint.name!r}: revolute without <limit lower upper> (expected both, radians)"]
        )
    lower, upper = float(limit.lower), float(limit.upper)
    if not lower < upper:
        raise ConfigError(
            [
                f"{path}: joint {joint.name!r}: limits reversed, lower {lower:g} ≥ upper {upper:g}"
                " (expected lower < upper)"
            ]
        )
    if upper - lower > rot.TAU + 1e-9:
        raise ConfigError(
            [f"{path}: joint {joint.name!r}: limits span {upper - lower:.4f} rad (expected at most 2π)"]
        )
    return lower, upper


def chain_from_urdf(
    path: str | Path, base_link: str, tip_link: str, pointing: Mapping[str, Vec3] | None = None
) -> Chain:
    """The serial chain from `base_link` to `tip_link` of a URDF file (see the module docstring).

    Raises:
        ConfigError: one line `FILE: joint 'x': problem (expected …)` (or `link 'x'`), for a file
            that cannot be read or parsed, a link that does not exist, a path with a prismatic,
            floating or planar joint, a cycle, no revolute joint, limits reversed, or a `pointing`
            for a joint not on the path.
    """
    path = Path(path)
    robot = _parse(path)
    fixed = _Transform()  # what the fixed origins since the last turning joint add up to
    frame = rot.IDENTITY  # C_k: the product of every fixed rotation so far
    axes: list[tuple[Any, Vec3, Vec3]] = []  # (joint, zero-pose axis, its offset from the previous one)
    for joint in _path_joints(robot, path, base_link, tip_link):
        if joint.type not in (*_TURNING, "fixed"):
            raise ConfigError(
                [
                    f"{path}: joint {joint.name!r}: a {joint.type} joint on the path from {base_link!r} to"
                    f" {tip_link!r} (expected revolute, continuous or fixed joints only)"
                ]
            )
        step = fixed.then(_origin(joint))
        if joint.type == "fixed":
            fixed = step
            continue
        axis = tuple(joint.axis) if joint.axis is not None else (1.0, 0.0, 0.0)  # URDF's default
        if rot.norm(axis) < 1e-9:
            raise ConfigError([f"{path}: joint {joint.name!r}: axis is a zero vector (expected e.g. 0 0 1)"])
        offset = rot.qrotate(frame, step.translation)
        frame = rot.qmul(frame, step.rotation)
        axes.append((joint, rot.normalize(rot.qrotate(frame, axis)), offset))
        fixed = _Transform()
    if not axes:
        raise ConfigError(
            [
                f"{path}: link {tip_link!r}: no revolute or continuous joint between {base_link!r} and it"
                " (expected at least one)"
            ]
        )
    tip = rot.qrotate(frame, fixed.translation)
    segments = [offset for _, _, offset in axes[1:]] + [tip]
    pointing = dict(pointing or {})
    unknown = sorted(set(pointing) - {joint.name for joint, _, _ in axes})
    if unknown:
        names = [joint.name for joint, _, _ in axes]
        raise ConfigError(
            [f"{path}: joint {unknown[0]!r}: pointing for a joint not on the path (expected one of {names})"]
        )
    joints = []
    for (joint, axis, _), segment in zip(axes, segments, strict=True):
        lower, upper = _limits(joint, path)
        joints.append(
            Joint(axis, segment, lower, upper, name=joint.name, pointing_axis=pointing.get(joint.name))
        )
    return Chain(joints, origin_m=axes[0][2])


# ------------------------------------------------------------------------------------------ writing


def _cylinder_origin(segment: Vec3) -> tuple[str, str]:
    """xyz and rpy placing a URDF cylinder (along its local z) over `segment`, centred on its middle."""
    length = rot.norm(segment)
    direction = rot.scale(segment, 1.0 / length)
    turn = rot.qfrom_to(rot.Z_AXIS, direction)
    # quaternion → fixed-axis roll, pitch, yaw (R = Rz·Ry·Rx)
    w, x, y, z = turn
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return _numbers(rot.scale(segment, 0.5)), _numbers((roll, pitch, yaw))


def _numbers(values: tuple[float, ...]) -> str:
    return " ".join(repr(float(v)) for v in values)


def _link(robot: ET.Element, name: str, segment: Vec3 | None) -> None:
    link = ET.SubElement(robot, "link", name=name)
    if segment is None or rot.norm(segment) < 1e-9:
        return
    xyz, rpy = _cylinder_origin(segment)
    visual = ET.SubElement(link, "visual")
    ET.SubElement(visual, "origin", xyz=xyz, rpy=rpy)
    geometry = ET.SubElement(visual, "geometry")
    ET.SubElement(geometry, "cylinder", radius=repr(_LINK_RADIUS_M), length=repr(rot.norm(segment)))


def urdf_text(config: Config) -> str:
    """The configured robot as URDF: `base`, one link per joint (named after it), the tip link `face`."""
    joints = config.robot.joints
    velocity = math.radians(config.robot.filter.velocity_deg_s)
    robot = ET.Element("robot", name="adelino")
    robot.append(ET.Comment(f" written by `python -m avantsatie robot urdf` from {config.source.name} "))
    _link(robot, BASE_LINK, None)
    parent, offset = BASE_LINK, (0.0, 0.0, 0.0)
    for joint in joints:
        _link(robot, joint.name, joint.segment_m)
        element = ET.SubElement(robot, "joint", name=joint.name, type="revolute")
        ET.SubElement(element, "parent", link=parent)
        ET.SubElement(element, "child", link=joint.name)
        ET.SubElement(element, "origin", xyz=_numbers(offset), rpy="0 0 0")
        ET.SubElement(element, "axis", xyz=_numbers(joint.axis))
        ET.SubElement(
            element,
            "limit",
            lower=repr(joint.min_rad),
            upper=repr(joint.max_rad),
            effort="1.0",
            velocity=repr(velocity),
        )
        parent, offset = joint.name, joint.segment_m
    _link(robot, TIP_LINK, None)
    face = ET.SubElement(robot, "joint", name=f"{TIP_LINK}_mount", type="fixed")
    ET.SubElement(face, "parent", link=parent)
    ET.SubElement(face, "child", link=TIP_LINK)
    ET.SubElement(face, "origin", xyz=_numbers(offset), rpy="0 0 0")
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


# ------------------------------------------------------------------------------------------ command


def add_parser(
    sub: argparse._SubParsersAction, add_config: Callable[[argparse.ArgumentParser], None]
) -> None:
    """Register `robot urdf`."""
    robot = sub.add_parser(
        "robot",
        help="the robot's model as URDF: `robot urdf --out FILE` writes it, `robot joints FILE` reads one",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="The configured robot ([[robot.joints]]) for other tools. `robot urdf` writes one\n"
        f"root link '{BASE_LINK}', the joints as revolute joints in order (with their limits), the face as\n"
        f"the tip link '{TIP_LINK}', and a cylinder per segment for a viewer. `robot joints FILE` reads\n"
        "any robot's URDF chain and prints it as [[robot.joints]] tables; in Python:\n"
        f"Chain.from_urdf(path, base_link='{BASE_LINK}', tip_link='{TIP_LINK}') (docs/robot.md, 'URDF').",
    )
    actions = robot.add_subparsers(dest="robot_command", metavar="ACTION", required=True)
    urdf = actions.add_parser("urdf", help="write the configured robot as a URDF file")
    add_config(urdf)
    urdf.add_argument("--out", type=Path, required=True, metavar="FILE", help="the URDF file to write")
    joints = actions.add_parser(
        "joints",
        help="read a URDF's chain and print it as [[robot.joints]] tables for config.toml",
        description="Read the serial chain from BASE to TIP of a URDF file (revolute and continuous joints;\n"
        "fixed ones folded into the offsets) and print it as config.toml's [[robot.joints]] tables, the\n"
        "chain ERIK would solve. A bad file: one line `FILE: joint 'x': problem (expected ...)`, exit 2.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    joints.add_argument("urdf", type=Path, metavar="FILE", help="the URDF file to read")
    joints.add_argument("--base-link", required=True, metavar="BASE", help="the link the chain starts at")
    joints.add_argument("--tip-link", required=True, metavar="TIP", help="the link it ends at (the face)")


def write_urdf(config: Config, out: Path) -> Path:
    """`robot urdf`: write the configured robot to `out` (folders created); returns the path."""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(urdf_text(config), encoding="utf-8")
    return out


def joints_toml(chain: Chain) -> str:
    """`chain` as config.toml's `[[robot.joints]]` tables (degrees), one per joint."""
    tables = []
    for joint in chain.joints:
        tables.append(
            "\n".join(
                [
                    "[[robot.joints]]",
                    f"name = {joint.name!r}",
                    f"axis = [{', '.join(f'{c:.9g}' for c in joint.axis)}]",
                    f"segment_m = [{', '.join(f'{c:.9g}' for c in joint.segment_m)}]",
                    f"min_deg = {math.degrees(joint.min_rad):.9g}",
                    f"max_deg = {math.degrees(joint.max_rad):.9g}",
                ]
            )
        )
    origin = (
        f"# the first joint sits at {list(chain.origin_m)} m from the base link\n"
        if any(chain.origin_m)
        else ""
    )
    return origin + "\n\n".join(tables) + "\n"
