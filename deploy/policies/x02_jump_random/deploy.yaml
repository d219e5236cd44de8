# legged_srl deploy bundle: the facts inside policy.onnx's metadata, for people.
bundle_version: 4
task: x02_jump_random
robot: x02_lite
scene: x02_lite/scene_flat.xml
joint_names: [left_hip_yaw, left_hip_roll, left_hip_pitch, left_knee, left_ankle_pitch, right_hip_yaw, right_hip_roll, right_hip_pitch,
  right_knee, right_ankle_pitch]
default_joint_pos: [0.0, 0.0, -0.35, 0.7, -0.35, 0.0, 0.0, -0.35, 0.7, -0.35]
kp: [100.0, 150.0, 400.0, 500.0, 600.0, 100.0, 150.0, 400.0, 500.0, 600.0]
kd: [3.0, 4.0, 8.0, 10.0, 20.0, 3.0, 4.0, 8.0, 10.0, 20.0]
torque_limit: [60.0, 100.0, 150.0, 180.0, 80.0, 60.0, 100.0, 150.0, 180.0, 80.0]
joint_lower: [-0.6, -0.3, -1.8, 0.0, -0.9, -0.6, -0.5, -1.8, 0.0, -0.9]
joint_upper: [0.6, 0.5, 0.8, 2.3, 0.7, 0.6, 0.3, 0.8, 2.3, 0.7]
total_mass: 28.0
k_b: [0.5235987901687622, 0.5235987901687622, 0.5235987901687622, 0.5235987901687622, 0.5235987901687622, 0.5235987901687622,
  0.5235987901687622, 0.5235987901687622, 0.5235987901687622, 0.5235987901687622]
control_dt: 0.01
sim_dt: 0.002
feedforward: slip
resync_touchdown: true
force_feedforward: 0.0
stance_attitude_gain: [0.0, 0.0]
jump_distance: [0.0, 0.3]
observation:
- {name: base_lin_vel, size: 3, scale: 1.0, noise: 0.1, start: 0}
- {name: base_ang_vel, size: 3, scale: 0.25, noise: 0.2, start: 3}
- {name: pitch, size: 1, scale: 1.0, noise: 0.02, start: 6}
- {name: roll, size: 1, scale: 1.0, noise: 0.02, start: 7}
- {name: delta_action, size: 10, scale: 1.0, noise: 0.01, start: 8}
- {name: joint_vel, size: 10, scale: 0.05, noise: 1.5, start: 18}
obs_dim: 28
action_dim: 10
foot_sites: [left_foot, right_foot]
slip:
  calibration_points: 25
  compress_min: 0.05
  damping: [650.0, 60.0, 60.0, 0.0, 600.0, 650.0]
  flight_tuck: 0.0
  gravity: 9.81
  landing_lead_s: 0.1
  lean_max: 0.12
  mass: 28.0
  min_flight_s: 0.1
  oscillator_com_amplitude: 0.07
  oscillator_leg_amplitude: 0.06
  oscillator_period_s: 1.55
  push_extension: 0.06
  settle_pos: 0.003
  settle_vel: 0.05
  stand_height: 0.82
  stiffness: [4000.0, 4500.0, 6500.0, 0.0, 5000.0, 4000.0]
  substeps: 2
  takeoff_extension: 0.03
  lean_ramp_s: 0.0
  whole_body_com: false
  placement_gain: 0.0
  distance_gain: 0.0
slip_calibration:
  lean: [0.0, 0.005, 0.01, 0.015, 0.02, 0.025, 0.03, 0.035, 0.04, 0.045, 0.05, 0.055, 0.06, 0.065, 0.07, 0.075, 0.08, 0.085,
    0.09, 0.095, 0.1, 0.105, 0.11, 0.115, 0.12]
  distance: [0.0, 0.0361086165858631, 0.06727055447331826, 0.09481971884329406, 0.12164196343866754, 0.14855655178183458,
    0.17452589592626688, 0.20068322781152284, 0.22461691598434544, 0.2505498969245248, 0.27521924847506934, 0.3026572474123503,
    0.3277620828907524, 0.3499929381155466, 0.375377402073911, 0.39755671705459444, 0.41834865844637065, 0.44274127996074025,
    0.46340122119363625, 0.4872851512008023, 0.5070183448642823, 0.5261874684157078, 0.5510855404006166, 0.5738206426506205,
    0.5918185817646724]
  cycle_time: [1.270000000000001, 1.380000000000001, 1.460000000000001, 1.500000000000001, 1.5300000000000011, 1.5600000000000012,
    1.5800000000000012, 1.6000000000000012, 1.6000000000000012, 1.6100000000000012, 1.6300000000000012, 1.6300000000000012,
    1.6500000000000012, 1.6500000000000012, 1.6600000000000013, 1.6500000000000012, 1.6600000000000013, 1.6700000000000013,
    1.6600000000000013, 1.6800000000000013, 1.6700000000000013, 1.6700000000000013, 1.6800000000000013, 1.6900000000000013,
    1.6900000000000013]
slip_com_shift: null
ik:
  hip_pos:
  - [0.0, 0.1, -0.09]
  - [0.0, -0.1, -0.09]
  joints:
  - [left_hip_pitch, left_knee, left_ankle_pitch]
  - [right_hip_pitch, right_knee, right_ankle_pitch]
  kind: biped
  shank_length: 0.35
  sole_offset: 0.06
  thigh_length: 0.35
  thigh_offset: []
max_pitch_deg: 30.0
max_roll_deg: 30.0
