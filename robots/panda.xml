<!--
  Franka Emika Panda, written for qpik from Franka's published modified (Craig) DH table:
    joint  a [m]     d [m]   alpha [rad]
      1    0         0.333    0
      2    0         0        -pi/2
      3    0         0.316    pi/2
      4    0.0825    0        pi/2
      5    -0.0825   0.384    -pi/2
      6    0         0        pi/2
      7    0.088     0        pi/2
   flange  0         0.107    0
  Each link frame is Rx(alpha) Tx(a) Tz(d) Rz(theta) from its parent, so a body sits at
  (a, -d sin(alpha), d cos(alpha)) with orientation Rx(alpha) and a hinge about its own z axis.
  Site "ee" is the hand's tool centre point, 0.1034 m past the flange and turned -pi/4 about z.
  Joint ranges and velocity limits [rad/s] are Franka's published ones.
  Geometry is plain capsules, for visualisation and mass only.
-->
<mujoco model="panda">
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
    <joint type="hinge" axis="0 0 1" damping="1"/>
    <geom type="capsule" size="0.05" density="500" rgba="0.9 0.9 0.9 1"/>
  </default>
  <worldbody>
    <light name="top" pos="0 0 4" dir="0 0 -1" directional="true" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <geom name="floor" type="plane" size="1 1 0.01" material="floor" contype="0" conaffinity="0"/>
    <body name="link0">
      <geom fromto="0 0 0 0 0 0.2" size="0.06"/>
      <body name="link1" pos="0 0 0.333">
        <joint name="joint1" range="-2.8973 2.8973"/>
        <geom fromto="0 0 -0.13 0 0 0"/>
        <body name="link2" euler="-1.5707963267948966 0 0">
          <joint name="joint2" range="-1.7628 1.7628"/>
          <geom fromto="0 0 0 0 -0.2 0"/>
          <body name="link3" pos="0 -0.316 0" euler="1.5707963267948966 0 0">
            <joint name="joint3" range="-2.8973 2.8973"/>
            <geom fromto="0 0 -0.1 0.0825 0 0"/>
            <body name="link4" pos="0.0825 0 0" euler="1.5707963267948966 0 0">
              <joint name="joint4" range="-3.0718 -0.0698"/>
              <geom fromto="0 0 0 -0.0825 0.1 0"/>
              <body name="link5" pos="-0.0825 0.384 0" euler="-1.5707963267948966 0 0">
                <joint name="joint5" range="-2.8973 2.8973"/>
                <geom fromto="0 0 -0.25 0 0 0" size="0.04"/>
                <body name="link6" euler="1.5707963267948966 0 0">
                  <joint name="joint6" range="-0.0175 3.7525"/>
                  <geom fromto="0 0 0 0.088 0 0" size="0.04"/>
                  <body name="link7" pos="0.088 0 0" euler="1.5707963267948966 0 0">
                    <joint name="joint7" range="-2.8973 2.8973"/>
                    <geom fromto="0 0 0 0 0 0.107" size="0.04"/>
                    <body name="hand" pos="0 0 0.107" euler="0 0 -0.7853981633974483">
                      <geom name="hand" type="box" size="0.02 0.1 0.03" pos="0 0 0.03"/>
                      <site name="ee" pos="0 0 0.1034" size="0.01" rgba="1 0 0 1"/>
                    </body>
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
    <numeric name="max_velocity:joint1" data="2.175"/>
    <numeric name="max_velocity:joint2" data="2.175"/>
    <numeric name="max_velocity:joint3" data="2.175"/>
    <numeric name="max_velocity:joint4" data="2.175"/>
    <numeric name="max_velocity:joint5" data="2.61"/>
    <numeric name="max_velocity:joint6" data="2.61"/>
    <numeric name="max_velocity:joint7" data="2.61"/>
  </custom>
  <keyframe>
    <key name="home" qpos="0 -0.785398 0 -2.356194 0 1.570796 0.785398"/>
  </keyframe>
</mujoco>
