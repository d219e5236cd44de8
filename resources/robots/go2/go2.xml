<!--
  Unitree Go2 quadruped, written for legged_srl from Unitree's published description
  (kinematics, link masses, inertias, joint ranges, torque limits); primitive collisions only.
  Trunk 6.921 kg; per leg: hip 0.678, thigh 1.152, calf 0.154, foot 0.04  ->  15.02 kg in all.
  Hip joints at (+-0.1934, +-0.0465, 0) from the trunk origin; thigh joint 0.0955 m lateral;
  thigh and calf 0.213 m; foot sphere radius 0.022 m.
  Joint order (actuators in the same order): FL, FR, RL, RR legs, each hip, thigh, calf.
  Signs: hip (abduction) about +x, thigh and calf about +y (positive swings the foot backward).
  Torque limits 23.7 / 23.7 / 45.43 Nm (hip / thigh / calf) as actuator forcerange.
  Position actuators are the joint PD (kp = gainprm, kd = -biasprm[2]).
-->
<mujoco model="go2">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.005" integrator="implicitfast" iterations="10" ls_iterations="20"/>

  <default>
    <default class="go2">
      <!-- no joint dry friction (frictionloss): each joint's would add a constraint row to every
           world's solver (with 0.05 N m: a quarter of the Go2's physics time on an H100), for a
           torque below 0.3 % of the smallest limit (23.7 N m); viscous damping and armature stay -->
      <joint damping="0.1" armature="0.01"/>
      <geom contype="0" conaffinity="1" condim="3" friction="1.0 0.02 0.01" rgba="0.3 0.3 0.35 1"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="foot">
        <geom condim="3" friction="1.0 0.02 0.01" rgba="0.1 0.1 0.1 1"/>
      </default>
      <!-- PD kp 120 / kd 3: at kp 40 / kd 1 a joint damping of 2.0 N m s/rad stopped the SLIP controller
           (0.07 of its trials, here 0.96) and every policy trained on it (docs/experiments.md) -->
      <default class="hip">
        <joint axis="1 0 0" range="-1.0472 1.0472"/>
        <position kp="120" kv="3" forcerange="-23.7 23.7"/>
      </default>
      <default class="thigh">
        <joint axis="0 1 0"/>
        <position kp="120" kv="3" forcerange="-23.7 23.7"/>
      </default>
      <default class="calf">
        <joint axis="0 1 0" range="-2.7227 -0.83776"/>
        <position kp="120" kv="3" forcerange="-45.43 45.43"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" pos="0 0 0.35" childclass="go2">
      <freejoint name="base"/>
      <inertial pos="0.021112 0 -0.005366" mass="6.921" diaginertia="0.02448 0.098077 0.107"/>
      <geom name="trunk" type="box" size="0.1881 0.04675 0.057"/>
      <geom name="head" type="box" pos="0.285 0 0.01" size="0.05 0.04 0.04" class="visual"/>
      <site name="imu" pos="-0.02557 0 0.04232" size="0.01"/>
      <body name="FL_hip" pos="0.1934 0.0465 0">
        <inertial pos="-0.0054 0.00194 -0.000105" mass="0.678" diaginertia="0.00048 0.000884 0.000596"/>
        <joint name="FL_hip_joint" class="hip"/>
        <body name="FL_thigh" pos="0 0.0955 0">
          <inertial pos="-0.00374 -0.0223 -0.0327" mass="1.152" diaginertia="0.00584 0.0058 0.00103"/>
          <joint name="FL_thigh_joint" class="thigh" range="-1.5708 3.4907"/>
          <geom name="FL_thigh" type="capsule" fromto="0 0 0 0 0 -0.213" size="0.024" class="visual"/>
          <body name="FL_calf" pos="0 0 -0.213">
            <inertial pos="0.00548 -0.000975 -0.115" mass="0.154" diaginertia="0.00108 0.0011 0.0000329"/>
            <joint name="FL_calf_joint" class="calf"/>
            <geom name="FL_calf" type="capsule" fromto="0 0 0 0 0 -0.2" size="0.013" class="visual"/>
            <body name="FL_foot" pos="0 0 -0.213">
              <inertial pos="0 0 0" mass="0.04" diaginertia="0.0000096 0.0000096 0.0000096"/>
              <geom name="FL_foot" type="sphere" size="0.022" class="foot"/>
              <site name="FL_foot" pos="0 0 0" size="0.01"/>
            </body>
          </body>
        </body>
      </body>
      <body name="FR_hip" pos="0.1934 -0.0465 0">
        <inertial pos="-0.0054 -0.00194 -0.000105" mass="0.678" diaginertia="0.00048 0.000884 0.000596"/>
        <joint name="FR_hip_joint" class="hip"/>
        <body name="FR_thigh" pos="0 -0.0955 0">
          <inertial pos="-0.00374 0.0223 -0.0327" mass="1.152" diaginertia="0.00584 0.0058 0.00103"/>
          <joint name="FR_thigh_joint" class="thigh" range="-1.5708 3.4907"/>
          <geom name="FR_thigh" type="capsule" fromto="0 0 0 0 0 -0.213" size="0.024" class="visual"/>
          <body name="FR_calf" pos="0 0 -0.213">
            <inertial pos="0.00548 -0.000975 -0.115" mass="0.154" diaginertia="0.00108 0.0011 0.0000329"/>
            <joint name="FR_calf_joint" class="calf"/>
            <geom name="FR_calf" type="capsule" fromto="0 0 0 0 0 -0.2" size="0.013" class="visual"/>
            <body name="FR_foot" pos="0 0 -0.213">
              <inertial pos="0 0 0" mass="0.04" diaginertia="0.0000096 0.0000096 0.0000096"/>
              <geom name="FR_foot" type="sphere" size="0.022" class="foot"/>
              <site name="FR_foot" pos="0 0 0" size="0.01"/>
            </body>
          </body>
        </body>
      </body>
      <body name="RL_hip" pos="-0.1934 0.0465 0">
        <inertial pos="0.0054 0.00194 -0.000105" mass="0.678" diaginertia="0.00048 0.000884 0.000596"/>
        <joint name="RL_hip_joint" class="hip"/>
        <body name="RL_thigh" pos="0 0.0955 0">
          <inertial pos="-0.00374 -0.0223 -0.0327" mass="1.152" diaginertia="0.00584 0.0058 0.00103"/>
          <joint name="RL_thigh_joint" class="thigh" range="-0.5236 4.5379"/>
          <geom name="RL_thigh" type="capsule" fromto="0 0 0 0 0 -0.213" size="0.024" class="visual"/>
          <body name="RL_calf" pos="0 0 -0.213">
            <inertial pos="0.00548 -0.000975 -0.115" mass="0.154" diaginertia="0.00108 0.0011 0.0000329"/>
            <joint name="RL_calf_joint" class="calf"/>
            <geom name="RL_calf" type="capsule" fromto="0 0 0 0 0 -0.2" size="0.013" class="visual"/>
            <body name="RL_foot" pos="0 0 -0.213">
              <inertial pos="0 0 0" mass="0.04" diaginertia="0.0000096 0.0000096 0.0000096"/>
              <geom name="RL_foot" type="sphere" size="0.022" class="foot"/>
              <site name="RL_foot" pos="0 0 0" size="0.01"/>
            </body>
          </body>
        </body>
      </body>
      <body name="RR_hip" pos="-0.1934 -0.0465 0">
        <inertial pos="0.0054 -0.00194 -0.000105" mass="0.678" diaginertia="0.00048 0.000884 0.000596"/>
        <joint name="RR_hip_joint" class="hip"/>
        <body name="RR_thigh" pos="0 -0.0955 0">
          <inertial pos="-0.00374 0.0223 -0.0327" mass="1.152" diaginertia="0.00584 0.0058 0.00103"/>
          <joint name="RR_thigh_joint" class="thigh" range="-0.5236 4.5379"/>
          <geom name="RR_thigh" type="capsule" fromto="0 0 0 0 0 -0.213" size="0.024" class="visual"/>
          <body name="RR_calf" pos="0 0 -0.213">
            <inertial pos="0.00548 -0.000975 -0.115" mass="0.154" diaginertia="0.00108 0.0011 0.0000329"/>
            <joint name="RR_calf_joint" class="calf"/>
            <geom name="RR_calf" type="capsule" fromto="0 0 0 0 0 -0.2" size="0.013" class="visual"/>
            <body name="RR_foot" pos="0 0 -0.213">
              <inertial pos="0 0 0" mass="0.04" diaginertia="0.0000096 0.0000096 0.0000096"/>
              <geom name="RR_foot" type="sphere" size="0.022" class="foot"/>
              <site name="RR_foot" pos="0 0 0" size="0.01"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="FL_hip" joint="FL_hip_joint" class="hip"/>
    <position name="FL_thigh" joint="FL_thigh_joint" class="thigh"/>
    <position name="FL_calf" joint="FL_calf_joint" class="calf"/>
    <position name="FR_hip" joint="FR_hip_joint" class="hip"/>
    <position name="FR_thigh" joint="FR_thigh_joint" class="thigh"/>
    <position name="FR_calf" joint="FR_calf_joint" class="calf"/>
    <position name="RL_hip" joint="RL_hip_joint" class="hip"/>
    <position name="RL_thigh" joint="RL_thigh_joint" class="thigh"/>
    <position name="RL_calf" joint="RL_calf_joint" class="calf"/>
    <position name="RR_hip" joint="RR_hip_joint" class="hip"/>
    <position name="RR_thigh" joint="RR_thigh_joint" class="thigh"/>
    <position name="RR_calf" joint="RR_calf_joint" class="calf"/>
  </actuator>

  <!-- what the observation, rewards and metrics read. No accelerometer: nothing reads it, and an
       acceleration-stage sensor makes every physics step compute the body accelerations and
       constraint forces on top (mj_rnePostConstraint) -->
  <sensor>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <velocimeter name="imu_linvel" site="imu"/>
    <subtreecom name="com_pos" body="base"/>
    <subtreelinvel name="com_vel" body="base"/>
    <framepos name="FL_foot_pos" objtype="site" objname="FL_foot"/>
    <framepos name="FR_foot_pos" objtype="site" objname="FR_foot"/>
    <framepos name="RL_foot_pos" objtype="site" objname="RL_foot"/>
    <framepos name="RR_foot_pos" objtype="site" objname="RR_foot"/>
  </sensor>
</mujoco>
