<!--
  Four Franka Panda arms (the kinematics of panda.xml, prefixed arm1_ ... arm4_) on a floating
  torso: 6 + 4 x 7 = 34 degrees of freedom. qpik's large problem for benchmarks/step_speed.py.
-->
<mujoco model="quad_panda">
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
    <geom type="capsule" size="0.05" density="500" rgba="0.9 0.9 0.9 1"/>
  </default>
  <worldbody>
    <light name="top" pos="0 0 4" dir="0 0 -1" directional="true" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <body name="torso" pos="0 0 1">
      <freejoint name="floating_base"/>
      <geom type="box" size="0.35 0.35 0.1"/>
        <body name="arm1_link0" pos="0.3 0 0.1" euler="0 0 0">
          <geom fromto="0 0 0 0 0 0.2" size="0.06"/>
          <body name="arm1_link1" pos="0 0 0.333">
            <joint name="arm1_joint1" range="-2.8973 2.8973"/>
            <geom fromto="0 0 -0.13 0 0 0"/>
            <body name="arm1_link2" euler="-1.5707963267948966 0 0">
              <joint name="arm1_joint2" range="-1.7628 1.7628"/>
              <geom fromto="0 0 0 0 -0.2 0"/>
              <body name="arm1_link3" pos="0 -0.316 0" euler="1.5707963267948966 0 0">
                <joint name="arm1_joint3" range="-2.8973 2.8973"/>
                <geom fromto="0 0 -0.1 0.0825 0 0"/>
                <body name="arm1_link4" pos="0.0825 0 0" euler="1.5707963267948966 0 0">
                  <joint name="arm1_joint4" range="-3.0718 -0.0698"/>
                  <geom fromto="0 0 0 -0.0825 0.1 0"/>
                  <body name="arm1_link5" pos="-0.0825 0.384 0" euler="-1.5707963267948966 0 0">
                    <joint name="arm1_joint5" range="-2.8973 2.8973"/>
                    <geom fromto="0 0 -0.25 0 0 0" size="0.04"/>
                    <body name="arm1_link6" euler="1.5707963267948966 0 0">
                      <joint name="arm1_joint6" range="-0.0175 3.7525"/>
                      <geom fromto="0 0 0 0.088 0 0" size="0.04"/>
                      <body name="arm1_link7" pos="0.088 0 0" euler="1.5707963267948966 0 0">
                        <joint name="arm1_joint7" range="-2.8973 2.8973"/>
                        <geom fromto="0 0 0 0 0 0.107" size="0.04"/>
                        <body name="arm1_hand" pos="0 0 0.107" euler="0 0 -0.7853981633974483">
                          <geom name="arm1_hand" type="box" size="0.02 0.1 0.03" pos="0 0 0.03"/>
                          <site name="arm1_ee" pos="0 0 0.1034" size="0.01" rgba="1 0 0 1"/>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
        <body name="arm2_link0" pos="0 0.3 0.1" euler="0 0 1.5707963267948966">
          <geom fromto="0 0 0 0 0 0.2" size="0.06"/>
          <body name="arm2_link1" pos="0 0 0.333">
            <joint name="arm2_joint1" range="-2.8973 2.8973"/>
            <geom fromto="0 0 -0.13 0 0 0"/>
            <body name="arm2_link2" euler="-1.5707963267948966 0 0">
              <joint name="arm2_joint2" range="-1.7628 1.7628"/>
              <geom fromto="0 0 0 0 -0.2 0"/>
              <body name="arm2_link3" pos="0 -0.316 0" euler="1.5707963267948966 0 0">
                <joint name="arm2_joint3" range="-2.8973 2.8973"/>
                <geom fromto="0 0 -0.1 0.0825 0 0"/>
                <body name="arm2_link4" pos="0.0825 0 0" euler="1.5707963267948966 0 0">
                  <joint name="arm2_joint4" range="-3.0718 -0.0698"/>
                  <geom fromto="0 0 0 -0.0825 0.1 0"/>
                  <body name="arm2_link5" pos="-0.0825 0.384 0" euler="-1.5707963267948966 0 0">
                    <joint name="arm2_joint5" range="-2.8973 2.8973"/>
                    <geom fromto="0 0 -0.25 0 0 0" size="0.04"/>
                    <body name="arm2_link6" euler="1.5707963267948966 0 0">
                      <joint name="arm2_joint6" range="-0.0175 3.7525"/>
                      <geom fromto="0 0 0 0.088 0 0" size="0.04"/>
                      <body name="arm2_link7" pos="0.088 0 0" euler="1.5707963267948966 0 0">
                        <joint name="arm2_joint7" range="-2.8973 2.8973"/>
                        <geom fromto="0 0 0 0 0 0.107" size="0.04"/>
                        <body name="arm2_hand" pos="0 0 0.107" euler="0 0 -0.7853981633974483">
                          <geom name="arm2_hand" type="box" size="0.02 0.1 0.03" pos="0 0 0.03"/>
                          <site name="arm2_ee" pos="0 0 0.1034" size="0.01" rgba="1 0 0 1"/>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
        <body name="arm3_link0" pos="-0.3 0 0.1" euler="0 0 3.141592653589793">
          <geom fromto="0 0 0 0 0 0.2" size="0.06"/>
          <body name="arm3_link1" pos="0 0 0.333">
            <joint name="arm3_joint1" range="-2.8973 2.8973"/>
            <geom fromto="0 0 -0.13 0 0 0"/>
            <body name="arm3_link2" euler="-1.5707963267948966 0 0">
              <joint name="arm3_joint2" range="-1.7628 1.7628"/>
              <geom fromto="0 0 0 0 -0.2 0"/>
              <body name="arm3_link3" pos="0 -0.316 0" euler="1.5707963267948966 0 0">
                <joint name="arm3_joint3" range="-2.8973 2.8973"/>
                <geom fromto="0 0 -0.1 0.0825 0 0"/>
                <body name="arm3_link4" pos="0.0825 0 0" euler="1.5707963267948966 0 0">
                  <joint name="arm3_joint4" range="-3.0718 -0.0698"/>
                  <geom fromto="0 0 0 -0.0825 0.1 0"/>
                  <body name="arm3_link5" pos="-0.0825 0.384 0" euler="-1.5707963267948966 0 0">
                    <joint name="arm3_joint5" range="-2.8973 2.8973"/>
                    <geom fromto="0 0 -0.25 0 0 0" size="0.04"/>
                    <body name="arm3_link6" euler="1.5707963267948966 0 0">
                      <joint name="arm3_joint6" range="-0.0175 3.7525"/>
                      <geom fromto="0 0 0 0.088 0 0" size="0.04"/>
                      <body name="arm3_link7" pos="0.088 0 0" euler="1.5707963267948966 0 0">
                        <joint name="arm3_joint7" range="-2.8973 2.8973"/>
                        <geom fromto="0 0 0 0 0 0.107" size="0.04"/>
                        <body name="arm3_hand" pos="0 0 0.107" euler="0 0 -0.7853981633974483">
                          <geom name="arm3_hand" type="box" size="0.02 0.1 0.03" pos="0 0 0.03"/>
                          <site name="arm3_ee" pos="0 0 0.1034" size="0.01" rgba="1 0 0 1"/>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
        <body name="arm4_link0" pos="0 -0.3 0.1" euler="0 0 -1.5707963267948966">
          <geom fromto="0 0 0 0 0 0.2" size="0.06"/>
          <body name="arm4_link1" pos="0 0 0.333">
            <joint name="arm4_joint1" range="-2.8973 2.8973"/>
            <geom fromto="0 0 -0.13 0 0 0"/>
            <body name="arm4_link2" euler="-1.5707963267948966 0 0">
              <joint name="arm4_joint2" range="-1.7628 1.7628"/>
              <geom fromto="0 0 0 0 -0.2 0"/>
              <body name="arm4_link3" pos="0 -0.316 0" euler="1.5707963267948966 0 0">
                <joint name="arm4_joint3" range="-2.8973 2.8973"/>
                <geom fromto="0 0 -0.1 0.0825 0 0"/>
                <body name="arm4_link4" pos="0.0825 0 0" euler="1.5707963267948966 0 0">
                  <joint name="arm4_joint4" range="-3.0718 -0.0698"/>
                  <geom fromto="0 0 0 -0.0825 0.1 0"/>
                  <body name="arm4_link5" pos="-0.0825 0.384 0" euler="-1.5707963267948966 0 0">
                    <joint name="arm4_joint5" range="-2.8973 2.8973"/>
                    <geom fromto="0 0 -0.25 0 0 0" size="0.04"/>
                    <body name="arm4_link6" euler="1.5707963267948966 0 0">
                      <joint name="arm4_joint6" range="-0.0175 3.7525"/>
                      <geom fromto="0 0 0 0.088 0 0" size="0.04"/>
                      <body name="arm4_link7" pos="0.088 0 0" euler="1.5707963267948966 0 0">
                        <joint name="arm4_joint7" range="-2.8973 2.8973"/>
                        <geom fromto="0 0 0 0 0 0.107" size="0.04"/>
                        <body name="arm4_hand" pos="0 0 0.107" euler="0 0 -0.7853981633974483">
                          <geom name="arm4_hand" type="box" size="0.02 0.1 0.03" pos="0 0 0.03"/>
                          <site name="arm4_ee" pos="0 0 0.1034" size="0.01" rgba="1 0 0 1"/>
                        </body>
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
    <numeric name="max_velocity:arm1_joint1" data="2.175"/>
    <numeric name="max_velocity:arm1_joint2" data="2.175"/>
    <numeric name="max_velocity:arm1_joint3" data="2.175"/>
    <numeric name="max_velocity:arm1_joint4" data="2.175"/>
    <numeric name="max_velocity:arm1_joint5" data="2.61"/>
    <numeric name="max_velocity:arm1_joint6" data="2.61"/>
    <numeric name="max_velocity:arm1_joint7" data="2.61"/>
    <numeric name="max_velocity:arm2_joint1" data="2.175"/>
    <numeric name="max_velocity:arm2_joint2" data="2.175"/>
    <numeric name="max_velocity:arm2_joint3" data="2.175"/>
    <numeric name="max_velocity:arm2_joint4" data="2.175"/>
    <numeric name="max_velocity:arm2_joint5" data="2.61"/>
    <numeric name="max_velocity:arm2_joint6" data="2.61"/>
    <numeric name="max_velocity:arm2_joint7" data="2.61"/>
    <numeric name="max_velocity:arm3_joint1" data="2.175"/>
    <numeric name="max_velocity:arm3_joint2" data="2.175"/>
    <numeric name="max_velocity:arm3_joint3" data="2.175"/>
    <numeric name="max_velocity:arm3_joint4" data="2.175"/>
    <numeric name="max_velocity:arm3_joint5" data="2.61"/>
    <numeric name="max_velocity:arm3_joint6" data="2.61"/>
    <numeric name="max_velocity:arm3_joint7" data="2.61"/>
    <numeric name="max_velocity:arm4_joint1" data="2.175"/>
    <numeric name="max_velocity:arm4_joint2" data="2.175"/>
    <numeric name="max_velocity:arm4_joint3" data="2.175"/>
    <numeric name="max_velocity:arm4_joint4" data="2.175"/>
    <numeric name="max_velocity:arm4_joint5" data="2.61"/>
    <numeric name="max_velocity:arm4_joint6" data="2.61"/>
    <numeric name="max_velocity:arm4_joint7" data="2.61"/>
  </custom>
  <keyframe>
    <key name="home" qpos="0 0 1 1 0 0 0 0 -0.785398 0 -2.356194 0 1.570796 0.785398 0 -0.785398 0 -2.356194 0 1.570796 0.785398 0 -0.785398 0 -2.356194 0 1.570796 0.785398 0 -0.785398 0 -2.356194 0 1.570796 0.785398"/>
  </keyframe>
</mujoco>
