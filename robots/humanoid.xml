<!--
  Floating-base humanoid written for qpik from published dimensions:
  * Unitree G1 (unitree.com/g1, specifications): height 1.32 m, thigh and calf 0.3 m each
    (their "thigh + calf length 0.6 m"), mass about 35 kg, and its 29-joint layout (legs 6 + 6,
    waist 3, arms 7 + 7) with joint ranges after G1's (rounded; the elbow's and the neck's ours).
  * D. A. Winter, Biomechanics and Motor Control of Human Movement (4th ed., 2009), table 4.1:
    segment lengths as fractions of height H = 1.32 m (upper arm 0.186 H = 0.245 m, forearm
    0.146 H = 0.193 m, shoulder width 0.259 H) and segment masses as fractions of 35 kg (trunk
    0.497, head 0.081, thigh 0.100, leg 0.0465, foot 0.0145, upper arm 0.028, forearm 0.016,
    hand 0.006).
  Axes: x forward, y left, z up. Free joint "root" at the pelvis; legs 6 DOF each (hip pitch,
  roll, yaw, knee, ankle pitch, roll), waist 3 (yaw, roll, pitch), arms 7 each (shoulder pitch,
  roll, yaw, elbow, wrist roll, pitch, yaw), neck 2: 31 hinges, nv = 37. Joints of one body share
  its origin (hip, ankle, waist, shoulder, wrist, neck centres). Pitch joints turn about +y, so
  a positive hip pitch swings the leg back, a positive knee bends it and a negative elbow flexes
  the forearm forward.
  Speed limits (custom numerics "max_velocity:JOINT", in rad/s; "root": 1.5 m/s linear, 4 rad/s
  angular) are ours, chosen for IK: 12 rad/s on legs and arms, 10 on the waist, 6 on the neck. Keyframe "home": standing, knees bent 0.6 rad,
  soles (sites left_foot and right_foot) flat on the floor at z = 0, arms hanging.
  Geometry is capsules, boxes and a sphere with the masses above, for the centre of mass and for
  distance queries (geoms "head", "torso", "chest", "pelvis", "left_hand", ...). The geoms that
  collision tests pair up are capsules and spheres, whose distance is smooth: between boxes the
  closest points jump from corner to corner, which no first-order row foresees.
