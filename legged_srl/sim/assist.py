"""An outside torque that holds the trunk level: a training aid and a diagnosis, not part of SRL.

A critically damped PD on the trunk's attitude, natural frequency ``w`` rad/s on the whole robot's
inertia about its CoM at the default pose (``hold_inertia``): kp = I w^2, kd = 2 I w per axis. It acts on
the base body from outside, as an ideal attitude controller would. ``scripts/feedforward_check.py
--hold_attitude W`` uses it to show what the legs' push gives when the trunk cannot turn; training
(``assist.attitude_w``, decaying to 0 over ``assist.decay_iterations``) uses it as a curriculum: the
policy learns the push with the trunk held and then the attitude control as the hold fades.
"""
import mujoco
import numpy as np

from ..obs import quat_rotate
from ..utils.xp import namespace
from .model import default_qpos


def hold_inertia(model, cfg):
    """(3,) roll / pitch / yaw inertia of the whole robot about its CoM at the task's default pose,
    in the world frame (= the base frame, the base being level there): the hold's I."""
    d = mujoco.MjData(model)
    d.qpos[:] = default_qpos(model, cfg)
    mujoco.mj_forward(model, d)
    inertia = np.zeros((3, 3))
    for b in range(1, model.nbody):
        r, rot = d.xipos[b] - d.subtree_com[0], d.ximat[b].reshape(3, 3)
        inertia += rot @ np.diag(model.body_inertia[b]) @ rot.T + model.body_mass[b] * (r @ r * np.eye(3) - np.outer(r, r))
    return np.diag(inertia).copy()


def quat_to_rotvec(q):
    """(..., 4) quaternions (w, x, y, z) -> (..., 3) rotation vectors (axis x angle, |angle| <= pi)."""
    xp = namespace(q)
    flip = xp.where(q[..., :1] < 0, -1.0, 1.0)
    w, v = q[..., :1] * flip, q[..., 1:] * flip
    s = xp.sqrt((v * v).sum(-1))[..., None]
    angle = 2.0 * xp.arctan2(s, w)
    return v * xp.where(s > 1e-9, angle / xp.clip(s, 1e-9, None), 2.0)


def attitude_hold_torque(quat, ang_vel_body, inertia_diag, w):
    """World-frame torque (..., 3) on the base toward level: -(I w^2) rotvec - (2 I w) omega_body, rotated
    into the world. quat: base orientation; ang_vel_body: the base's angular velocity in its own frame
    (MuJoCo's free-joint qvel[3:6]); inertia_diag: (3,) whole-robot inertia; w: rad/s (number or tensor)."""
    tau_body = -(inertia_diag * w * w) * quat_to_rotvec(quat) - (inertia_diag * 2.0 * w) * ang_vel_body
    return quat_rotate(quat, tau_body)
