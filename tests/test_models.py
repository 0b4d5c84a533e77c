"""Models as users bring them: named keyframes, URDF fixed links and speed limits, odd paths."""

from __future__ import annotations

import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

import qpik
from qpik.experiments.scenario import load_scenario
from qpik.robots import ROBOTS_DIR

KEYFRAMES = """
<mujoco>
  <worldbody>
    <body><joint name="a" axis="0 0 1"/><geom size="0.1"/></body>
  </worldbody>
  <keyframe>{keys}</keyframe>
</mujoco>
"""


def keyed_model(*keys: tuple[str, float]) -> mujoco.MjModel:
    entries = "".join(f'<key name="{name}" qpos="{value}"/>' for name, value in keys)
    return mujoco.MjModel.from_xml_string(KEYFRAMES.format(keys=entries))


@pytest.mark.parametrize(
    ("keys", "expected"),
    [
        ((("stand", 0.1), ("home", 0.2)), 0.2),  # "home" wins
        ((("stand", 0.1), ("crouch", 0.3)), 0.1),  # else the first keyframe
        ((), 0.0),  # else qpos0
    ],
)
def test_default_start_is_home_else_the_first_keyframe_else_qpos0(
    keys: tuple[tuple[str, float], ...], expected: float
) -> None:
    model = keyed_model(*keys)
    assert qpik.Configuration(model).q[0] == expected
    assert qpik.PostureTask(model).target[0] == expected


def test_start_from_a_named_keyframe() -> None:
    model = keyed_model(("stand", 0.1), ("home", 0.2), ("crouch", 0.3))
    assert qpik.Configuration(model, keyframe="crouch").q[0] == 0.3
    assert qpik.PostureTask(model, keyframe="stand").target[0] == 0.1
    with pytest.raises(
        qpik.UnknownKeyframe, match="no keyframe named 'sit'; its keyframes are: 'stand', 'home'"
    ):
        qpik.Configuration(model, keyframe="sit")
    with pytest.raises(qpik.UnknownKeyframe, match="its keyframes are: none"):
        qpik.Configuration(keyed_model(), keyframe="home")
    with pytest.raises(qpik.UnknownKeyframe):
        qpik.PostureTask(model, keyframe="sit")
    with pytest.raises(qpik.InvalidParameter, match="not both"):
        qpik.Configuration(model, [0.0], keyframe="stand")


INERTIAL = (
    '<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" '
    'ixy="0" ixz="0" iyz="0"/></inertial>'
)

ARM = f"""<robot name="arm">
  <link name="base"/>
  <link name="upper">{INERTIAL}</link>
  <link name="fore">{INERTIAL}</link>
  <link name="panda_hand_tcp"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="2.5"/></joint>
  <joint name="elbow" type="continuous"><parent link="upper"/><child link="fore"/>
    <origin xyz="0 0 0.5"/><axis xyz="0 1 0"/><limit effort="1" velocity="1.5"/></joint>
  <joint name="tcp" type="fixed"><parent link="fore"/><child link="panda_hand_tcp"/>
    <origin xyz="0 0 0.3"/></joint>
</robot>"""


def test_urdf_keeps_fixed_links_and_reads_speed_limits(tmp_path: Path) -> None:
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(ARM)
    model = qpik.load_robot(urdf)
    config = qpik.Configuration(model)
    np.testing.assert_allclose(config.frame_pose("panda_hand_tcp", "body")[:3, 3], [0, 0, 0.8])
    limit = qpik.JointVelocityLimit(model)
    names = [model.joint(j).name for j in limit.joints]
    assert dict(zip(names, limit.max_velocity, strict=True)) == {"shoulder": 2.5, "elbow": 1.5}
    result = qpik.step(config, [qpik.PostureTask(model, cost=1.0)], dt=0.01, limits=[limit])
    assert limit.speed_violation(result.dq, 0.01) <= 1e-12


def test_urdf_own_settings_and_numerics_are_kept(tmp_path: Path) -> None:
    urdf = tmp_path / "arm.urdf"
    block = '<mujoco><compiler fusestatic="true"/></mujoco>'
    urdf.write_text(ARM.replace('<robot name="arm">', f'<robot name="arm">{block}', 1))
    model = qpik.load_robot(urdf)
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "panda_hand_tcp") < 0  # fused
    assert sorted(qpik.JointVelocityLimit(model).max_velocity) == [1.5, 2.5]


def test_bundled_panda_urdf_keeps_its_tool_frame() -> None:
    model = qpik.load_robot(ROBOTS_DIR / "panda.urdf")
    mjcf = qpik.load_robot("panda")
    b = qpik.Configuration(mjcf)
    a = qpik.Configuration(model, b.q)
    np.testing.assert_allclose(a.frame_pose("ee", "body"), b.frame_pose("ee", "site"), atol=1e-9)
    np.testing.assert_allclose(
        qpik.JointVelocityLimit(model).max_velocity, qpik.JointVelocityLimit(mjcf).max_velocity
    )


def test_urdf_in_a_folder_with_quotes_and_packages(tmp_path: Path) -> None:
    folder = tmp_path / 'my "robot\'s" <files> & co'
    (folder / "urdf").mkdir(parents=True)
    urdf = folder / "urdf" / "panda.urdf"
    shutil.copy(ROBOTS_DIR / "panda.urdf", urdf)
    model = qpik.load_robot(urdf)  # before: an XML parse error
    assert model.nv == 7
    package = folder / "pkg"  # package:// paths resolve into the quoted folder
    (package / "meshes").mkdir(parents=True)
    (package / "meshes" / "box.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"
    )
    (package / "robot.urdf").write_text(
        '<robot name="r"><link name="base"><visual><geometry>'
        '<mesh filename="package://pkg/meshes/box.obj"/></geometry></visual>'
        '<collision><geometry><mesh filename="package://pkg/meshes/box.obj"/>'
        "</geometry></collision></link></robot>"
    )
    assert qpik.load_robot(package / "robot.urdf").nmesh == 1


def test_scenario_files_name_the_new_options(tmp_path: Path) -> None:

    scenario = tmp_path / "whole_body.toml"
    scenario.write_text(
        """robot = "quad_panda"
steps = 50

[[tasks]]
type = "pose"
frame = "arm1_ee"
position = [0.95, 0.0, 1.55]

[[tasks]]
type = "posture"
free_joints = true
keyframe = "home"

[[limits]]
type = "joint_position"
margin = 0.05

[[limits]]
type = "equality_constraint"
names = []
"""
    )
    loaded = load_scenario(scenario)
    posture = loaded.tasks[1]
    assert isinstance(posture, qpik.PostureTask) and posture.free_joints
    assert isinstance(loaded.limits[0], qpik.JointPositionLimit) and loaded.limits[0].margin == 0.05
    assert isinstance(loaded.limits[1], qpik.EqualityConstraintLimit)


def test_a_scenario_starts_from_a_named_keyframe(tmp_path: Path) -> None:
    model = qpik.load_robot("panda")
    path = tmp_path / "keyframe.toml"
    path.write_text(
        'robot = "panda"\nkeyframe = "home"\n'
        '[[tasks]]\ntype = "pose"\nframe = "ee"\nposition = [0.3, 0.0, 0.5]\n'
    )
    np.testing.assert_array_equal(load_scenario(path).start, model.key("home").qpos)
    path.write_text(path.read_text().replace('"home"', '"stand"'))
    with pytest.raises(qpik.ScenarioError, match=r"keyframe.*'home'"):
        load_scenario(path)
