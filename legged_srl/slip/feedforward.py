"""SLIP reference -> joint targets a_ff (paper §3.4, "Feedforward Signal Design").

The SLIP gives the CoM p_m and the foot p_f of one virtual leg. Each real leg copies the virtual
leg's deviation from the stand pose: its foot target in the base frame is its default foot
position minus ((p_m - p_f) - r0), with r0 the stand offset. On the Go2 all four legs therefore
move together (pronking; the paper's synchronization reward pairs FL/FR and RL/RR), on the X02 both
legs. The IK turns foot targets into joint angles; joints the IK does not set keep their default.
Targets outside the leg's reach saturate at the reach (clamp) instead of raising mid-episode.

The SLIP mass is the robot's whole-body CoM where a ``com_shift`` A is given: bending the legs moves
the CoM in the base frame by A times the deviation (``sim/model.py: com_shift``, fitted on the
model), so the legs deviate by (I + A)^-1 times the SLIP's and the CoM, not the base, follows the
mass (the push's ground impulse is then the SLIP's; ``scripts/reference_check.py``).

A joint PD on position targets lags the push by 0.6-0.9 rad on the Go2 and the push drives
backward; so in stance each leg also gets the torque -J^T f that makes its foot press the ground
with its share f of the SLIP's ground force (paper eq. (1)), times ``force_feedforward``, folded
into the target as tau / kp (the robot's own PD applies it); not in the landing (state 3), where
the SLIP's cushion, timed by its own touch-down, bounces a robot that landed at another moment.

A biped's legs are heavy: with the trunk level its push drives backward and the CoP leaves the soles
(``scripts/reference_check.py``). Where a ``centroidal_map`` C is given (``slip.centroidal``, fitted on
the model by ``sim/centroidal.py: fit_centroidal_map``), the trunk is planned to pitch and the base to
shift with the deviation, [pitch, dx, dz] = [1, dev] C, as the mapping that keeps the whole-body CoM on
the SLIP mass with no angular momentum about it does; the foot targets are those feet seen from the
pitched, shifted base and the ankles keep the soles level. The force feedforward's torques are then
those of the pitched legs, with the SLIP's force seen from the pitched base.

The SLIP is planar and knows no attitude. In stance the legs on the low side lengthen by
``stance_attitude_gain`` (roll, pitch: m per rad of the trunk's measured tilt, ``attitude`` set by the
env and the runtime): left against right legs for roll, front against rear for pitch (a biped has no
front legs), as Raibert's hoppers hold their body with the stance hip.
"""
import numpy as np

from ..math import namespace
from .fsm import ACCEL, CONTACT, FLIGHT, INIT, RECOVERY

FORCE_STATES = (INIT, CONTACT, ACCEL, RECOVERY)   # the SLIP states whose ground force the legs are driven with


def _deviation(targets):
    """(N, 2) the SLIP leg's deviation (x, z) from its stand offset."""
    return (targets.com_pos - targets.foot_pos) - targets.stand_offset


def _pitched(pitch, x, z):
    """World-frame (x, z) seen from a frame pitched by ``pitch`` (rad, > 0 nose down)."""
    xp = namespace(x)
    c, s = xp.cos(pitch), xp.sin(pitch)
    return c * x - s * z, s * x + c * z


