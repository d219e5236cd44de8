"""SLIP reference -> joint targets a_ff (paper §3.4, "Feedforward Signal Design").

The SLIP gives the CoM p_m and the foot p_f of one virtual leg. Each real leg copies the virtual
leg's deviation from the stand pose: its foot target in the base frame is its default foot
position minus ((p_m - p_f) - r0), with r0 the stand offset. On the Go2 all four legs therefore
move together (pronking; the paper's synchronization reward pairs FL/FR and RL/RR), on the X02 both
legs. The IK turns foot targets into joint angles; joints the IK does not set keep their default.
Targets outside the leg's reach saturate at the reach (clamp) instead of raising mid-episode.

``force_gain`` (config ``control.force_feedforward``; 0 in the paper) adds a force feedforward in the SLIP
states ``force_states`` (``control.force_feedforward_states``, the push by default): the
SLIP's ground force on the mass (paper eq. (1), zero in flight), shared equally by the legs, through
each leg's Jacobian transpose at its IK angles as joint torques tau = -J^T f, folded into the joint
target as tau / kp (a position PD kp (q* + tau/kp - q) - kd dq gives kp (q* - q) - kd dq + tau). Joint
PD alone lags the push: the legs extend but do not drive the CoM forward (``scripts/feedforward_check.py``).
Open loop like the foot targets: the base frame is taken as the SLIP's (trunk level).
"""
from ..obs import quat_to_rpy
from ..utils.config import by_joint_name
from ..utils.xp import namespace


class Feedforward:
    def __init__(self, generator, ik, nominal_feet, ik_joint_index, default_joint_pos, force_gain=0.0, kp=None,
                 force_states=(1,)):
        """generator: SlipFSM or CosineOscillator; ik: BipedIK/QuadrupedIK; nominal_feet: (legs, 3) default
        foot sites in the base frame; ik_joint_index: (legs, 3) actuator index of each IK output;
        default_joint_pos: (n_joints,) default angles in actuator order; force_gain: the force
        feedforward's gain (0: off); kp: (n_joints,) the PD's stiffness, needed when force_gain != 0;
        force_states: the SLIP states it acts in."""
        self.gen = generator
        self.ik = ik
        a = generator.arr
        self.nominal = a.asarray(nominal_feet)
        self.default = a.asarray(default_joint_pos)
        self.index = [[int(i) for i in leg] for leg in ik_joint_index]
        flat = [i for leg in self.index for i in leg]
        if len(set(flat)) != len(flat) or max(flat) >= len(default_joint_pos):
            raise ValueError(f"ik_joint_index {self.index} must name distinct actuators < {len(default_joint_pos)}")
        self._flat = a.asarray(flat, dtype=(a.xp.int64 if a.xp.__name__ == "numpy" else a.xp.long))
        self.force_gain = float(force_gain)
        self.force_states = [int(v) for v in force_states]
        self._inv_kp = None
        if self.force_gain and not hasattr(generator, "force"):
            raise ValueError("control.force_feedforward needs the SLIP feedforward (its generator has no ground force)")
        self.set_kp(kp)

    def set_kp(self, kp):
        """The PD stiffness (n_joints,) the force feedforward divides by (in place: a captured step reads it)."""
        if not self.force_gain:
            return
        n = len(self.default)
        if kp is None or len(kp) != n or min(float(k) for k in kp) <= 0:
            raise ValueError(f"control.force_feedforward needs kp > 0 for each of the {n} joints, got {kp}")
        # (legs, 3); "* 1.0": an array of its own, as asarray's small constants are shared and read-only
        inv = self.gen.arr.asarray([[1.0 / float(kp[i]) for i in leg] for leg in self.index]) * 1.0
        if self._inv_kp is not None and hasattr(self._inv_kp, "copy_"):
            self._inv_kp.copy_(inv)
        else:
            self._inv_kp = inv

    def foot_targets(self, targets):
        """(N, legs, 3) foot targets in the base frame."""
        xp = namespace(targets.com_pos)
        dev = (targets.com_pos - targets.foot_pos) - targets.stand_offset  # (N, 2) virtual-leg deviation
        d3 = xp.stack([dev[:, 0], 0 * dev[:, 0], dev[:, 1]], -1)
        return self.nominal[None] - d3[:, None, :]

    def joint_targets(self, targets):
        """(N, n_joints) a_ff in actuator order."""
        xp = namespace(targets.com_pos)
        q_ik = self.ik.solve(self.foot_targets(targets), clamp=True)  # (N, legs, 3)
        if self.force_gain:
            q_ik = q_ik + self.force_gain * self.leg_torques(targets, q_ik) * self._inv_kp
        n = q_ik.shape[0]
        out = self.default[None].repeat(n, 0) if xp.__name__ == "numpy" else self.default[None].repeat(n, 1)
        out[:, self._flat] = q_ik.reshape(n, -1)
        return out

    def leg_torques(self, targets, q_ik, eps=1e-3):
        """(N, legs, 3) joint torques -J^T f that make each leg's foot push the ground with its share f
        of the SLIP's ground force (x, z in the base frame); J by central differences of the IK's
        forward kinematics."""
        xp = namespace(q_ik)
        force = self.gen.force(targets.state, targets.com_pos, targets.com_vel, targets.foot_pos)
        force = force * in_states(targets.state, self.force_states, force[:, 0])[:, None]
        legs = q_ik.shape[-2]
        f = xp.stack([force[:, 0], 0 * force[:, 0], force[:, 1]], -1)[:, None, :] / legs   # (N, 1, 3)
        cols = []
        for j in range(q_ik.shape[-1]):
            dq = 0 * q_ik
            dq[..., j] = eps
            dp = (self.ik.forward(q_ik + dq) - self.ik.forward(q_ik - dq)) / (2 * eps)   # (N, legs, 3) = J[:, j]
            cols.append(-(dp * f).sum(-1))
        return xp.stack(cols, -1)

    def step(self, dt):
        """Advance the reference by dt; return (targets, a_ff)."""
        t = self.gen.step(dt)
        return t, self.joint_targets(t)


