<!--
  Planar two-link arm of the seed's worked example: link lengths L1 = 2.0 m and L2 = 2.5 m,
  both hinges about the world z axis, the end effector (site "ee") at the tip of link 2.
  Forward kinematics: x = L1 cos q1 + L2 cos(q1 + q2), y = L1 sin q1 + L2 sin(q1 + q2).
  Start at the seed's configuration (0.3, -0.5) rad.
-->
<mujoco model="planar_2link">
  <compiler angle="radian" autolimits="true"/>
  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <global offwidth="1280" offheight="960"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.6 0.72 0.85" rgb2="0.12 0.16 0.22" width="256" height="256"/>
  </asset>
  <option gravity="0 0 0"/>
  <default>
    <joint type="hinge" axis="0 0 1" damping="1"/>
    <geom type="capsule" size="0.08" density="100" rgba="0.8 0.6 0.4 1"/>
  </default>
  <worldbody>
    <light name="top" pos="0 0 4" dir="0 0 -1" directional="true" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <body name="link1">
      <joint name="joint1" range="-3.141593 3.141593"/>
      <geom fromto="0 0 0 2.0 0 0"/>
      <body name="link2" pos="2.0 0 0">
        <joint name="joint2" range="-3.141593 3.141593"/>
        <geom name="link2" fromto="0 0 0 2.5 0 0" size="0.06"/>
        <site name="ee" pos="2.5 0 0" size="0.1" rgba="1 0 0 1"/>
      </body>
    </body>
  </worldbody>
  <custom>
    <numeric name="max_velocity:joint1" data="2.0"/>
    <numeric name="max_velocity:joint2" data="2.0"/>
  </custom>
  <keyframe>
    <key name="home" qpos="0.3 -0.5"/>
  </keyframe>
</mujoco>