class Feedforward:
    def __init__(self, generator, ik, nominal_feet, ik_joint_index, default_joint_pos, com_shift=None,
                 kp=None, force_feedforward=0.0, stance_attitude_gain=(0.0, 0.0), centroidal_map=None):
        """generator: SlipFSM or CosineOscillator; ik: BipedIK/QuadrupedIK; nominal_feet: (legs, 3) default
        foot sites in the base frame; ik_joint_index: (legs, 3) actuator index of each IK output;
        default_joint_pos: (n_joints,) default angles in actuator order; com_shift: (2, 2) A or None
        (the base follows the SLIP mass); kp: (n_joints,) PD stiffness, for force_feedforward (the
        share of the SLIP's ground force the stance legs are driven with; 0: position targets only);
        stance_attitude_gain: (roll, pitch) m of leg length per rad of tilt in stance (0: none);
        centroidal_map: (3, 3) C or None, [pitch, base dx, base dz] = [1, dev_x, dev_z] C (bipeds)."""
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
        self.com_shift = None if com_shift is None else np.asarray(com_shift, dtype=np.float64).reshape(2, 2)
        self._leg_map = None if com_shift is None else a.asarray(np.linalg.inv(np.eye(2) + self.com_shift).T)
        self.force_feedforward = float(force_feedforward)
        self.attitude_gain = [float(g) for g in stance_attitude_gain]
        if len(self.attitude_gain) != 2 or min(self.attitude_gain) < 0:
            raise ValueError(f"control.stance_attitude_gain must be (roll, pitch) >= 0, got {stance_attitude_gain}")
        # per leg: +1 left / -1 right (roll), +1 front / -1 rear / 0 a biped's (pitch)
        feet = np.asarray(nominal_feet)
        self._side = a.asarray(np.sign(feet[:, 1]))
        self._front = a.asarray(np.sign(feet[:, 0]) * (len(feet) > 2))
        self.attitude = None   # (N, 2) the trunk's measured roll and pitch (rad), set by the env and the runtime
        self.centroidal_map = None if centroidal_map is None else np.asarray(centroidal_map, dtype=np.float64).reshape(3, 3)
        if self.centroidal_map is not None and not hasattr(ik, "sole"):
            raise ValueError("slip.centroidal plans the trunk's pitch over level soles: bipeds only (ik.kind 'biped')")
        self._cmap = None if centroidal_map is None else a.asarray(self.centroidal_map)
        if self.force_feedforward:
            if kp is None or not hasattr(generator, "force"):
                raise ValueError("force_feedforward needs the PD's kp and a SLIP generator (control.feedforward = 'slip')")
            self.use_kp(kp)

    def use_kp(self, kp):
        """The PD stiffness (n_joints,) that turns the force feedforward into a target offset."""
        if self.force_feedforward:
            self._kp = self.gen.arr.asarray(kp)

    def planned_pitch(self, targets):
        """(N,) the trunk's planned pitch (rad; 0 without a centroidal map)."""
        return self._plan(_deviation(targets))[:, 0]

    def _plan(self, dev):
        """(N, 3) [pitch, base dx, base dz] of the centroidal map for the SLIP leg's deviation dev
        (zeros without a map)."""
        xp = namespace(dev)
        if self._cmap is None:
            return xp.stack([0 * dev[:, 0]] * 3, -1)
        return self._cmap[0][None] + dev @ self._cmap[1:]

    def _level_feet(self, dev):
        return self.legs_at(dev if self._leg_map is None else dev @ self._leg_map)

    def foot_targets(self, targets):
        """(N, legs, 3) foot targets in the base frame."""
        return self._feet_and_pitch(targets)[0]

    def _feet_and_pitch(self, targets):
        """The foot targets (N, legs, 3) in the base frame and the trunk's planned pitch (N,), None
        without a centroidal map."""
        dev = _deviation(targets)
        feet = self._level_feet(dev)
        planned = None
        if self._cmap is not None:   # the same feet seen from the planned (pitched, shifted) base
            plan = self._plan(dev)
            planned = plan[:, 0]
            xp = namespace(feet)
            x, z = _pitched(plan[:, 0:1], feet[..., 0] - plan[:, 1:2], feet[..., 2] - plan[:, 2:3])
            feet = xp.stack([x, feet[..., 1], z], -1)
        if self.attitude is None or not any(self.attitude_gain):
            return feet, planned
        xp = namespace(feet)
        roll, pitch = self.attitude[:, 0:1], self.attitude[:, 1:2]
        # roll > 0 lifts the left side, pitch > 0 lowers the nose: raise the feet of the high side
        dz = self.attitude_gain[0] * roll * self._side[None] - self.attitude_gain[1] * pitch * self._front[None]
        dz = xp.where((targets.state != FLIGHT)[:, None], dz, 0 * dz)
        return xp.stack([feet[..., 0], feet[..., 1], feet[..., 2] + dz], -1), planned

    def legs_at(self, dev):
        """(N, legs, 3) foot targets of every leg deviating by dev ((N, 2), x and z) from its stand pose."""
        xp = namespace(dev)
        d3 = xp.stack([dev[:, 0], 0 * dev[:, 0], dev[:, 1]], -1)
        return self.nominal[None] - d3[:, None, :]

    def joint_targets(self, targets):
        """(N, n_joints) a_ff in actuator order."""
        feet, pitch = self._feet_and_pitch(targets)
        out = self.joint_angles(feet, pitch)
        if self.force_feedforward:
            q_ik = out[:, self._flat].reshape(feet.shape)
            tau = self.leg_torques(targets, q_ik, pitch).reshape(feet.shape[0], -1)
            out[:, self._flat] = out[:, self._flat] + self.force_feedforward * tau / self._kp[self._flat]
        return out

    def joint_angles(self, feet, pitch=None):
        """(N, n_joints) joint angles for (N, legs, 3) foot targets; the IK's joints at their default.
        pitch: (N,) the trunk's pitch the soles are to be level at (bipeds; None: parallel to the trunk)."""
        xp = namespace(feet)
        q_ik = self.ik.solve(feet, clamp=True) if pitch is None else self.ik.solve(feet, clamp=True, pitch=pitch)
        n = q_ik.shape[0]
        out = self.default[None].repeat(n, 0) if xp.__name__ == "numpy" else self.default[None].repeat(n, 1)
        out[:, self._flat] = q_ik.reshape(n, -1)
        return out

    def leg_torques(self, targets, q_ik, pitch=None, eps=1e-3):
        """(N, legs, 3) joint torques -J^T f making each leg's foot press the ground with its share f of
        the SLIP's ground force (x, z; 0 in flight and landing); J by central differences of the IK's
        forward kinematics; pitch: (N,) the trunk's (the force turned into its frame; None: level)."""
        xp = namespace(q_ik)
        force = self.gen.force(targets.state, targets.com_pos, targets.com_vel, targets.foot_pos)
        driven = sum(targets.state == s for s in FORCE_STATES) > 0
        force = xp.where(driven[:, None], force, 0 * force)
        if pitch is not None:   # world -> base frame, as _feet_and_pitch turns the feet
            force = xp.stack(_pitched(pitch, force[:, 0], force[:, 1]), -1)
        legs = q_ik.shape[-2]
        f = xp.stack([force[:, 0], 0 * force[:, 0], force[:, 1]], -1)[:, None, :] / legs   # (N, 1, 3)
        cols = []
        for j in range(q_ik.shape[-1]):
            dq = 0 * q_ik
            dq[..., j] = eps
            dp = (self.ik.forward(q_ik + dq) - self.ik.forward(q_ik - dq)) / (2 * eps)   # (N, legs, 3): J[:, j]
            cols.append(-(dp * f).sum(-1))
        return xp.stack(cols, -1)

    def step(self, dt):
        """Advance the reference by dt; return (targets, a_ff)."""
        t = self.gen.step(dt)
        return t, self.joint_targets(t)


