"""URDF: the configured robot written and read back, ikpy reading it too, ERIK on a URDF arm, bad files."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from avantsatie.cli import main
from avantsatie.config import load_config
from avantsatie.errors import EXIT_CONFIG, ConfigError
from avantsatie.robot import Chain, Erik
from avantsatie.robot import rotations as rot
from avantsatie.robot.urdf import BASE_LINK, TIP_LINK, urdf_text

CONFIG = load_config()

# A 6-joint arm whose joint frames are turned (rpy) as in industrial URDFs: shoulder pan, shoulder
# lift, elbow, three wrist joints, a fixed flange and a fixed tool link (folded into the last offset).
ARM = """<?xml version="1.0"?>
<robot name="arm">
  <link name="world"/> <link name="base_link"/> <link name="l1"/> <link name="l2"/> <link name="l3"/>
  <link name="l4"/> <link name="l5"/> <link name="l6"/> <link name="flange"/> <link name="tool"/>
  <joint name="mount" type="fixed"><parent link="world"/><child link="base_link"/>
    <origin xyz="0.1 0 0.05" rpy="0 0 0.3"/></joint>
  <joint name="pan" type="revolute"><parent link="base_link"/><child link="l1"/>
    <origin xyz="0 0 0.089" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="1" velocity="1"/></joint>
  <joint name="lift" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0.136 0" rpy="0 1.5707963 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="1" velocity="1"/></joint>
  <joint name="elbow" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0 -0.12 0.425" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="1" velocity="1"/></joint>
  <joint name="wrist1" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin xyz="0 0 0.392" rpy="0 1.5707963 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.0" upper="3.0" effort="1" velocity="1"/></joint>
  <joint name="wrist2" type="revolute"><parent link="l4"/><child link="l5"/>
    <origin xyz="0 0.093 0" rpy="0.4 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="1" velocity="1"/></joint>
  <joint name="wrist3" type="continuous"><parent link="l5"/><child link="l6"/>
    <origin xyz="0 0 0.09" rpy="0 0 0"/><axis xyz="0 1 0"/></joint>
  <joint name="flange_mount" type="fixed"><parent link="l6"/><child link="flange"/>
    <origin xyz="0 0.08 0" rpy="-1.5707963 0 0"/></joint>
  <joint name="tool_mount" type="fixed"><parent link="flange"/><child link="tool"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/></joint>
