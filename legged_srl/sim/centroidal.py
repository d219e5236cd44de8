"""The SLIP's motion as robot poses, one per control step, DR off: the shared base of
``eval/reference.py`` (judging it by inverse dynamics) and of the X02's centroidal plan.

Level (the feedforward's own mapping): the trunk level, moving with the SLIP mass, the feet at their
targets. Centroidal (bipeds): the same feet held in the world with level soles and, at every step, the
base's x, z and pitch solved (Newton) so that the whole-body CoM moves with the SLIP mass and the
angular momentum about it stays 0. ``fit_centroidal_map`` fits that base to the SLIP leg's deviation,
[pitch, dx, dz] = [1, dev_x, dev_z] C (least squares over one jump), which ``slip.centroidal``'s
feedforward then plans with (``slip/feedforward.py``).
"""
from dataclasses import dataclass

import numpy as np

from ..math import quat_rotate_inverse


class CentroidalPose:
    """The base (x, z, pitch) that puts the whole-body CoM at a target with zero angular momentum
    about it, the feet at given world points with level soles (biped legs: planar IK of the ankle)."""

    def __init__(self, m, d, ff, q0, qadr, dt):
        self.m, self.d, self.ff, self.q0, self.qadr, self.dt = m, d, ff, q0, qadr, dt
        self.prev = None

    def pose(self, u, feet_w):
        import math

        x, z, th = u
        q = self.q0.copy()
        q[0], q[2] = x, z
        q[3:7] = [math.cos(th / 2), 0.0, math.sin(th / 2), 0.0]
        feet_b = quat_rotate_inverse(np.repeat(q[None, 3:7], len(feet_w), 0), feet_w - q[0:3])   # pitched base frame
        q[self.qadr] = self.ff.joint_angles(feet_b[None], np.array([th]))[0]   # soles level in the world
        return q

    def residual(self, u, feet_w, com_target):
        import mujoco

        m, d = self.m, self.d
        q = self.pose(u, feet_w)
        d.qpos[:] = q
        d.qvel[:] = 0.0
        if self.prev is not None:   # backward differences: the momentum of the step into this pose
            mujoco.mj_differentiatePos(m, d.qvel, self.dt, self.prev, q)
        mujoco.mj_forward(m, d)
        mujoco.mj_subtreeVel(m, d)
        return np.array([d.subtree_com[1][0] - com_target[0], d.subtree_com[1][2] - com_target[1],
                         d.subtree_angmom[1][1]])

    def solve(self, u, feet_w, com_target, iterations=6, eps=1e-5):
        u = np.asarray(u, dtype=np.float64)
        for _ in range(iterations):
            r = self.residual(u, feet_w, com_target)
            J = np.stack([(self.residual(u + e, feet_w, com_target) - r) / eps for e in np.eye(3) * eps], -1)
            du = np.linalg.lstsq(J, -r, rcond=None)[0]
            u = u + du
            if np.abs(du).max() < 1e-8:
                break
        q = self.pose(u, feet_w)
        self.prev = q
        return u, q


@dataclass
class Motion:
    qpos: np.ndarray       # (T, nq) one pose per control step
    state: np.ndarray      # (T,) the SLIP state
    slip_pos: np.ndarray   # (T, 2) the SLIP mass (x, z)
    plan_x: np.ndarray     # (T, 3) [1, dev_x, dev_z] (centroidal)
    plan_y: np.ndarray     # (T, 3) [pitch, base dx, base dz] against the level pose (centroidal)

    def centroidal_map(self):
        """(3, 3) least-squares C with plan_y = plan_x C; None for a level motion."""
        return None if not len(self.plan_x) else np.linalg.lstsq(self.plan_x, self.plan_y, rcond=None)[0]


def reference_motion(cfg, m, cycles=1, max_steps=600, centroidal=False):
    """``cycles`` jumps of ``cfg``'s SLIP reference mapped onto MjModel ``m`` (module docstring)."""
    import mujoco

    from ..slip.feedforward import make_feedforward
    from ..slip.fsm import INIT
    from ..slip.terrain import landing_height
    from .model import com_shift, default_qpos, joint_qpos_adr

    if centroidal and cfg.ik.kind != "biped":
        raise ValueError(f"the centroidal mapping is for bipeds (ik.kind 'biped'), not {cfg.ik.kind!r}")
    # centroidal: the feet where the SLIP's are (its own CoM mapping replaces com_shift)
    ff = make_feedforward(cfg, 1, backend="numpy", com_shift=None if centroidal else com_shift(m, cfg),
                          kp=m.actuator_gainprm[:, 0])
    gen = ff.gen
    d = mujoco.MjData(m)
    q0 = default_qpos(m, cfg)
    d.qpos[:] = q0
    mujoco.mj_forward(m, d)
    gen.reset(None, foot_x=np.array([d.subtree_com[0][0]]), ground_height=0.0)
    p_f0 = gen.targets().foot_pos[0].copy()
    qadr, _ = joint_qpos_adr(m)
    dt = float(cfg.control.control_dt)
    states, qs, slip_pos, plan_x, plan_y = [], [], [], [], []
    if centroidal:
        solver = CentroidalPose(m, mujoco.MjData(m), ff, q0, qadr, dt)
        com0, p_m0 = d.subtree_com[1][[0, 2]].copy(), gen.targets().com_pos[0].copy()
        u = np.array([q0[0], q0[2], 0.0])
    for _ in range(max_steps):
        if cfg.terrain.box_front_x is not None:
            gen.landing_height = landing_height(gen, cfg.terrain)
        t = ff.gen.step(dt)
        foot_targets = ff.foot_targets(t)
        # the base where the feet are at their targets and the SLIP's foot is (in stance: stays)
        shift = (ff.nominal - foot_targets[0])[0]   # every leg moves alike
        q = q0.copy()
        q[0] += t.foot_pos[0, 0] - p_f0[0] + shift[0]
        q[2] += t.foot_pos[0, 1] - p_f0[1] + shift[2]
        if not centroidal:
            q[qadr] = ff.joint_angles(foot_targets)[0]   # the reference's pose (a_ff without the force's torques)
        else:   # the same feet in the world, the base solved for
            feet_w = q[0:3][None] + foot_targets[0]
            level = q[[0, 2]]
            u, q = solver.solve(u, feet_w, com0 + t.com_pos[0] - p_m0)
            plan_x.append(np.concatenate([[1.0], (t.com_pos[0] - t.foot_pos[0]) - t.stand_offset]))
            plan_y.append([u[2], u[0] - level[0], u[1] - level[1]])
        states.append(int(t.state[0]))
        qs.append(q)
        slip_pos.append(t.com_pos[0].copy())
        if int(gen.jumps[0]) >= cycles and int(t.state[0]) == INIT:
            break
    return Motion(np.array(qs), np.array(states), np.array(slip_pos), np.array(plan_x), np.array(plan_y))


def fit_centroidal_map(cfg, m=None):
    """(3, 3) C of ``slip/feedforward.py``'s centroidal plan for ``cfg`` on MjModel ``m`` (default: the
    task's), from one jump of the centroidal mapping (module docstring)."""
    from .model import load_model

    return reference_motion(cfg, load_model(cfg) if m is None else m, centroidal=True).centroidal_map()