-->
<mujoco model="humanoid">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0 0 -9.81"/>
  <visual>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6" specular="0.1 0.1 0.1"/>
  </visual>
  <default>
    <joint type="hinge" damping="1"/>
    <geom type="capsule" rgba="0.75 0.78 0.82 1"/>
  </default>
  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="5 5 0.01" rgba="0.3 0.3 0.3 1" contype="0" conaffinity="0"/>
    <body name="pelvis" pos="0 0 0.663201893">
      <freejoint name="root"/>
      <geom name="pelvis" fromto="0 -0.07 0 0 0.07 0" size="0.07" mass="5.0"/>
      <body name="left_thigh" pos="0 0.100 -0.05">
        <joint name="left_hip_pitch" axis="0 1 0" range="-2.53 2.88"/>
        <joint name="left_hip_roll" axis="1 0 0" range="-0.52 2.97"/>
        <joint name="left_hip_yaw" axis="0 0 1" range="-2.76 2.76"/>
        <geom name="left_thigh" fromto="0 0 -0.03 0 0 -0.27" size="0.05" mass="3.5"/>
        <body name="left_shin" pos="0 0 -0.3">
          <joint name="left_knee" axis="0 1 0" range="-0.09 2.88"/>
          <geom name="left_shin" fromto="0 0 -0.03 0 0 -0.27" size="0.04" mass="1.6"/>
          <body name="left_foot" pos="0 0 -0.3">
            <joint name="left_ankle_pitch" axis="0 1 0" range="-0.87 0.52"/>
            <joint name="left_ankle_roll" axis="1 0 0" range="-0.26 0.26"/>
            <geom name="left_foot" type="box" size="0.1 0.04 0.02" pos="0.03 0 -0.02" mass="0.5"/>
            <site name="left_foot" pos="0 0 -0.04" size="0.01" rgba="1 0 0 1"/>
          </body>
        </body>
      </body>
      <body name="right_thigh" pos="0 -0.100 -0.05">
        <joint name="right_hip_pitch" axis="0 1 0" range="-2.53 2.88"/>
        <joint name="right_hip_roll" axis="1 0 0" range="-2.97 0.52"/>
        <joint name="right_hip_yaw" axis="0 0 1" range="-2.76 2.76"/>
        <geom name="right_thigh" fromto="0 0 -0.03 0 0 -0.27" size="0.05" mass="3.5"/>
        <body name="right_shin" pos="0 0 -0.3">
          <joint name="right_knee" axis="0 1 0" range="-0.09 2.88"/>
          <geom name="right_shin" fromto="0 0 -0.03 0 0 -0.27" size="0.04" mass="1.6"/>
          <body name="right_foot" pos="0 0 -0.3">
            <joint name="right_ankle_pitch" axis="0 1 0" range="-0.87 0.52"/>
            <joint name="right_ankle_roll" axis="1 0 0" range="-0.26 0.26"/>
            <geom name="right_foot" type="box" size="0.1 0.04 0.02" pos="0.03 0 -0.02" mass="0.5"/>
            <site name="right_foot" pos="0 0 -0.04" size="0.01" rgba="1 0 0 1"/>
          </body>
        </body>
      </body>
      <body name="torso" pos="0 0 0.05">
        <joint name="waist_yaw" axis="0 0 1" range="-2.62 2.62"/>
        <joint name="waist_roll" axis="1 0 0" range="-0.52 0.52"/>
        <joint name="waist_pitch" axis="0 1 0" range="-0.52 0.52"/>
        <geom name="torso" fromto="0 0 0.04 0 0 0.16" size="0.09" mass="5.4"/>
        <geom name="chest" fromto="0 -0.07 0.25 0 0.07 0.25" size="0.1" mass="7.0"/>
        <site name="chest" pos="0.08 0 0.26" size="0.01" rgba="0 0 1 1"/>
          <body name="left_upper_arm" pos="0 0.170 0.28">
            <joint name="left_shoulder_pitch" axis="0 1 0" range="-3.09 2.67"/>
            <joint name="left_shoulder_roll" axis="1 0 0" range="-1.59 2.25"/>
            <joint name="left_shoulder_yaw" axis="0 0 1" range="-2.62 2.62"/>
            <geom name="left_upper_arm" fromto="0 0 -0.03 0 0 -0.215" size="0.035" mass="1.0"/>
            <body name="left_forearm" pos="0 0 -0.245">
              <joint name="left_elbow" axis="0 1 0" range="-2.6 0.1"/>
              <geom name="left_forearm" fromto="0 0 -0.02 0 0 -0.173" size="0.03" mass="0.56"/>
              <body name="left_hand" pos="0 0 -0.193">
                <joint name="left_wrist_roll" axis="0 0 1" range="-1.97 1.97"/>
                <joint name="left_wrist_pitch" axis="0 1 0" range="-1.61 1.61"/>
                <joint name="left_wrist_yaw" axis="1 0 0" range="-1.61 1.61"/>
                <geom name="left_hand" fromto="0 0 -0.03 0 0 -0.08" size="0.03" mass="0.21"/>
                <site name="left_hand" pos="0 0 -0.07" size="0.01" rgba="1 0 0 1"/>
              </body>
            </body>
          </body>
          <body name="right_upper_arm" pos="0 -0.170 0.28">
            <joint name="right_shoulder_pitch" axis="0 1 0" range="-3.09 2.67"/>
            <joint name="right_shoulder_roll" axis="1 0 0" range="-2.25 1.59"/>
            <joint name="right_shoulder_yaw" axis="0 0 1" range="-2.62 2.62"/>
            <geom name="right_upper_arm" fromto="0 0 -0.03 0 0 -0.215" size="0.035" mass="1.0"/>
            <body name="right_forearm" pos="0 0 -0.245">
              <joint name="right_elbow" axis="0 1 0" range="-2.6 0.1"/>
              <geom name="right_forearm" fromto="0 0 -0.02 0 0 -0.173" size="0.03" mass="0.56"/>
              <body name="right_hand" pos="0 0 -0.193">
                <joint name="right_wrist_roll" axis="0 0 1" range="-1.97 1.97"/>
                <joint name="right_wrist_pitch" axis="0 1 0" range="-1.61 1.61"/>
                <joint name="right_wrist_yaw" axis="1 0 0" range="-1.61 1.61"/>
                <geom name="right_hand" fromto="0 0 -0.03 0 0 -0.08" size="0.03" mass="0.21"/>
                <site name="right_hand" pos="0 0 -0.07" size="0.01" rgba="1 0 0 1"/>
              </body>
            </body>
          </body>
          <body name="head" pos="0 0 0.36">
            <joint name="neck_yaw" axis="0 0 1" range="-1.57 1.57"/>
            <joint name="neck_pitch" axis="0 1 0" range="-0.8 0.8"/>
            <geom name="neck" fromto="0 0 0 0 0 0.05" size="0.035" mass="0.3"/>
            <geom name="head" type="sphere" size="0.1" pos="0 0 0.15" mass="2.5"/>
            <site name="head" pos="0 0 0.15" size="0.01" rgba="0 0 1 1"/>
          </body>
        </body>
    </body>
  </worldbody>
  <custom>
    <numeric name="max_velocity:left_hip_pitch" data="12"/>
    <numeric name="max_velocity:left_hip_roll" data="12"/>
    <numeric name="max_velocity:left_hip_yaw" data="12"/>
    <numeric name="max_velocity:left_knee" data="12"/>
    <numeric name="max_velocity:left_ankle_pitch" data="12"/>
    <numeric name="max_velocity:left_ankle_roll" data="12"/>
    <numeric name="max_velocity:right_hip_pitch" data="12"/>
    <numeric name="max_velocity:right_hip_roll" data="12"/>
    <numeric name="max_velocity:right_hip_yaw" data="12"/>
    <numeric name="max_velocity:right_knee" data="12"/>
    <numeric name="max_velocity:right_ankle_pitch" data="12"/>
    <numeric name="max_velocity:right_ankle_roll" data="12"/>
    <numeric name="max_velocity:waist_yaw" data="10"/>
    <numeric name="max_velocity:waist_roll" data="10"/>
    <numeric name="max_velocity:waist_pitch" data="10"/>
    <numeric name="max_velocity:left_shoulder_pitch" data="12"/>
    <numeric name="max_velocity:left_shoulder_roll" data="12"/>
    <numeric name="max_velocity:left_shoulder_yaw" data="12"/>
    <numeric name="max_velocity:left_elbow" data="12"/>
    <numeric name="max_velocity:left_wrist_roll" data="12"/>
    <numeric name="max_velocity:left_wrist_pitch" data="12"/>
    <numeric name="max_velocity:left_wrist_yaw" data="12"/>
    <numeric name="max_velocity:right_shoulder_pitch" data="12"/>
    <numeric name="max_velocity:right_shoulder_roll" data="12"/>
    <numeric name="max_velocity:right_shoulder_yaw" data="12"/>
    <numeric name="max_velocity:right_elbow" data="12"/>
    <numeric name="max_velocity:right_wrist_roll" data="12"/>
    <numeric name="max_velocity:right_wrist_pitch" data="12"/>
    <numeric name="max_velocity:right_wrist_yaw" data="12"/>
    <numeric name="max_velocity:neck_yaw" data="6"/>
    <numeric name="max_velocity:neck_pitch" data="6"/>
    <numeric name="max_velocity:root" data="1.5 4"/>
  </custom>
  <keyframe>
    <key name="home" qpos="0 0 0.663201893 1 0 0 0 -0.3 0.0 0.0 0.6 -0.3 0.0 -0.3 0.0 0.0 0.6 -0.3 0.0 0.0 0.0 0.0 0.0 0.2 0.0 -0.4 0.0 0.0 0.0 0.0 -0.2 0.0 -0.4 0.0 0.0 0.0 0.0 0.0"/>
  </keyframe>
</mujoco>
