"""Task configuration, legged_gym style: one nested class per concern; a robot/task subclasses
and overrides only what differs. Joint gains, torque limits and joint ranges live in the MJCF
(position actuators), not here: the model is their one source."""
from ...config import BaseConfig


class LeggedRobotCfg(BaseConfig):
    class env:
        num_envs = 4096
        num_actions = None              # = number of actuators of the model (checked)
        episode_length_s = 10.0         # 1000 control steps at 100 Hz (paper §3.4 termination)
        obs_noise_level = 1.0           # x the observation declaration's noise on the policy input (0: none)

    class asset:
        scene = None                    # MJCF scene under resources/robots/
        joint_names = []                # the documented actuator order (checked against the model)
        foot_sites = []
        base_body = None

    class init_state:
        default_joint_angles = {}       # joint name -> rad; a_ff of "no feedforward"
        base_height = None              # m, base origin above the ground at the default pose
        joint_noise = 0.02              # rad, uniform noise on the initial joint angles

    class control:
        control_dt = 0.01               # 100 Hz (paper §4.1)
        k_b_deg = {}                    # joint-name substring -> k_b (paper Table key_parameters), degrees
        feedforward = "slip"            # slip | oscillator | none  (none: RL-only PPO baseline)
        resync_touchdown = True         # the SLIP's flight ends when the robot lands (DESIGN §3)
        force_feedforward = 0.0         # share of the SLIP's ground force the stance legs push with (slip/feedforward.py)
        stance_attitude_gain = (0.0, 0.0)  # m of leg length per rad of roll, pitch in stance (slip/feedforward.py)
        offset_window = None            # (start, end) control steps after a reset where the joints' offsets are measured (slip/offsets.py)

    class commands:
        jump_distance = (0.2, 0.2)      # m per jump, U[lo, hi] sampled at each jump

    class slip:
        # point mass and the six states' parameters, indexed by state + 1 (states -1, 0, 1, 2, 3, 4)
        mass = None
        gravity = 9.81
        stand_height = None             # CoM above the foot site at the default pose (m)
        stiffness = []                  # N/m
        damping = []                    # N s/m
        push_extension = None
        compress_min = None
        takeoff_extension = None
        landing_lead_s = None
        settle_pos = None
        settle_vel = None
        substeps = 2                    # semi-implicit Euler steps per control step (omega dt ~ 0.08)
        lean_max = None
        calibration_points = 25
        min_flight_s = 0.1              # a robot touch-down ends the reference's flight only after this
        flight_tuck = 0.0               # m the flight leg is drawn up at the apex (feet over a step; fsm.py)
        lean_ramp_s = 0.0               # s state -1 eases into the lean (0: a step in the spring force; fsm.py)
        whole_body_com = True           # the SLIP mass is the whole-body CoM, not the base (slip/feedforward.py)
        centroidal = False              # bipeds: the trunk pitches so the CoM follows the mass with no angular momentum
        placement_gain = 0.0            # s the landing feet go further ahead per m/s the robot is faster (fsm.py)
        distance_gain = 0.0             # jump-to-jump distance feedback on the robot's travel (fsm.py; 0: open loop)
        oscillator_period_s = None      # "w/o FSM" ablation
        oscillator_com_amplitude = None
        oscillator_leg_amplitude = None

    class ik:
        kind = None                     # biped | quadruped
        thigh_length = None
        shank_length = None
        hip_pos = []                    # per leg, hip (pitch or abduction) axis in the base frame
        sole_offset = 0.0               # biped: foot site below the ankle axis
        thigh_offset = []               # quadruped: signed lateral thigh offset per leg
        joints = []                     # per leg, the joint names the IK sets, in its output order

    class terrain:
        box_front_x = None              # box-jump scene: the box's front face (m); None: flat ground
        box_height = 0.0
        box_curriculum = False          # box height per world from 0 up in box_levels steps (legged_gym-style)
        box_levels = 8
        # with the box curriculum, the reference too: level 0 jumps with this push stiffness
        # (slip.stiffness of state 1) and distance, the top level is the task's own SLIP; None: off
        start_push_stiffness = None
        start_distance = None

    class rewards:
        # r = r_live + w1 r_ori + w2 r_vel + w3 r_syn + w4 r_pos (paper §3.4, eq. total reward)
        k_p, k_y, k_r = 0.1, 0.5, 0.1   # orientation coefficients (paper Table key_parameters)
        # (early, late) stage weights, paper Table key_parameters; the live reward is 1 throughout;
        # a term weighted (0, 0) is off (train.py --disable_reward NAME)
        weights = {"live": (1.0, 1.0), "orientation": (2.0, 1.0), "velocity": (0.5, 1.0),
                   "sync": (0.0, 1.0), "foot_pos": (1.0, 1.0),
                   "box": (0.0, 0.0)}   # ours: every foot on the box top (box jump only)
        # documented switch: the late-stage weights apply from this PPO iteration on
        late_stage_iteration = 300
        # legged_gym's convention: a negative total per step is clipped at 0, else PPO learns to fall early
        only_positive_rewards = True
        sync_pairs = []                 # (joint, joint, sign): r_syn compares q_a with sign * q_b

    class termination:
        max_pitch_deg = 30.0            # paper §3.4
        max_roll_deg = 30.0

    class domain_rand:
        # paper Table domain_rand_params; see legged_srl/sim/domain_rand.py for how each row is applied
        enabled = True
        base_mass_delta_kg = (-3.0, 3.0)
        com_offset_m = (-0.15, 0.15)    # scaled per robot (subclasses)
        friction = (0.5, 1.5)
        restitution = (0.2, 1.0)
        min_dampratio = 0.2             # e above ~0.53 is floored here: a near-undamped contact chatters at dt 5 ms
        push_interval_s = 4.0
        push_vel_xy = 0.5               # m/s, magnitude up to
        push_ang_vel = 0.4              # rad/s, magnitude up to
        motor_strength = (0.9, 1.2)
        motor_offset_rad = (-0.05, 0.05)
        kp_scale = (0.8, 1.3)
        kd_scale = (0.5, 1.5)
        gravity_interval_s = 7.0
        gravity_duration_s = 1.0
        gravity_delta = 0.5             # m/s^2 per axis
        # ours, beyond the paper's table, per world and episode: joint damping (N m s/rad), friction loss
        # (N m), armature (kg m^2) as (lo, hi) on every actuated joint, and the control steps a target is
        # applied late; None / (0, 0): the model's own, no latency (on for the Go2: go2_config.py)
        joint_damping = None
        joint_frictionloss = None
        joint_armature = None
        action_latency_steps = (0, 0)

    class sim:
        dt = 0.005                      # physics step (s); decimation = control_dt / dt
        graph_step = True               # GPU (MuJoCo Warp): capture the whole env step in one CUDA graph
        # MuJoCo Warp's contact and constraint buffers per world (None: sized from the model,
        # legged_srl/sim/warp_sim.py); an overflow is reported in the log (/sim/overflow)
        nconmax = None
        njmax = None


class LeggedRobotCfgPPO(BaseConfig):
    seed = 1

    class policy:
        actor_hidden_dims = [512, 256, 128]
        critic_hidden_dims = [512, 256, 128]
        activation = "elu"
        init_noise_std = 0.05            # x k_b: at 0.2 the controller alone falls in half of the training worlds

    class algorithm:
        value_loss_coef = 1.0
        use_clipped_value_loss = True
        clip_param = 0.2
        entropy_coef = 0.005
        num_learning_epochs = 5
        num_mini_batches = 4
        learning_rate = 1e-3
        schedule = "adaptive"
        gamma = 0.99
        lam = 0.95
        desired_kl = 0.01
        max_grad_norm = 1.0

    class runner:
        experiment_name = None          # None: the task's name (logs/<task>/), set by the task registry
        run_name = ""
        max_iterations = 1500
        num_steps_per_env = 24
        save_interval = 100
