"""EqualityConstraintLimit: the model's connect, weld and joint equalities as hard rows."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

import qpik
from qpik.step import step_options, step_with

FOUR_BAR = """
<mujoco>
  <default><geom type="capsule" size="0.02"/></default>
  <worldbody>
    <body name="crank">
      <joint name="j1" axis="0 1 0"/>
      <geom fromto="0 0 0 0 0 1"/>
      <body name="coupler" pos="0 0 1">
        <joint name="j2" axis="0 1 0"/>
        <geom fromto="0 0 0 1 0 0"/>
        <site name="mid" pos="0.5 0 0"/>
        <body name="rocker" pos="1 0 0">
          <joint name="j3" axis="0 1 0"/>
          <geom fromto="0 0 0 0 0 -1"/>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <connect name="close" body1="rocker" body2="world" anchor="0 0 -1"/>
  </equality>
</mujoco>
"""

TWO_ARMS = """
<mujoco>
  <worldbody>
    <body name="base" pos="0 0 0.5">
      <freejoint/>
      <geom size="0.1"/>
      <body name="l1" pos="0.2 0 0">
        <joint name="a1" axis="0 0 1"/>
        <geom size="0.05"/>
        <body name="l2" pos="0.3 0 0">
          <joint name="a2" axis="0 1 0"/>
          <geom size="0.05"/>
          <body name="h1" pos="0.3 0 0">
            <joint name="a3" type="ball"/>
            <geom size="0.05"/>
            <site name="s1" pos="0.1 0 0" quat="1 0.2 0 0.1"/>
          </body>
        </body>
      </body>
      <body name="r1" pos="-0.2 0 0">
        <joint name="b1" axis="0 0 1"/>
        <geom size="0.05"/>
        <body name="r2" pos="-0.3 0 0">
          <joint name="b2" axis="0 1 0"/>
          <geom size="0.05"/>
          <body name="h2" pos="-0.3 0 0">
            <joint name="b3" axis="1 0 0"/>
            <geom size="0.05"/>
            <site name="s2" pos="-0.1 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <weld name="hands" body1="h1" body2="h2"
          relpose="0.1 0.2 0.3 1 0.3 0.2 0.1" anchor="0.1 0.2 0.3"/>
    <weld name="sites" site1="s1" site2="s2"/>
    <weld name="loose" body1="h1" body2="r2" torquescale="0"/>
    <connect name="pin" body1="h1" body2="r2" anchor="0.1 0.1 0"/>
    <connect name="tips" site1="s1" site2="s2"/>
    <joint name="mimic" joint1="b1" joint2="a1" polycoef="0.1 2 0.3 -0.2 0.05"/>
    <joint name="fixed" joint1="b2" polycoef="0.3 0 0 0 0"/>
    <joint name="off" joint1="b3" polycoef="0.3 0 0 0 0" active="false"/>
  </equality>