def make_feedforward(cfg, num_envs, backend="torch", device=None, seed=0, calibration=None, kp=None):
    """The feedforward of a task config: the generator named by ``control.feedforward`` + the IK
    (kp: (n_joints,) the PD stiffness, for ``control.force_feedforward``).

    ``feedforward = "none"`` (the RL-only baseline) still builds the SLIP FSM: the rewards track its
    velocity and foot targets; the env then sends the default pose as a_ff instead."""
    import numpy as np

    from ..ik import make_ik
    from .fsm import SlipFSM
    from .oscillator import CosineOscillator

    kind = cfg.control.feedforward
    dist = tuple(cfg.commands.jump_distance)
    if kind in ("slip", "none"):
        gen = SlipFSM(cfg.slip, num_envs, dist, backend, device, seed, calibration=calibration)
    elif kind == "oscillator":
        gen = CosineOscillator(cfg.slip, num_envs, dist, backend, device, seed)
    else:
        raise ValueError(f"control.feedforward must be 'slip', 'oscillator' or 'none', got {kind!r}")
    names = list(cfg.asset.joint_names)
    default = np.array([cfg.init_state.default_joint_angles.get(n, 0.0) for n in names])
    missing = [j for leg in cfg.ik.joints for j in leg if j not in names]
    if missing:
        raise ValueError(f"ik.joints {missing} are not actuated joints of {cfg.asset.scene}")
    index = [[names.index(j) for j in leg] for leg in cfg.ik.joints]
    ik = make_ik(cfg.ik)
    nominal = ik.forward(default[np.array(index)])
    force = float(cfg.control.force_feedforward)
    if force and kp is None:   # the PD stiffness lives in the model (its position actuators)
        from ..sim.model import load_model, model_facts
        kp = model_facts(load_model(cfg), cfg)["kp"]
    return Feedforward(gen, ik, nominal, index, default, force, kp, cfg.control.force_feedforward_states)


def servo_gains(joint_names, gains_by_name):
    """(n_joints, 2) [kp, kd] per joint from control.attitude_servo (joint-name substring -> [kp, kd]; the
    longest matching key wins, unmatched joints get 0), or None when the servo is off (empty mapping)."""
    if not gains_by_name:
        return None
    rows = (by_joint_name(gains_by_name, joint) or (0.0, 0.0) for joint in joint_names)
    return [[float(kp), float(kd)] for kp, kd in rows]


def attitude_servo(quat, gyro, state, gains, states):
    """Joint-target offsets (N, n_joints) from the trunk's pitch: gains (n_joints, 2) = [rad/rad, rad/(rad/s)]
    on the pitch of ``quat`` and the body pitch rate ``gyro[:, 1]``, in the SLIP states ``states`` only.
    Not in the paper (off by default): an ankle strategy for the X02's push (docs/experiments.md)."""
    _, pitch, _ = quat_to_rpy(quat)
    on = in_states(state, states, pitch)
    return on[:, None] * (gains[:, 0] * pitch[:, None] + gains[:, 1] * gyro[:, 1:2])


def in_states(state, states, like):
    """(N,) 1.0 where the SLIP state is one of ``states``, else 0.0 (numpy or torch, as ``like``)."""
    xp = namespace(like)
    zero = 0 * like
    on = zero
    for s in states:
        on = on + xp.where(state == int(s), 1.0 + zero, zero)
    return on
