<!--
  Universal Robots UR5e, written for qpik from UR's published standard DH table:
    joint  a [m]     d [m]    alpha [rad]
      1    0         0.1625   pi/2
      2    -0.425    0        0
      3    -0.3922   0        0
      4    0         0.1333   pi/2
      5    0         0.0997   -pi/2
      6    0         0.0996   0
  Joint i turns about z of frame i-1, and frame i is Tz(d) Tx(a) Rx(alpha) from there, so the
  body after joint i sits at (a, 0, d) with orientation Rx(alpha). Site "ee" is the tool flange.
  Ranges follow UR's +-360 deg (elbow +-180 deg); every joint is rated 180 deg/s.
  Geometry is plain capsules, for visualisation and mass only.
-->
<mujoco model="ur5e">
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
    <geom name="floor" type="plane" size="1 1 0.01" material="floor" contype="0" conaffinity="0"/>
    <body name="base">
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
  </worldbody>
  <custom>
    <numeric name="max_velocity:shoulder_pan_joint" data="3.141593"/>
    <numeric name="max_velocity:shoulder_lift_joint" data="3.141593"/>
    <numeric name="max_velocity:elbow_joint" data="3.141593"/>
    <numeric name="max_velocity:wrist_1_joint" data="3.141593"/>
    <numeric name="max_velocity:wrist_2_joint" data="3.141593"/>
    <numeric name="max_velocity:wrist_3_joint" data="3.141593"/>
  </custom>
  <keyframe>
    <key name="home" qpos="0 -1.570796 1.570796 -1.570796 -1.570796 0"/>
  </keyframe>
</mujoco>
