<!--
  Mobile manipulator written for qpik: a differential-drive base carrying the UR5e arm of
  robots/ur5e.xml (the same DH kinematics, joint names, ranges and speed limits).
  Base: slide joints base_x and base_y along the world axes, then hinge base_yaw about z, all in
  body "base" at the top of the tree, so the base moves in the plane and drives along its own
  x axis, (cos yaw, sin yaw). The body's origin is the midpoint of the wheel axle, 0.1 m above
  the floor. Wheels: radius 0.1 m, track width (wheel to wheel) 0.5 m, carried as the custom
  numerics "wheel_radius" and "track_width" that qpik.DiffDriveBase reads. The base slides and
  yaw are unlimited; their speed limits are 1 m/s along each world axis and 2 rad/s.
  The arm's base sits on top of the chassis, 0.15 m ahead of the axle and 0.26 m above the floor,
  turned half a turn about z so that at home the arm reaches forward, over the front of the base.
  Site "ee" is the tool flange. Geometry is plain shapes, for visualisation and mass only.
-->
<mujoco model="diffdrive_arm">
  <compiler angle="radian" autolimits="true"/>
  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <global offwidth="1280" offheight="960"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.6 0.72 0.85" rgb2="0.12 0.16 0.22" width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.34 0.35 0.37" rgb2="0.27 0.28 0.3" width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="2 2" texuniform="true" reflectance="0.05"/>
  </asset>
  <default>
    <joint type="hinge" axis="0 0 1" damping="1" range="-6.283185 6.283185"/>
    <geom type="capsule" size="0.045" density="500" rgba="0.6 0.7 0.8 1"/>
  </default>
  <worldbody>
    <light name="top" pos="0 0 4" dir="0 0 -1" directional="true" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <geom name="floor" type="plane" size="5 5 0.01" material="floor" contype="0" conaffinity="0"/>
    <body name="base" pos="0 0 0.1">
      <joint name="base_x" type="slide" axis="1 0 0" limited="false"/>
      <joint name="base_y" type="slide" axis="0 1 0" limited="false"/>
      <joint name="base_yaw" type="hinge" axis="0 0 1" limited="false"/>
      <geom name="chassis" type="box" size="0.3 0.2 0.06" pos="0 0 0.1" rgba="0.3 0.4 0.6 1"/>
      <geom name="left_wheel" type="cylinder" size="0.1 0.03" pos="0 0.25 0" euler="1.5707963267948966 0 0" rgba="0.1 0.1 0.1 1"/>
      <geom name="right_wheel" type="cylinder" size="0.1 0.03" pos="0 -0.25 0" euler="1.5707963267948966 0 0" rgba="0.1 0.1 0.1 1"/>
      <geom name="caster" type="sphere" size="0.05" pos="-0.22 0 -0.05" rgba="0.1 0.1 0.1 1"/>
      <body name="arm_base" pos="0.15 0 0.16" euler="0 0 3.141592653589793">
        <geom fromto="0 0 0 0 0 0.08" size="0.06"/>
        <body name="shoulder_link">
          <joint name="shoulder_pan_joint"/>
          <geom fromto="0 0 0.08 0 0 0.1625"/>
          <body name="upper_arm_link" pos="0 0 0.1625" euler="1.5707963267948966 0 0">
            <joint name="shoulder_lift_joint"/>
            <geom fromto="0 0 0 -0.425 0 0"/>
            <body name="forearm_link" pos="-0.425 0 0">
              <joint name="elbow_joint" range="-3.141593 3.141593"/>
              <geom fromto="0 0 0 -0.3922 0 0" size="0.04"/>
              <body name="wrist_1_link" pos="-0.3922 0 0">
                <joint name="wrist_1_joint"/>
                <geom fromto="0 0 0 0 0 0.1333" size="0.035"/>
                <body name="wrist_2_link" pos="0 0 0.1333" euler="1.5707963267948966 0 0">
                  <joint name="wrist_2_joint"/>
                  <geom fromto="0 0 0 0 0 0.0997" size="0.035"/>
                  <body name="wrist_3_link" pos="0 0 0.0997" euler="-1.5707963267948966 0 0">
                    <joint name="wrist_3_joint"/>
                    <geom name="wrist_3" fromto="0 0 0 0 0 0.0996" size="0.03"/>
                    <site name="ee" pos="0 0 0.0996" size="0.01" rgba="1 0 0 1"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <custom>
    <numeric name="wheel_radius" data="0.1"/>
    <numeric name="track_width" data="0.5"/>
    <numeric name="max_velocity:base_x" data="1.0"/>
    <numeric name="max_velocity:base_y" data="1.0"/>
    <numeric name="max_velocity:base_yaw" data="2.0"/>
    <numeric name="max_velocity:shoulder_pan_joint" data="3.141593"/>
    <numeric name="max_velocity:shoulder_lift_joint" data="3.141593"/>
    <numeric name="max_velocity:elbow_joint" data="3.141593"/>
    <numeric name="max_velocity:wrist_1_joint" data="3.141593"/>
    <numeric name="max_velocity:wrist_2_joint" data="3.141593"/>
    <numeric name="max_velocity:wrist_3_joint" data="3.141593"/>
  </custom>
  <keyframe>
    <key name="home" qpos="0 0 0 0 -1.570796 1.570796 -1.570796 -1.570796 0"/>
  </keyframe>
</mujoco>
