"""Unitree Go2 jump tasks (fixed 0.3 m; random U[0, 0.5] m; onto a 0.35 m box)."""
from ..base.legged_robot_config import LeggedRobotCfg, LeggedRobotCfgPPO

LEGS = ("FL", "FR", "RL", "RR")
LEG_JOINTS = ("hip", "thigh", "calf")


class Go2JumpCfg(LeggedRobotCfg):
    class env(LeggedRobotCfg.env):
        num_actions = 12

    class asset(LeggedRobotCfg.asset):
        scene = "go2/scene_flat.xml"
        joint_names = [f"{leg}_{j}" for leg in LEGS for j in LEG_JOINTS]
        foot_sites = [f"{leg}_foot" for leg in LEGS]
        base_body = "base"

    class init_state(LeggedRobotCfg.init_state):
        default_joint_angles = {**{f"{leg}_hip": 0.0 for leg in LEGS},
                                **{f"{leg}_thigh": 0.8 for leg in LEGS},
                                **{f"{leg}_calf": -1.5 for leg in LEGS}}
        base_height = 0.3333            # foot centres 0.3113 m below the base + foot radius 0.022 m

    class control(LeggedRobotCfg.control):
        k_b_deg = {"hip": 10.0, "thigh": 30.0, "calf": 60.0}   # paper: 10 / 30 / 60 hip / thigh / knee
        # the SLIP-only controller (no policy) jumps 6 times in 10 s at 0.8, falls at 0.6 and 1.0 (DR off)
        force_feedforward = 0.8
        # most falls of the SLIP controller alone with DR are sideways (roll): 0.1 m of leg per rad of
        # roll and pitch (docs/experiments.md)
        stance_attitude_gain = (0.1, 0.1)

    class commands(LeggedRobotCfg.commands):
        jump_distance = (0.3, 0.3)

    class slip(LeggedRobotCfg.slip):
        mass = 15.0
        stand_height = 0.29             # CoM 0.29 m above the foot centres at the default pose
        # the push (state 1): the SLIP controller alone, DR on, peaks near 2600 (0.93 of its trials, 0.82 at 2900)
        stiffness = [2500.0, 2800.0, 2600.0, 0.0, 2500.0, 2500.0]
        damping = [380.0, 30.0, 30.0, 0.0, 320.0, 380.0]
        push_extension = 0.10
        compress_min = 0.04
        takeoff_extension = 0.07
        landing_lead_s = 0.08
        # the SLIP controller alone (no policy), DR on: success 0.30 at 0, 0.78 at 0.1, 0.30 at 0.2 (docs/experiments.md)
        placement_gain = 0.1
        # the placement brakes: the SLIP controller alone jumps 0.150 m for 0.3 m open loop, 0.233 m at 1.75 (DR on);
        # at 1.75 a 64-env CPU run reaches 0.262 m per jump in 500 iterations, 0.240 m at 1.5 (docs/experiments.md)
        distance_gain = 1.75
        settle_pos = 0.001
        settle_vel = 0.05
        lean_max = 0.04
        oscillator_period_s = 1.5
        oscillator_com_amplitude = 0.09
        oscillator_leg_amplitude = 0.05

    class rewards(LeggedRobotCfg.rewards):
        k_p, k_y, k_r = 0.02, 2.0, 0.02  # paper: quadruped
        # the paper's weights with the total unclipped: clipped at 0 the Go2's hops flatten (docs/experiments.md)
        only_positive_rewards = False
        # FL vs FR and RL vs RR, hip abduction mirrored
        sync_pairs = [(f"{a}_{j}", f"{b}_{j}", -1.0 if j == "hip" else 1.0)
                      for a, b in (("FL", "FR"), ("RL", "RR")) for j in LEG_JOINTS]

    class domain_rand(LeggedRobotCfg.domain_rand):
        com_offset_m = (-0.03, 0.03)     # paper +-0.15 m, scaled: a larger shift moves the Go2 CoM (0.39 m hip span) off its stance
        # a real Go2's actuators, beyond the paper's table: viscous damping up to 2.5 N m s/rad, dry
        # friction up to 0.3 N m, rotor armature 0.005-0.02 kg m^2 (the model's 0.1 / 0 / 0.01 inside),
        # a target applied 0-4 control steps (0-40 ms) late
        joint_damping = (0.0, 2.5)
        joint_frictionloss = (0.0, 0.3)
        joint_armature = (0.005, 0.02)
        action_latency_steps = (0, 4)

    class ik(LeggedRobotCfg.ik):
        kind = "quadruped"
        thigh_length = 0.213
        shank_length = 0.213
        hip_pos = [[0.1934, 0.0465, 0.0], [0.1934, -0.0465, 0.0], [-0.1934, 0.0465, 0.0], [-0.1934, -0.0465, 0.0]]
        thigh_offset = [0.0955, -0.0955, 0.0955, -0.0955]
        joints = [[f"{leg}_{j}" for j in LEG_JOINTS] for leg in LEGS]


class Go2JumpCfgPPO(LeggedRobotCfgPPO):
    class runner(LeggedRobotCfgPPO.runner):
        # 500 on the CPU (96-step iterations, ~14.5 min on 2 cores); the GPU runs are flat from ~1400 on
        max_iterations = 2000

    class algorithm(LeggedRobotCfgPPO.algorithm):
        # no entropy bonus: with it the unclipped reward's runs widened their noise 0.05 -> 0.4 of k_b,
        # where the controller falls in half of the training worlds (docs/experiments.md)
        entropy_coef = 0.0


class Go2JumpRandomCfg(Go2JumpCfg):
    class commands(Go2JumpCfg.commands):
        jump_distance = (0.0, 0.5)


class Go2BoxJumpCfg(Go2JumpCfg):
    """Jump onto the 0.35 m box (front face 0.4 m ahead of the base), then on along its top."""

    class asset(Go2JumpCfg.asset):
        scene = "go2/scene_box.xml"

    class terrain(Go2JumpCfg.terrain):
        # the reference's front feet clear the face and one jump carries its rear feet onto the box
        # at every level (python scripts/slip_reference.py --task go2_box_jump)
        box_front_x = 0.4
        box_height = 0.35
        # on the full box from the start the policy learns to stand in front of it
        box_curriculum = True
        # and the reference with it: level 0 a long flat jump, the box SLIP below at the top
        start_push_stiffness = 1800.0   # on the box's long stroke (0.20 m) a soft spring
        start_distance = 0.7

    class rewards(Go2JumpCfg.rewards):
        # ours: the tracking terms alone never pay for reaching the top (the curriculum stalled at 0.12-0.18 m)
        weights = {**Go2JumpCfg.rewards.weights, "box": (2.0, 2.0)}

    class commands(Go2JumpCfg.commands):
        # the flat-ground distance of the box SLIP below: cut short by the box, it lands past the face
        jump_distance = (0.85, 0.85)

    class slip(Go2JumpCfg.slip):
        # a long, soft push: the CoM rises past box height + stand height within the calf's torque
        # (python scripts/reference_check.py --task go2_box_jump: 0.96 of its limit; 5900 N/m over
        # 0.10 m made the same jump at 1.24)
        stiffness = [2500.0, 2800.0, 3000.0, 0.0, 2500.0, 2500.0]
        push_extension = 0.20
        # the feet drawn up 12 cm at the apex so that the front feet clear the face
        flight_tuck = 0.12