</robot>
"""


@pytest.fixture
def exported(tmp_path: Path) -> Path:
    path = tmp_path / "adelino.urdf"
    assert main(["robot", "urdf", "--config", str(CONFIG.source), "--out", str(path)]) == 0
    return path


@pytest.fixture
def arm(tmp_path: Path) -> Path:
    path = tmp_path / "arm.urdf"
    path.write_text(ARM)
    return path


def test_the_exported_urdf_reads_back_as_the_configured_chain(exported: Path) -> None:
    ours = Chain.from_config(CONFIG.robot)
    read = Chain.from_urdf(exported, base_link=BASE_LINK, tip_link=TIP_LINK)
    assert [j.name for j in read.joints] == [j.name for j in CONFIG.robot.joints]
    assert np.allclose(read.min_rad, ours.min_rad) and np.allclose(read.max_rad, ours.max_rad)
    rng = np.random.default_rng(19)
    worst = 0.0
    for _ in range(1000):
        angles = rng.uniform(ours.min_rad, ours.max_rad)
        a, b = ours.forward(angles), read.forward(angles)
        worst = max(worst, float(np.abs(a.positions_m - b.positions_m).max()))
        assert rot.quat_distance(tuple(a.effector_rotation), tuple(b.effector_rotation)) < 1e-9
    assert worst <= 1e-9


def test_the_exported_urdf_shows_a_cylinder_along_each_segment(exported: Path) -> None:
    import xml.etree.ElementTree as ET

    root = ET.parse(exported).getroot()
    assert [j.get("type") for j in root.iter("joint")] == ["revolute"] * len(CONFIG.robot.joints) + ["fixed"]
    for joint in CONFIG.robot.joints:
        (link,) = [link for link in root.iter("link") if link.get("name") == joint.name]
        origin, cylinder = link.find("visual/origin"), link.find("visual/geometry/cylinder")
        assert origin is not None and cylinder is not None
        roll, pitch, yaw = (float(v) for v in origin.get("rpy", "").split())
        turn = rot.qmul(
            rot.qmul(rot.qaxis_angle(rot.Z_AXIS, yaw), rot.qaxis_angle(rot.Y_AXIS, pitch)),
            rot.qaxis_angle(rot.X_AXIS, roll),
        )
        along = rot.scale(rot.qrotate(turn, rot.Z_AXIS), float(cylinder.get("length", "0")))
        assert np.allclose(along, joint.segment_m, atol=1e-12)


def test_ikpy_reads_the_same_files_and_agrees(exported: Path, arm: Path) -> None:
    from ikpy.chain import Chain as IkpyChain  # type: ignore[import-untyped]

    rng = np.random.default_rng(7)
    for path, base, tip in ((exported, BASE_LINK, TIP_LINK), (arm, "world", "tool")):
        ours = Chain.from_urdf(path, base_link=base, tip_link=tip)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            theirs = IkpyChain.from_urdf_file(str(path), base_elements=[base])
        turning = [i for i, link in enumerate(theirs.links) if link.joint_type != "fixed"]
        assert len(turning) == len(ours)
        for _ in range(200):
            angles = rng.uniform(ours.min_rad, ours.max_rad)
            full = np.zeros(len(theirs.links))
            full[turning] = angles
            frame = theirs.forward_kinematics(full)
            pose = ours.forward(angles)
            assert np.allclose(frame[:3, 3], pose.positions_m[-1], atol=1e-9)
            # the tool's z axis (turned by the fixed rotations) and our effector's, the same in the world
            tool_z = frame[:3, 2]
            assert np.allclose(
                rot.qrotate(tuple(pose.effector_rotation), _tool_z_at_zero(path)), tool_z, atol=1e-9
            )


def _tool_z_at_zero(path: Path) -> tuple[float, float, float]:
    """The tip link's z axis in the effector frame (constant: fixed rotations only)."""
    if path.name == "arm.urdf":
        # rpy of the turned joints after the last turning one: flange −90° about x → its z is the link's −y…
        # …expressed in the chain's effector frame, which carries every fixed rotation before wrist3
        frame = rot.IDENTITY
        for rpy in ((0, 0, 0.3), (0, 1.5707963, 0), (0, 1.5707963, 0), (0.4, 0, 0), (-1.5707963, 0, 0)):
            roll, pitch, yaw = rpy
            frame = rot.qmul(
                frame,
                rot.qmul(
                    rot.qmul(rot.qaxis_angle(rot.Z_AXIS, yaw), rot.qaxis_angle(rot.Y_AXIS, pitch)),
                    rot.qaxis_angle(rot.X_AXIS, roll),
                ),
            )
        return rot.qrotate(frame, rot.Z_AXIS)
    return rot.Z_AXIS


def test_fixed_joints_fold_into_offsets_and_continuous_joints_turn_all_the_way(arm: Path) -> None:
    chain = Chain.from_urdf(arm, base_link="world", tip_link="tool")
    assert [j.name for j in chain.joints] == ["pan", "lift", "elbow", "wrist1", "wrist2", "wrist3"]
    assert chain.origin_m == pytest.approx((0.1, 0.0, 0.139))  # the fixed mount, then the pan's offset
    assert (chain.joints[-1].min_rad, chain.joints[-1].max_rad) == (-math.pi, math.pi)
    # the tip: the flange (0.08 along l6's y) then the tool (0.05 along the flange's z = l6's y)
    assert rot.norm(chain.joints[-1].segment_m) == pytest.approx(0.13)


def test_erik_on_a_urdf_arm_keeps_its_guarantees(arm: Path) -> None:
    """Aim within 0.5° on reachable directions, limits kept, the posture's shape mostly kept."""
    chain = Chain.from_urdf(arm, base_link="world", tip_link="tool")
    erik = Erik(chain)
    rng = np.random.default_rng(3)
    for _ in range(40):
        truth = rng.uniform(0.8 * chain.min_rad, 0.8 * chain.max_rad)
        posture = np.clip(truth + rng.uniform(-0.6, 0.6, len(chain)), chain.min_rad, chain.max_rad)
        direction = chain.forward(truth).effector_direction
        solution = erik.solve(posture, direction)
        assert chain.within_limits(solution.angles_rad)
        got = chain.forward(solution.angles_rad).effector_direction
        assert math.degrees(math.acos(min(1.0, float(np.dot(got, direction))))) <= 0.5
        assert solution.posture_error <= erik.evaluate(truth, posture, direction)[1] + 1e-9