def make_feedforward(cfg, num_envs, backend="torch", device=None, seed=0, calibration=None, com_shift=None, kp=None,
                     centroidal_map=None):
    """The feedforward of a task config: the generator named by ``control.feedforward`` + the IK;
    com_shift: the model's (``sim/model.py: com_shift``), used where ``slip.whole_body_com``; kp: the
    PD stiffness per joint, for ``control.force_feedforward`` (needed where it is not 0); centroidal_map:
    the model's (``sim/centroidal.py: fit_centroidal_map``), used where ``slip.centroidal``.

    ``feedforward = "none"`` (the RL-only baseline) still builds the SLIP FSM: the rewards track its
    velocity and foot targets; the env then sends the default pose as a_ff instead."""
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
    default = default_angles(cfg)
    ik, nominal, index = legs(cfg.ik, cfg.asset.joint_names, default)
    force = float(cfg.control.force_feedforward) if kind == "slip" else 0.0
    attitude = tuple(cfg.control.stance_attitude_gain) if kind == "slip" else (0.0, 0.0)
    return Feedforward(gen, ik, nominal, index, default, com_shift if cfg.slip.whole_body_com else None,
                       kp=kp, force_feedforward=force, stance_attitude_gain=attitude,
                       centroidal_map=centroidal_map if cfg.slip.centroidal and kind == "slip" else None)


def legs(ik_cfg, joint_names, default_joint_pos):
    """(ik, nominal feet (legs, 3) in the base frame at the default angles, IK joint index (legs, 3))
    of an ``ik`` config (object or dict) over the actuated joints ``joint_names``."""
    from ..ik import make_ik

    names = list(joint_names)
    joints = ik_cfg["joints"] if isinstance(ik_cfg, dict) else ik_cfg.joints
    missing = [j for leg in joints for j in leg if j not in names]
    if missing:
        raise ValueError(f"ik.joints {missing} are not actuated joints; those are {names}")
    index = [[names.index(j) for j in leg] for leg in joints]
    ik = make_ik(ik_cfg)
    return ik, ik.forward(np.asarray(default_joint_pos, dtype=np.float64)[np.array(index)]), index


def default_angles(cfg):
    """(n_joints,) the task's default joint angles in actuator order (0 where it names none)."""
    return np.array([float(cfg.init_state.default_joint_angles.get(n, 0.0)) for n in cfg.asset.joint_names])
