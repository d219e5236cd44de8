"""SLIP reference -> joint targets a_ff (paper §3.4, "Feedforward Signal Design").

The SLIP gives the CoM p_m and the foot p_f of one virtual leg. Each real leg copies the virtual
leg's deviation from the stand pose: its foot target in the base frame is its default foot
position minus ((p_m - p_f) - r0), with r0 the stand offset. On the Go2 all four legs therefore
move together (pronking; the paper's synchronization reward pairs FL/FR and RL/RR), on the X02 both
legs. The IK turns foot targets into joint angles; joints the IK does not set keep their default.
Targets outside the leg's reach saturate at the reach (clamp) instead of raising mid-episode.
"""
from ..math import namespace


class Feedforward:
    def __init__(self, generator, ik, nominal_feet, ik_joint_index, default_joint_pos):
        """generator: SlipFSM or CosineOscillator; ik: BipedIK/QuadrupedIK; nominal_feet: (legs, 3) default
        foot sites in the base frame; ik_joint_index: (legs, 3) actuator index of each IK output;
        default_joint_pos: (n_joints,) default angles in actuator order."""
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
        n = q_ik.shape[0]
        out = self.default[None].repeat(n, 0) if xp.__name__ == "numpy" else self.default[None].repeat(n, 1)
        out[:, self._flat] = q_ik.reshape(n, -1)
        return out

    def step(self, dt):
        """Advance the reference by dt; return (targets, a_ff)."""
        t = self.gen.step(dt)
        return t, self.joint_targets(t)


def make_feedforward(cfg, num_envs, backend="torch", device=None, seed=0, calibration=None):
    """The feedforward of a task config: the generator named by ``control.feedforward`` + the IK.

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
    return Feedforward(gen, ik, nominal, index, default)
