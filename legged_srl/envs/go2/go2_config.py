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

    class commands(LeggedRobotCfg.commands):
        jump_distance = (0.3, 0.3)

    class slip(LeggedRobotCfg.slip):
        mass = 15.0
        stand_height = 0.29             # CoM 0.29 m above the foot centres at the default pose
        stiffness = [2500.0, 2800.0, 2900.0, 0.0, 2500.0, 2500.0]
        damping = [380.0, 30.0, 30.0, 0.0, 320.0, 380.0]
        push_extension = 0.10
        compress_min = 0.04
        takeoff_extension = 0.07
        landing_lead_s = 0.08
        settle_pos = 0.001
        settle_vel = 0.05
        lean_max = 0.04
        oscillator_period_s = 1.5
        oscillator_com_amplitude = 0.09
        oscillator_leg_amplitude = 0.05

    class rewards(LeggedRobotCfg.rewards):
        k_p, k_y, k_r = 0.02, 2.0, 0.02  # paper: quadruped
        # velocity weight 2 in both stages (paper: 0.5 / 1). On an H100 with the paper's weights the Go2
        # held > 950 but hopped 0.06 m per jump; with 2 it jumps 0.22-0.27 m for the 0.3 m command.
        weights = {**LeggedRobotCfg.rewards.weights, "velocity": (2.0, 2.0)}
        # FL vs FR and RL vs RR, hip abduction mirrored
        sync_pairs = [(f"{a}_{j}", f"{b}_{j}", -1.0 if j == "hip" else 1.0)
                      for a, b in (("FL", "FR"), ("RL", "RR")) for j in LEG_JOINTS]

    class domain_rand(LeggedRobotCfg.domain_rand):
        com_offset_m = (-0.03, 0.03)     # paper +-0.15 m, scaled: a larger shift moves the Go2 CoM (0.39 m hip span) off its stance

    class ik(LeggedRobotCfg.ik):
        kind = "quadruped"
        thigh_length = 0.213
        shank_length = 0.213
        hip_pos = [[0.1934, 0.0465, 0.0], [0.1934, -0.0465, 0.0], [-0.1934, 0.0465, 0.0], [-0.1934, -0.0465, 0.0]]
        thigh_offset = [0.0955, -0.0955, 0.0955, -0.0955]
        joints = [[f"{leg}_{j}" for j in LEG_JOINTS] for leg in LEGS]


class Go2JumpRandomCfg(Go2JumpCfg):
    class commands(Go2JumpCfg.commands):
        jump_distance = (0.0, 0.5)


class Go2BoxJumpCfg(Go2JumpCfg):
    """Jump onto the 0.35 m box (front face 0.25 m ahead of the base), then on along its top."""

    class asset(Go2JumpCfg.asset):
        scene = "go2/scene_box.xml"

    class terrain(Go2JumpCfg.terrain):
        box_front_x = 0.25
        box_height = 0.35
        # the default preset's runs stopped jumping in front of the full box (apex 0.005 m at
        # iteration 468, one H100): start flush with the floor and raise the box as worlds land on it.
        # Not enough on its own: a CPU run (64 envs, 1006 iterations, the previous 0.5 m reference)
        # stood at level 0 too, before the box's front face.
        box_curriculum = True
        # and the reference with it: go2_jump's SLIP (push 2900 N/m, 0.3 m) at level 0, the box SLIP
        # below at the top
        start_push_stiffness = 2900.0
        start_distance = 0.3

    class commands(Go2JumpCfg.commands):
        # the flat-ground distance of this SLIP whose flight, cut short by the box, still carries
        # the CoM 0.545 m forward before touch-down: the rear feet (0.21 m behind it) land on the box
        jump_distance = (0.8, 0.8)

    class slip(Go2JumpCfg.slip):
        # a harder push: the CoM rises past box height + stand height (apex 0.74 m, take-off v_z
        # 2.75 m/s) and comes down on extended legs. The previous 3700 N/m with 0.5 m peaked at
        # 0.56 m and touched down at CoM x = 0.26 m, the rear feet short of the box's front face.
        stiffness = [2500.0, 2800.0, 5500.0, 0.0, 2500.0, 2500.0]
        # the feet drawn up 8 cm at the apex: the go2_jump policy, run on go2_jump's SLIP over a 0.1 m
        # box, tripped on the front face with its front feet (32 envs x 999 steps, CPU: 103 falls;
        # 42 with this tuck, 53 with 0.15 m; none either way without the box)
        flight_tuck = 0.08


class Go2JumpCfgPPO(LeggedRobotCfgPPO):
    """PPO for the Go2 tasks: the default preset as it is (each task logs under its own name)."""
