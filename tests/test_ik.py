"""IK: FK(IK(p)) = p, and the IK agrees with MuJoCo's own kinematics of our models."""
import mujoco
import numpy as np
import pytest
import torch

from legged_srl.ik import BipedIK, QuadrupedIK, make_ik
from legged_srl.sim import load_model
from legged_srl.sim.model import joint_qpos_adr

N = 1000


def random_targets(cfg, ik, rng):
    """Reachable foot targets: FK of random joint angles inside the model's ranges."""
    m = load_model(cfg)
    names = list(cfg.asset.joint_names)
    idx = np.array([[names.index(j) for j in leg] for leg in cfg.ik.joints])
    lo = m.jnt_range[m.actuator_trnid[:, 0], 0][idx]
    hi = m.jnt_range[m.actuator_trnid[:, 0], 1][idx]
    if cfg.ik.kind == "biped":
        lo[:, 1] = np.maximum(lo[:, 1], 0.2)   # keep away from the straight-knee singularity
        q = rng.uniform(lo, hi, size=(N,) + lo.shape)
        q[..., 2] = -(q[..., 0] + q[..., 1])   # the IK keeps the sole flat
    else:
        hi[:, 2] = np.minimum(hi[:, 2], -0.9)
        lo[:, 1], hi[:, 1] = -0.5, 1.8          # thigh: the working range, foot below the hip
        lo[:, 0], hi[:, 0] = -0.6, 0.6
        q = rng.uniform(lo, hi, size=(N,) + lo.shape)
    return ik.forward(q), q, idx


def test_fk_ik_identity(robot_cfg):
    ik = make_ik(robot_cfg.ik)
    p, _, _ = random_targets(robot_cfg, ik, np.random.default_rng(0))
    q = ik.solve(p)
    assert np.abs(ik.forward(q) - p).max() < 1e-6
    # the same in torch (float64), as in training
    pt = torch.as_tensor(p)
    assert (ik.forward(ik.solve(pt)) - pt).abs().max().item() < 1e-6


def test_ik_matches_mujoco(robot_cfg):
    ik = make_ik(robot_cfg.ik)
    m = load_model(robot_cfg)
    d = mujoco.MjData(m)
    qadr, _ = joint_qpos_adr(m)
    p, _, idx = random_targets(robot_cfg, ik, np.random.default_rng(1))
    q = ik.solve(p)
    site_ids = [m.site(s).id for s in robot_cfg.asset.foot_sites]
    worst = 0.0
    for k in range(N):
        d.qpos[:] = m.qpos0
        d.qpos[3:7] = [1, 0, 0, 0]
        d.qpos[0:3] = 0
        for leg in range(idx.shape[0]):
            d.qpos[qadr[idx[leg]]] = q[k, leg]
        mujoco.mj_kinematics(m, d)
        worst = max(worst, np.abs(d.site_xpos[site_ids] - p[k]).max())
    assert worst < 1e-3, f"foot site {worst * 1000:.2f} mm from the IK target"


def test_unreachable_target_raises():
    ik = BipedIK(0.35, 0.35, [[0, 0.1, -0.09]], 0.06)
    with pytest.raises(ValueError, match="reachable range"):
        ik.solve(np.array([[[0.0, 0.1, -1.2]]]))
    q = ik.solve(np.array([[[0.0, 0.1, -1.2]]]), clamp=True)
    assert np.isfinite(q).all()


def test_wrong_shape_raises():
    ik = QuadrupedIK(0.213, 0.213, [[0.19, 0.05, 0]] * 4, [0.0955] * 4)
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 4, 3\)"):
        ik.solve(np.zeros((10, 3)))


def test_bad_lengths_raise():
    with pytest.raises(ValueError, match="thigh_length"):
        BipedIK(-0.35, 0.35, [[0, 0.1, -0.09]], 0.06)
