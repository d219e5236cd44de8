<!--
  X02-lite humanoid (Shanghai Droid Robotics), written for legged_srl from the published figures:
  168 cm tall, 28 kg, thigh and shank 0.35 m each, 5 actuated joints per leg
  (hip yaw, hip roll, hip pitch, knee, ankle pitch), knee peak torque 180 Nm.
  The upper body (torso, head, arms) is rigid and carries its mass; only the 10 leg joints move.
  Link masses: pelvis 4.0, torso 8.0, head 1.5, arms 2 x 1.5, per leg 5.75
  (hip yaw 0.6, hip roll 0.9, thigh 2.2, shank 1.4, foot 0.65)  ->  28.0 kg.
  Heights with straight legs: sole 0, ankle axis 0.06, knee 0.41, hip pitch 0.76, pelvis 0.85,
  head top 1.68.
  Joint order (actuators in the same order):
    left_hip_yaw left_hip_roll left_hip_pitch left_knee left_ankle_pitch,
    right_hip_yaw right_hip_roll right_hip_pitch right_knee right_ankle_pitch
  Signs: pitch joints rotate about +y (positive swings the foot backward); the knee bends
  positively (knee forward); hip roll about +x; hip yaw about +z.
  Position actuators are the joint PD (kp = gainprm, kd = -biasprm[2]); forcerange = torque limit.