</mujoco>
"""


def random_two_arms_q(model: mujoco.MjModel, rng: np.random.Generator) -> np.ndarray:
    q = model.qpos0.copy()
    q[:3] = rng.normal(size=3)
    q[3:7] = rng.normal(size=4)
    q[7:] += 0.7 * rng.normal(size=model.nq - 7)
    return q


def test_rows_match_finite_differences_for_every_kind() -> None:
    model = mujoco.MjModel.from_xml_string(TWO_ARMS)
    limit = qpik.EqualityConstraintLimit(model)
    rng = np.random.default_rng(7)
    for _ in range(10):
        config = qpik.Configuration(model, random_two_arms_q(model, rng))
        jacobian = limit.jacobian(config)
        for _ in range(3):
            v, eps = rng.normal(size=model.nv), 1e-6
            residuals = []
            for sign in (1.0, -1.0):
                moved = config.q
                mujoco.mj_integratePos(model, moved, v, sign * eps)
                residuals.append(limit.residual(qpik.Configuration(model, moved)))
            derivative = (residuals[0] - residuals[1]) / (2 * eps)
            np.testing.assert_allclose(jacobian @ v, derivative, atol=1e-6)


def test_residuals_and_labels_follow_mujoco() -> None:
    """Positions and joint couplings equal MuJoCo's efc_pos; a weld's orientation residual is the
    rotation vector along MuJoCo's axis (MuJoCo's is the quaternion's vector part)."""
    model = mujoco.MjModel.from_xml_string(TWO_ARMS)
    limit = qpik.EqualityConstraintLimit(model)
    assert limit.labels[:7] == (*(f"weld:hands[{i}]" for i in range(6)), "weld:sites[0]")
    assert "weld:loose[2]" in limit.labels and "weld:loose[3]" not in limit.labels
    assert limit.labels[-2:] == ("joint:mimic[0]", "joint:fixed[0]")  # "off" is inactive
    config = qpik.Configuration(model, random_two_arms_q(model, np.random.default_rng(8)))
    data = mujoco.MjData(model)
    data.qpos[:] = config.q
    mujoco.mj_fwdPosition(model, data)
    mujoco_rows = data.efc_pos[: data.ne]  # the same equalities in the same order, weld 'loose'
    ours = limit.residual(config)  # has 6 rows there (its rotation rows scaled by 0)
    position_rows = [0, 1, 2, 6, 7, 8, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22]
    theirs = [0, 1, 2, 6, 7, 8, 12, 13, 14, 18, 19, 20, 21, 22, 23, 24, 25]
    np.testing.assert_allclose(ours[position_rows], mujoco_rows[theirs], atol=1e-12)
    for ours_at, theirs_at in ((3, 3), (9, 9)):
        phi, vector = ours[ours_at : ours_at + 3], mujoco_rows[theirs_at : theirs_at + 3]
        np.testing.assert_allclose(
            np.sin(np.linalg.norm(phi) / 2) * phi / np.linalg.norm(phi), vector, atol=1e-12
        )


def test_a_four_bar_stays_closed_while_a_task_pulls_it() -> None:
    model = mujoco.MjModel.from_xml_string(FOUR_BAR)
    config = qpik.Configuration(model)
    limit = qpik.EqualityConstraintLimit(model)
    task = qpik.PoseTask("mid", "site", orientation_cost=0.0)
    target = config.frame_pose("mid")
    target[:3, 3] += [0.3, 0.0, 0.2]  # off the coupler's circle: the chain cannot reach it
    task.set_target(target)
    start = config.frame_pose("mid")[:3, 3]
    for _ in range(100):
        result = qpik.step(config, [task], dt=0.01, limits=[limit], damping=1e-2)
        config.integrate(result.dq)
        assert np.abs(limit.residual(config)).max() <= 1e-6
        assert limit.violation(config.q, np.zeros(model.nv), 0.01)["equality [m]"] <= 1e-6
    moved = config.frame_pose("mid")[:3, 3]
    assert np.linalg.norm(moved - start) > 0.2  # it did move, along its one degree of freedom
    free = qpik.step(config, [task], dt=0.01, damping=1e-2)
    assert limit.violation(config.q, free.dq, 0.01)["equality [m]"] > 1e-3


def test_welded_hands_stay_welded_while_a_task_pulls_them() -> None:
    """Without a relpose, MuJoCo welds the hands as they stand at qpos0."""
    model = mujoco.MjModel.from_xml_string(
        TWO_ARMS.replace('relpose="0.1 0.2 0.3 1 0.3 0.2 0.1" anchor="0.1 0.2 0.3"', "")
    )
    limit = qpik.EqualityConstraintLimit(model, names=["hands"])
    assert [c.name for c in limit.constraints] == ["hands"]
    config = qpik.Configuration(model)
    assert np.abs(limit.residual(config)).max() <= 1e-12
    task = qpik.PoseTask("s1", "site", gain=0.2)  # steps of a few cm: second-order drift < 1e-6
    target = config.frame_pose("s1")
    target[:3, 3] += [0.1, 0.2, 0.1]
    task.set_target(target)
    posture = qpik.PostureTask(model, cost=1e-2)
    start = config.frame_pose("s1")[:3, 3]
    for _ in range(50):
        result = qpik.step(config, [task, posture], dt=0.01, limits=[limit], damping=1e-2)
        config.integrate(result.dq)
        assert np.abs(limit.residual(config)).max() <= 1e-6
    assert np.linalg.norm(config.frame_pose("s1")[:3, 3] - start) > 0.1


