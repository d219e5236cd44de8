"""X02-lite jump tasks (paper §4: fixed 0.2 m per jump; random U[0, 0.3] m)."""
from ..base.legged_robot_config import LeggedRobotCfg

LEGS = ("left", "right")
LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch")


class X02JumpCfg(LeggedRobotCfg):
    class env(LeggedRobotCfg.env):
        num_actions = 10

    class asset(LeggedRobotCfg.asset):
        scene = "x02_lite/scene_flat.xml"
        joint_names = [f"{leg}_{j}" for leg in LEGS for j in LEG_JOINTS]
        foot_sites = ["left_foot", "right_foot"]
        base_body = "pelvis"

    class init_state(LeggedRobotCfg.init_state):
        # knees bent 0.7 rad, sole flat: the IK of the stand pose
        default_joint_angles = {**{f"{leg}_hip_pitch": -0.35 for leg in LEGS},
                                **{f"{leg}_knee": 0.7 for leg in LEGS},
                                **{f"{leg}_ankle_pitch": -0.35 for leg in LEGS}}
        base_height = 0.8076

    class control(LeggedRobotCfg.control):
        k_b_deg = {"": 30.0}            # paper: 30 for the biped (every joint)
        # half the SLIP's ground force as stance torques: the controller alone (DR off) lands its
        # jumps from 0.4 to 0.7, falls at 0.3 and 0.8 (docs/experiments.md)
        force_feedforward = 0.5
        # the legs of the low side lengthen in stance (m per rad of roll): without it a third of the
        # controller's DR-on falls are sideways (docs/experiments.md)
        stance_attitude_gain = (0.5, 0.0)
        # the joints' offsets from their tracking error in the first lean (the X02's encoders read the
        # joint): DR on, the controller alone lands 0.32 of its trials against 0.21 (docs/experiments.md)
        offset_window = (5, 25)

    class commands(LeggedRobotCfg.commands):
        jump_distance = (0.2, 0.2)

    class slip(LeggedRobotCfg.slip):
        mass = 28.0
        stand_height = 0.82             # CoM 0.82 m above the soles at the default pose
        # a push of 6500 N/m needs 3x the hip's torque even with the centroidal plan (reference_check.py)
        stiffness = [3000.0, 3500.0, 4000.0, 0.0, 3500.0, 3500.0]
        damping = [650.0, 60.0, 60.0, 0.0, 600.0, 650.0]
        push_extension = 0.06           # state 1 rest length beyond L_0 (m)
        compress_min = 0.05             # state 0 -> 1 needs at least this compression (m)
        takeoff_extension = 0.01        # state 1 -> 2 at this extension (m): before the knee is straight
        landing_lead_s = 0.1            # foot lands ahead of the CoM by this times v_x (s)
        # with the roll gain above, Raibert's placement doubles the controller's DR-on success (docs/experiments.md)
        placement_gain = 0.15
        settle_pos = 0.003
        settle_vel = 0.05
        lean_max = 0.12
        # a stepped lean puts the centre of pressure 0.13 m behind the sole (scripts/reference_check.py)
        lean_ramp_s = 0.3
        # with the CoM following the SLIP the X02's legs run into their reach in the push: the ankle
        # needs 2.7x its torque, the push drives backward (scripts/reference_check.py); the base follows
        whole_body_com = False
        # ... the trunk pitches instead, so the CoM follows the mass with no angular momentum about it
        centroidal = True
        oscillator_period_s = 1.75      # the FSM's cycle at 0.2 m
        oscillator_com_amplitude = 0.07
        oscillator_leg_amplitude = 0.06

    class rewards(LeggedRobotCfg.rewards):
        k_p, k_y, k_r = 0.1, 0.5, 0.1   # paper: biped
        # velocity weight 2 in both stages (paper: 0.5 / 1), as for the Go2: the X02 jumps twice as far (docs/experiments.md)
        weights = {**LeggedRobotCfg.rewards.weights, "velocity": (2.0, 2.0)}
        # left vs right, roll and yaw mirrored
        sync_pairs = [(f"left_{j}", f"right_{j}", -1.0 if j in ("hip_yaw", "hip_roll") else 1.0) for j in LEG_JOINTS]

    class domain_rand(LeggedRobotCfg.domain_rand):
        com_offset_m = (-0.05, 0.05)     # paper +-0.15 m, scaled: the X02 pelvis is 0.16 m deep: +-0.05 m keeps the CoM over the 0.22 m feet

    class sim(LeggedRobotCfg.sim):
        # at 5 ms the X02's SLIP controller alone falls in every world (DR on): from scratch on one GPU
        # a run holds episodes of 758 steps at iteration 200 against 248 at 5 ms (docs/experiments.md)
        dt = 0.002

    class ik(LeggedRobotCfg.ik):
        kind = "biped"
        thigh_length = 0.35
        shank_length = 0.35
        hip_pos = [[0.0, 0.1, -0.09], [0.0, -0.1, -0.09]]
        sole_offset = 0.06
        joints = [[f"{leg}_hip_pitch", f"{leg}_knee", f"{leg}_ankle_pitch"] for leg in LEGS]


class X02JumpRandomCfg(X02JumpCfg):
    class commands(X02JumpCfg.commands):
        jump_distance = (0.0, 0.3)