-->
<mujoco model="x02_lite">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.005" integrator="implicitfast" iterations="10" ls_iterations="20"/>

  <default>
    <default class="x02">
      <!-- no joint dry friction (frictionloss): each joint's would add a constraint row to every
           world's solver (with 0.1 N m: a quarter of the Go2's physics time on an H100), for a
           torque below 0.3 % of the smallest limit (60 N m); viscous damping and armature stay -->
      <joint damping="0.5" armature="0.02"/>
      <geom contype="0" conaffinity="1" condim="3" friction="1.0 0.02 0.01" rgba="0.75 0.75 0.8 1"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="hip_yaw">
        <joint axis="0 0 1" range="-0.6 0.6"/>
        <position kp="100" kv="3" forcerange="-60 60"/>
      </default>
      <default class="hip_roll">
        <joint axis="1 0 0"/>
        <position kp="150" kv="4" forcerange="-100 100"/>
      </default>
      <default class="hip_pitch">
        <joint axis="0 1 0" range="-1.8 0.8"/>
        <position kp="400" kv="8" forcerange="-150 150"/>
      </default>
      <default class="knee">
        <joint axis="0 1 0" range="0.0 2.3"/>
        <position kp="500" kv="10" forcerange="-180 180"/>
      </default>
      <default class="ankle_pitch">
        <joint axis="0 1 0" range="-0.9 0.7"/>
        <position kp="600" kv="20" forcerange="-80 80"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="pelvis" pos="0 0 0.85" childclass="x02">
      <freejoint name="base"/>
      <inertial pos="0 0 0" mass="4.0" diaginertia="0.035 0.025 0.04"/>
      <geom name="pelvis" type="box" size="0.08 0.13 0.06" class="visual"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
      <!-- rigid upper body -->
      <body name="torso" pos="0 0 0.06">
        <inertial pos="0 0 0.25" mass="8.0" diaginertia="0.22 0.18 0.08"/>
        <geom name="torso" type="box" pos="0 0 0.25" size="0.09 0.16 0.25" class="visual"/>
        <body name="head" pos="0 0 0.61">
          <inertial pos="0 0 0.05" mass="1.5" diaginertia="0.008 0.008 0.008"/>
          <geom name="head" type="sphere" pos="0 0 0.05" size="0.11" class="visual"/>
          <site name="head_top" pos="0 0 0.16" size="0.01"/>
        </body>
        <body name="left_arm" pos="0 0.21 0.42">
          <inertial pos="0 0 -0.25" mass="1.5" diaginertia="0.035 0.035 0.002"/>
          <geom name="left_arm" type="capsule" fromto="0 0 0 0 0 -0.5" size="0.04" class="visual"/>
        </body>
        <body name="right_arm" pos="0 -0.21 0.42">
          <inertial pos="0 0 -0.25" mass="1.5" diaginertia="0.035 0.035 0.002"/>
          <geom name="right_arm" type="capsule" fromto="0 0 0 0 0 -0.5" size="0.04" class="visual"/>
        </body>
      </body>

      <!-- left leg -->
      <body name="left_hip_yaw_link" pos="0 0.1 -0.04">
        <inertial pos="0 0 -0.02" mass="0.6" diaginertia="0.001 0.001 0.001"/>
        <joint name="left_hip_yaw" class="hip_yaw"/>
        <body name="left_hip_roll_link" pos="0 0 -0.04">
          <inertial pos="0 0 -0.02" mass="0.9" diaginertia="0.0015 0.0015 0.0012"/>
          <joint name="left_hip_roll" class="hip_roll" range="-0.3 0.5"/>
          <body name="left_thigh" pos="0 0 -0.01">
            <inertial pos="0 0 -0.15" mass="2.2" diaginertia="0.024 0.024 0.003"/>
            <joint name="left_hip_pitch" class="hip_pitch"/>
            <geom name="left_thigh" type="capsule" fromto="0 0 0 0 0 -0.35" size="0.045" class="visual"/>
            <body name="left_shank" pos="0 0 -0.35">
              <inertial pos="0 0 -0.15" mass="1.4" diaginertia="0.015 0.015 0.0015"/>
              <joint name="left_knee" class="knee"/>
              <geom name="left_shank" type="capsule" fromto="0 0 0 0 0 -0.35" size="0.04" class="visual"/>
              <body name="left_foot" pos="0 0 -0.35">
                <inertial pos="0.02 0 -0.04" mass="0.65" diaginertia="0.0006 0.0025 0.0027"/>
                <joint name="left_ankle_pitch" class="ankle_pitch"/>
                <geom name="left_foot" type="box" pos="0.02 0 -0.04" size="0.11 0.045 0.02"/>
                <site name="left_foot" pos="0 0 -0.06" size="0.01"/>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- right leg (mirror of the left) -->
      <body name="right_hip_yaw_link" pos="0 -0.1 -0.04">
        <inertial pos="0 0 -0.02" mass="0.6" diaginertia="0.001 0.001 0.001"/>
        <joint name="right_hip_yaw" class="hip_yaw"/>
        <body name="right_hip_roll_link" pos="0 0 -0.04">
          <inertial pos="0 0 -0.02" mass="0.9" diaginertia="0.0015 0.0015 0.0012"/>
          <joint name="right_hip_roll" class="hip_roll" range="-0.5 0.3"/>
          <body name="right_thigh" pos="0 0 -0.01">
            <inertial pos="0 0 -0.15" mass="2.2" diaginertia="0.024 0.024 0.003"/>
            <joint name="right_hip_pitch" class="hip_pitch"/>
            <geom name="right_thigh" type="capsule" fromto="0 0 0 0 0 -0.35" size="0.045" class="visual"/>
            <body name="right_shank" pos="0 0 -0.35">
              <inertial pos="0 0 -0.15" mass="1.4" diaginertia="0.015 0.015 0.0015"/>
              <joint name="right_knee" class="knee"/>
              <geom name="right_shank" type="capsule" fromto="0 0 0 0 0 -0.35" size="0.04" class="visual"/>
              <body name="right_foot" pos="0 0 -0.35">
                <inertial pos="0.02 0 -0.04" mass="0.65" diaginertia="0.0006 0.0025 0.0027"/>
                <joint name="right_ankle_pitch" class="ankle_pitch"/>
                <geom name="right_foot" type="box" pos="0.02 0 -0.04" size="0.11 0.045 0.02"/>
                <site name="right_foot" pos="0 0 -0.06" size="0.01"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="left_hip_yaw" joint="left_hip_yaw" class="hip_yaw"/>
    <position name="left_hip_roll" joint="left_hip_roll" class="hip_roll"/>
    <position name="left_hip_pitch" joint="left_hip_pitch" class="hip_pitch"/>
    <position name="left_knee" joint="left_knee" class="knee"/>
    <position name="left_ankle_pitch" joint="left_ankle_pitch" class="ankle_pitch"/>
    <position name="right_hip_yaw" joint="right_hip_yaw" class="hip_yaw"/>
    <position name="right_hip_roll" joint="right_hip_roll" class="hip_roll"/>
    <position name="right_hip_pitch" joint="right_hip_pitch" class="hip_pitch"/>
    <position name="right_knee" joint="right_knee" class="knee"/>
    <position name="right_ankle_pitch" joint="right_ankle_pitch" class="ankle_pitch"/>
  </actuator>

  <!-- what the observation, rewards and metrics read. No accelerometer: nothing reads it, and an
       acceleration-stage sensor makes every physics step compute the body accelerations and
       constraint forces on top (mj_rnePostConstraint) -->
  <sensor>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <velocimeter name="imu_linvel" site="imu"/>
    <subtreecom name="com_pos" body="pelvis"/>
    <subtreelinvel name="com_vel" body="pelvis"/>
    <framepos name="left_foot_pos" objtype="site" objname="left_foot"/>
    <framepos name="right_foot_pos" objtype="site" objname="right_foot"/>
  </sensor>
</mujoco>