BAD = {
    "no such link": (ARM, "world", "hand", "link 'hand': no such link (expected tip_link one of"),
    "prismatic": (
        ARM.replace('name="elbow" type="revolute"', 'name="elbow" type="prismatic"'),
        "world",
        "tool",
        "joint 'elbow': a prismatic joint on the path from 'world' to 'tool' (expected revolute, continuous",
    ),
    "cycle": (
        ARM.replace(
            "</robot>",
            '<joint name="loop" type="fixed"><parent link="tool"/><child link="world"/></joint></robot>',
        ),
        "world",
        "tool",
        "joint 'mount': closes a cycle at link 'base_link' (expected a tree)",
    ),
    "two parents": (
        ARM.replace(
            "</robot>",
            '<joint name="extra" type="fixed"><parent link="l1"/><child link="l3"/></joint></robot>',
        ),
        "world",
        "tool",
        "joint 'extra': link 'l3' already has parent joint 'elbow' (expected a tree: one parent per link)",
    ),
    "reversed": (
        ARM.replace('lower="-2.6" upper="2.6"', 'lower="2.6" upper="-2.6"'),
        "world",
        "tool",
        "joint 'elbow': limits reversed, lower 2.6 ≥ upper -2.6 (expected lower < upper)",
    ),
    "not below": (ARM, "tool", "l2", "link 'l2': 'tool' is not among its ancestors (expected tip_link below"),
    "not xml": ("<robot name='x'><link", "a", "b", "not a valid URDF"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_urdf_is_one_line_naming_the_file_and_the_joint(tmp_path: Path, case: str) -> None:
    text, base, tip, expected = BAD[case]
    path = tmp_path / "robot.urdf"
    path.write_text(text)
    with pytest.raises(ConfigError) as caught:
        Chain.from_urdf(path, base_link=base, tip_link=tip)
    (line,) = caught.value.problems
    assert line.startswith(f"{path}: ") and expected in line and "(expected" in line


def test_robot_urdf_with_a_bad_config_exits_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "config.toml"
    bad.write_text(CONFIG.source.read_text().replace("threshold = 0.04", "threshold = -1"))
    assert main(["robot", "urdf", "--config", str(bad), "--out", str(tmp_path / "x.urdf")]) == EXIT_CONFIG
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"{bad}: robot.erik.threshold") and "Traceback" not in err[0]
    assert not (tmp_path / "x.urdf").exists()


def test_urdf_text_names_the_config(exported: Path) -> None:
    assert exported.read_text() == urdf_text(CONFIG)


def test_robot_joints_prints_config_tables_and_a_bad_urdf_exits_2(
    arm: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import tomllib

    from avantsatie.config import JointConfig

    assert main(["robot", "joints", str(arm), "--base-link", "world", "--tip-link", "tool"]) == 0
    tables = tomllib.loads(capsys.readouterr().out)["robot"]["joints"]
    chain = Chain.from_urdf(arm, base_link="world", tip_link="tool")
    for table, joint in zip(tables, chain.joints, strict=True):
        parsed = JointConfig(**table)
        assert parsed.name == joint.name and np.allclose(parsed.axis, joint.axis, atol=1e-8)
        assert parsed.min_rad == pytest.approx(joint.min_rad) and parsed.max_rad == pytest.approx(
            joint.max_rad
        )
    bad = tmp_path / "bad.urdf"
    bad.write_text(BAD["prismatic"][0])
    assert main(["robot", "joints", str(bad), "--base-link", "world", "--tip-link", "tool"]) == EXIT_CONFIG
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1
    assert captured.err.startswith(f"{bad}: joint 'elbow': a prismatic joint")


def test_with_the_configs_pointing_axes_erik_solves_the_exported_robot_as_the_configured_one(
    exported: Path, arm: Path
) -> None:
    ours = Chain.from_config(CONFIG.robot)
    pointing = {j.name: j.pointing for j in CONFIG.robot.joints if j.pointing is not None}
    read = Chain.from_urdf(exported, base_link=BASE_LINK, tip_link=TIP_LINK, pointing=pointing)
    assert read.joints == ours.joints
    a, b = Erik.from_config(ours, CONFIG.robot.erik), Erik.from_config(read, CONFIG.robot.erik)
    posture = np.radians([0.0, 48.0, -8.0, -10.0, 0.0])
    for target in ((0.4, 0.5, 1.0), (-0.7, -0.2, 1.0), (0.0, 1.0, 0.2)):
        assert np.array_equal(a.solve(posture, target).angles_rad, b.solve(posture, target).angles_rad)
    with pytest.raises(ConfigError, match="joint 'nose': pointing for a joint not on the path"):
        Chain.from_urdf(arm, base_link="world", tip_link="tool", pointing={"nose": (0.0, 1.0, 0.0)})