def test_an_open_chain_is_closed_at_the_rate_of_the_gain() -> None:
    model = mujoco.MjModel.from_xml_string(FOUR_BAR)
    config = qpik.Configuration(model, [0.2, -0.1, 0.05])
    half = qpik.EqualityConstraintLimit(model, gain=0.5)
    rows = half.equality(config, 0.01)
    assert rows is not None and rows.labels == tuple(f"connect:close[{i}]" for i in range(3))
    np.testing.assert_allclose(rows.vector, -0.5 * half.residual(config))
    full = qpik.EqualityConstraintLimit(model)
    posture = qpik.PostureTask(model)
    for _ in range(10):
        config.integrate(qpik.step(config, [posture], dt=0.01, limits=[full]).dq)
    assert np.abs(full.residual(config)).max() <= 1e-9


def test_urdf_mimic_joints_are_held(tmp_path: Path) -> None:
    urdf = tmp_path / "mimic.urdf"
    inertial = (
        '<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" '
        'ixy="0" ixz="0" iyz="0"/></inertial>'
    )
    urdf.write_text(
        f"""<robot name="gripper">
  <link name="base"/>
  <link name="left">{inertial}</link>
  <link name="right">{inertial}</link>
  <joint name="finger" type="prismatic"><parent link="base"/><child link="left"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="1" velocity="0.1"/></joint>
  <joint name="twin" type="prismatic"><parent link="base"/><child link="right"/>
    <axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="1" velocity="0.1"/>
    <mimic joint="finger" multiplier="1" offset="0"/></joint>
</robot>"""
    )
    model = qpik.load_robot(urdf)
    limit = qpik.EqualityConstraintLimit(model)
    assert limit.labels == ("joint:0[0]",)  # MuJoCo's URDF reader names no equality
    config = qpik.Configuration(model)
    posture = qpik.PostureTask(model, cost=[1.0, 0.0])
    posture.set_target([0.03, 0.0])
    for _ in range(20):
        config.integrate(qpik.step(config, [posture], dt=0.01, limits=[limit]).dq)
    np.testing.assert_allclose(config.q, [0.03, 0.03], atol=1e-9)


HAND = """
<mujoco>
  <worldbody>
    <body><joint name="p" axis="0 0 1" ref="0.2"/><geom size="0.05"/>
      <body pos="0.1 0 0"><joint name="m" axis="0 0 1"/><geom size="0.05"/>
        <body pos="0.1 0 0"><joint name="d" axis="0 0 1"/><geom size="0.05"/></body></body>
    </body>
    <body pos="1 0 0"><joint name="w" axis="0 1 0"/><geom size="0.05"/></body>
  </worldbody>
  <tendon>
    <fixed name="flexor"><joint joint="m" coef="1"/><joint joint="d" coef="-0.7"/></fixed>
    <fixed name="drive"><joint joint="p" coef="0.5"/><joint joint="w" coef="1.5"/></fixed>
    <fixed name="lock"><joint joint="d" coef="2"/></fixed>
  </tendon>
  <equality>
    <tendon name="couple" tendon1="flexor" tendon2="drive" polycoef="0.05 0.8 0.3 -0.2 0.1"/>
    <tendon name="hold" tendon1="lock" polycoef="0.1 0 0 0 0"/>
  </equality>
</mujoco>
"""


def test_fixed_tendon_equalities_follow_mujoco() -> None:
    """A tendon equality's residual is MuJoCo's efc_pos, its row the residual's derivative."""
    model = mujoco.MjModel.from_xml_string(HAND)
    limit = qpik.EqualityConstraintLimit(model)
    assert limit.labels == ("tendon:couple[0]", "tendon:hold[0]")
    rng = np.random.default_rng(3)
    data = mujoco.MjData(model)
    for _ in range(5):
        config = qpik.Configuration(model, model.qpos0 + rng.normal(size=model.nq))
        data.qpos[:] = config.q
        mujoco.mj_fwdPosition(model, data)
        np.testing.assert_allclose(limit.residual(config), data.efc_pos[: data.ne], atol=1e-12)
        np.testing.assert_allclose(
            limit.jacobian(config), data.efc_J.reshape(-1, model.nv)[: data.ne], atol=1e-12
        )


def test_unsupported_and_unknown_equalities_say_what_is_valid() -> None:
    model = mujoco.MjModel.from_xml_string(
        """<mujoco><worldbody>
          <body><joint name="a" axis="0 0 1"/><geom size="0.1"/><site name="p"/></body>
          <body pos="1 0 0"><joint name="b" axis="0 0 1"/><geom size="0.1"/><site name="q"/></body>
        </worldbody>
        <tendon><spatial name="t"><site site="p"/><site site="q"/></spatial></tendon>
        <equality><tendon name="rope" tendon1="t"/><joint name="pair" joint1="a" joint2="b"/>
        </equality></mujoco>"""
    )
    with pytest.raises(qpik.InvalidParameter, match=r"'rope' joins spatial tendon 't'.*names="):
        qpik.EqualityConstraintLimit(model)
    with pytest.raises(qpik.InvalidParameter, match="spatial tendon 't'"):
        qpik.EqualityConstraintLimit(model, names=["rope"])
    valid = "named 'cord'; the model's are: 'rope', 'pair'"
    with pytest.raises(qpik.InvalidParameter, match=valid):
        qpik.EqualityConstraintLimit(model, names=["cord"])
    assert qpik.EqualityConstraintLimit(model, names=["pair"]).labels == ("joint:pair[0]",)
    with pytest.raises(qpik.InvalidParameter, match="gain"):
        qpik.EqualityConstraintLimit(model, gain=0.0, names=["pair"])
    none = qpik.EqualityConstraintLimit(mujoco.MjModel.from_xml_string(FOUR_BAR), names=[])
    config = qpik.Configuration(mujoco.MjModel.from_xml_string(FOUR_BAR))
    assert none.equality(config, 0.01) is None
    assert none.violation(config.q, np.zeros(3), 0.01) == {"equality [m]": 0.0}


MIMIC = """
<mujoco>
  <worldbody>
    <body><joint name="lead" axis="0 0 1"/><geom size="0.05"/>
      <body pos="0.1 0 0"><joint name="twin" axis="0 0 1"/><geom size="0.05"/></body></body>
  </worldbody>
  <equality><joint name="mimic" joint1="twin" joint2="lead" polycoef="0 1 0 0 0"/></equality>
</mujoco>
"""


GRIP = (
    TWO_ARMS.split("<equality>")[0].replace("<freejoint/>", "")
    + """<equality>
    <weld name="grip" body1="h1" body2="h2"/></equality></mujoco>"""
)
"""TWO_ARMS' hands, on a fixed base, welded as they are at qpos0."""


@pytest.mark.parametrize(
    ("xml", "velocity"),
    [(MIMIC, 1.0), (GRIP, 2.0)],  # a URDF-style mimic, a weld, each broken by 0.1 rad
)
def test_a_broken_start_is_corrected_within_the_speed_limits(xml: str, velocity: float) -> None:
    """One step cannot remove the residual at this speed (the QP with the full correction has no
    solution); each step relaxes the rows, and the residual falls every step to zero."""
    model = mujoco.MjModel.from_xml_string(xml)
    q = model.qpos0.copy()
    q[model.jnt_qposadr[model.joint("twin" if xml is MIMIC else "b1").id]] += 0.1
    config = qpik.Configuration(model, q)
    equality = qpik.EqualityConstraintLimit(model)
    speed = qpik.JointVelocityLimit(model, velocity)
    posture = qpik.PostureTask(model)
    posture.set_target(config.q)
    dt, residuals = 0.01, [np.max(np.abs(equality.residual(config)))]
    for _ in range(300):
        limits: list[qpik.Limit] = [equality, speed]
        found = qpik.step(config, [posture], dt, limits)
        options = step_options(dt, 1e-2, "qp", "daqp", None)
        reference = step_with(config, [posture], limits, options)
        np.testing.assert_allclose(found.dq, reference.dq, rtol=0, atol=1e-12)
        assert found.status == reference.status
        if len(residuals) == 1:
            assert found.status.startswith("optimal, equalities relaxed to alpha=")
        assert np.all(np.abs(found.dq) <= velocity * dt * (1 + 1e-9) + 1e-12)
        config.integrate(found.dq)
        residuals.append(np.max(np.abs(equality.residual(config))))
    assert residuals[0] > 0.02
    falling = np.diff(residuals)
    moving = np.array(residuals[:-1]) > 1e-9
    assert np.all(falling[moving] < 0), residuals
    assert residuals[-1] < 1e-9
