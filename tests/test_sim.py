"""Simulation layer: backend parity, masked resets, domain randomization, overflow reporting."""
import warnings

import numpy as np
import pytest
import torch

from legged_srl.sim import default_qpos, load_model
from legged_srl.sim.base import all_worlds
from legged_srl.sim.domain_rand import DomainRandomizer, restitution_to_dampratio
from legged_srl.sim.model import ancestors, joint_qpos_adr
from legged_srl.sim.mujoco_sim import MujocoSim
from legged_srl.sim.warp_sim import WarpSim

def dec(model):
    return round(0.01 / model.opt.timestep)   # physics steps per 100 Hz control step, as the tasks


def start(cfg, sim):
    m = sim.model
    q0 = torch.tensor(default_qpos(m, cfg), dtype=torch.float32).repeat(sim.num_envs, 1)
    sim.reset(all_worlds(sim.num_envs), q0, torch.zeros(sim.num_envs, m.nv))
    qadr, _ = joint_qpos_adr(m)
    return q0, qadr


def wiggle(q0, qadr, k, n, nu):
    phase = torch.arange(n)[:, None] + 0.3 * torch.arange(nu)[None]
    return q0[:, qadr] + 0.15 * torch.sin(0.05 * k + phase)


def test_backend_parity(robot_cfg):
    """WarpSim on Warp's CPU device and MujocoSim agree after 1 s of the same controls."""
    m = load_model(robot_cfg)
    n = 3
    sims = [MujocoSim(m, n, dec(m)), WarpSim(m, n, dec(m), device="cpu")]
    for s in sims:
        q0, qadr = start(robot_cfg, s)
    for k in range(100):
        ctrl = wiggle(q0, qadr, k, n, m.nu)
        for s in sims:
            s.set_ctrl(ctrl)
            s.step()
    a, b = sims
    assert (a.qpos[:, :3] - b.qpos[:, :3]).abs().max() < 0.01
    assert (a.qpos[:, qadr] - b.qpos[:, qadr]).abs().max() < 0.02
    assert (a.qpos[:, :3] - q0[:, :3]).abs().max() > 0.005, "nothing moved: the test would prove nothing"
    assert b.check_overflow() is None


@pytest.mark.parametrize("backend", ["mujoco", "warp"])
def test_subset_reset_leaves_others(robot_cfg, backend):
    m = load_model(robot_cfg)
    sim = MujocoSim(m, 4, dec(m)) if backend == "mujoco" else WarpSim(m, 4, dec(m), device="cpu")
    q0, qadr = start(robot_cfg, sim)
    for k in range(20):
        sim.set_ctrl(wiggle(q0, qadr, k, 4, m.nu))
        sim.step()
    before = sim.qpos.clone(), sim.qvel.clone(), sim.sensordata.clone()
    ids = torch.tensor([1, 3])
    sim.reset(torch.tensor([False, True, False, True]), q0, torch.zeros(4, m.nv))
    keep = torch.tensor([0, 2])
    assert torch.equal(sim.qpos[keep], before[0][keep])
    assert torch.equal(sim.qvel[keep], before[1][keep])
    assert torch.equal(sim.sensordata[keep], before[2][keep])
    torch.testing.assert_close(sim.qpos[ids], q0[ids])
    # the sensors of the reset worlds describe their new state
    com = sim.sensor("com_pos")[ids]
    assert (com[:, 2] - robot_cfg.init_state.base_height).abs().max() < 0.1
    if backend == "warp":   # its reset runs the sensors' stages only: what a whole forward gives them
        import mujoco_warp as mjw

        reset_sensors = sim.sensordata[ids].clone()
        mjw.forward(sim.m, sim.d)
        torch.testing.assert_close(reset_sensors, sim.sensordata[ids], atol=1e-6, rtol=0)


# ranges covering real Go2 actuators (the rows' defaults keep the model's own)
ACTUATOR_ROWS = {"joint_damping": (0.0, 2.5), "joint_frictionloss": (0.0, 0.3), "joint_armature": (0.005, 0.02),
                 "action_latency_steps": (0, 2)}


def with_actuator_rows(cfg):
    for k, v in ACTUATOR_ROWS.items():
        setattr(cfg.domain_rand, k, v)
    return cfg


def make_dr(cfg, sim, seed=0):
    base = sim.model.body(cfg.asset.base_body).id
    return DomainRandomizer(cfg.domain_rand, sim, base, cfg.control.control_dt, seed=seed)


def test_dr_samples_in_table_ranges(robot_cfg):
    m = load_model(robot_cfg)
    sim = MujocoSim(m, 64, dec(m))
    dr = make_dr(robot_cfg, sim)
    dr.sample(all_worlds(64))
    c = robot_cfg.domain_rand
    for name, rng in [("mass_delta", c.base_mass_delta_kg), ("com_offset", c.com_offset_m), ("friction", c.friction),
                      ("restitution", c.restitution), ("motor_strength", c.motor_strength),
                      ("motor_offset", c.motor_offset_rad), ("kp_scale", c.kp_scale), ("kd_scale", c.kd_scale)]:
        v = getattr(dr, name)
        assert v.min() >= rng[0] and v.max() <= rng[1], name
        assert v.std() > 0.1 * (rng[1] - rng[0]) / np.sqrt(12), f"{name} does not vary across worlds"
    base = m.body(robot_cfg.asset.base_body).id
    masses = np.array([mm.body_mass[base] for mm in sim.models])
    np.testing.assert_allclose(masses, m.body_mass[base] + dr.mass_delta.numpy(), rtol=1e-6)
    kp = np.array([mm.actuator_gainprm[:, 0] for mm in sim.models])
    np.testing.assert_allclose(kp, m.actuator_gainprm[:, 0] * (dr.kp_scale * dr.motor_strength).numpy(), rtol=1e-5)
    assert [mm.geom_friction[0, 0] for mm in sim.models] == pytest.approx(dr.friction.tolist())


def test_dr_same_on_both_backends(robot_cfg):
    """The same draw lands in the same model fields on both backends."""
    import warp as wp

    m = load_model(robot_cfg)
    with_actuator_rows(robot_cfg)
    a, b = MujocoSim(m, 8, dec(m)), WarpSim(m, 8, dec(m), device="cpu")
    for s in (a, b):
        make_dr(robot_cfg, s, seed=5).sample(all_worlds(8))
    for name in ("body_mass", "body_subtreemass", "body_ipos", "geom_friction", "geom_solref", "actuator_gainprm",
                 "actuator_biasprm", "actuator_forcerange", "dof_damping", "dof_frictionloss", "dof_armature"):
        cpu = np.stack([getattr(mm, name) for mm in a.models])
        gpu = wp.to_torch(getattr(b.m, name)).numpy().reshape(cpu.shape)
        np.testing.assert_allclose(gpu, cpu, rtol=1e-5, atol=1e-6, err_msg=name)
        assert np.abs(cpu - cpu[:1]).max() > 0, f"{name} is the same in every world"


def stand(cfg, sim, seconds):
    q0, qadr = start(cfg, sim)
    for _ in range(int(seconds / 0.01)):
        sim.set_ctrl(q0[:, qadr])
        sim.step()
    return q0


def test_heavier_base_sinks_more(robot_cfg):
    m = load_model(robot_cfg)
    sim = MujocoSim(m, 2, dec(m))
    dr = make_dr(robot_cfg, sim)
    dr.mass_delta[:] = torch.tensor([-3.0, 3.0])
    dr._write(all_worlds(2))
    stand(robot_cfg, sim, 1.0)
    assert sim.qpos[1, 2] < sim.qpos[0, 2] - 0.002


def test_com_offset_moves_the_robot_on_both_backends(robot_cfg):
    """A forward CoM offset of the base changes how the standing robot settles, the same on both
    backends (native MuJoCo would ignore body_ipos of a base compiled with its CoM at its origin)."""
    m = load_model(robot_cfg)
    out = []
    for sim in (MujocoSim(m, 2, dec(m)), WarpSim(m, 2, dec(m), device="cpu")):
        dr = make_dr(robot_cfg, sim)
        dr.com_offset[:] = torch.tensor([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0]])
        dr._write(all_worlds(2))
        stand(robot_cfg, sim, 0.5)
        out.append(sim.qpos[:, :7].clone())
    native, warp = out
    assert (native[1] - native[0]).abs().max() > 1e-3, "the CoM offset did nothing"
    assert (native - warp).abs().max() < 0.01


def test_higher_friction_slides_less(robot_cfg):
    """A sideways shove on the standing robot: its feet slide further on low friction."""
    m = load_model(robot_cfg)
    sim = MujocoSim(m, 2, dec(m))
    dr = make_dr(robot_cfg, sim)
    dr.friction[:] = torch.tensor([0.15, 1.5])   # beyond the table on the low side to make sliding obvious
    dr._write(all_worlds(2))
    q0 = stand(robot_cfg, sim, 0.3)
    feet = lambda: torch.stack([sim.sensor(f"{s}_pos") for s in robot_cfg.asset.foot_sites], 1)  # noqa: E731
    f0 = feet().clone()
    qvel = sim.qvel.clone()
    qvel[:, 1] = 1.0
    sim.set_qvel(all_worlds(2), qvel)
    for _ in range(20):
        sim.set_ctrl(q0[:, joint_qpos_adr(m)[0]])
        sim.step()
    slip = (feet() - f0)[..., 1].abs().mean(-1)
    assert slip[0] > 2 * slip[1] and slip[0] > 0.02, slip


def test_restitution_map():
    e = torch.tensor([0.2, 0.5, 1.0])
    z = restitution_to_dampratio(e, 0.05)
    assert z[0] > z[1] > z[2] and z[2] == pytest.approx(0.05)  # the floor
    assert torch.exp(-z[1] * np.pi / torch.sqrt(1 - z[1] ** 2)).item() == pytest.approx(0.5, rel=1e-4)


def test_pushes_and_gravity_impulses(robot_cfg):
    m = load_model(robot_cfg)
    sim = MujocoSim(m, 2, dec(m))
    dr = make_dr(robot_cfg, sim)
    dr.sample(all_worlds(2))
    start(robot_cfg, sim)
    v0 = sim.qvel.clone()
    dr.step(torch.tensor([400, 1]))             # 4 s: env 0 is pushed
    dv = (sim.qvel - v0)[:, :2].norm(dim=-1)
    assert 0 < dv[0] <= 0.5 + 1e-6 and dv[1] == 0
    dr.step(torch.tensor([700, 1]))             # 7 s: env 0's gravity impulse starts
    g = sim.models[0].opt.gravity - m.opt.gravity
    assert np.abs(g).max() > 0 and np.abs(g).max() <= 0.5
    dr.step(torch.tensor([800, 1]))             # 1 s later it ends
    np.testing.assert_allclose(sim.models[0].opt.gravity, m.opt.gravity)


def test_overflow_warns_with_sizes(robot_cfg):
    m = load_model(robot_cfg)
    sim = WarpSim(m, 2, dec(m), device="cpu", nconmax=1, njmax=8)
    q0, qadr = start(robot_cfg, sim)
    sim.set_ctrl(q0[:, qadr])
    sim.step()
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        msg = sim.check_overflow()
    assert msg is not None and "naconmax" in msg and "raise nconmax" in msg
    assert any("overflow" in str(x.message) for x in w)


@pytest.mark.parametrize("backend", ["mujoco", "warp"])
def test_com_sensors_are_the_mass_weighted_bodies_after_each_dr_draw(robot_cfg, backend):
    """After a DR draw (base mass, CoM offset) the subtree CoM sensors equal the mass-weighted
    positions and velocities of the robot's bodies in each world; both engines divide by
    body_subtreemass, which the mass row must move with body_mass (a true 1 m/s read 1.2 m/s)."""
    import mujoco
    import warp as wp

    m = load_model(robot_cfg)
    n = 6
    sim = MujocoSim(m, n, dec(m)) if backend == "mujoco" else WarpSim(m, n, dec(m), device="cpu")
    dr = make_dr(robot_cfg, sim, seed=3)
    base = m.body(robot_cfg.asset.base_body).id
    subtree = [b for b in range(m.nbody) if b == base or base in ancestors(m, b)]
    gen = torch.Generator().manual_seed(0)
    for _ in range(2):   # two draws: the second moves from the first's values, not the nominal model's
        dr.sample(all_worlds(n))
        assert dr.mass_delta.abs().max() > 1.0
        q = torch.tensor(default_qpos(m, robot_cfg), dtype=torch.float32).repeat(n, 1)
        v = (torch.rand(n, m.nv, generator=gen) * 2 - 1).float()
        sim.reset(all_worlds(n), q, v)
        field = (lambda name: np.stack([getattr(mm, name) for mm in sim.models])) if backend == "mujoco" else \
            (lambda name: wp.to_torch(getattr(sim.m, name)).numpy().reshape((n,) + getattr(m, name).shape))
        masses, ipos = field("body_mass"), field("body_ipos")
        ref = load_model(robot_cfg)   # a fresh model: its own, unrandomized body_subtreemass
        d = mujoco.MjData(ref)
        vel6 = np.zeros(6)
        for i in range(n):
            ref.body_mass[:], ref.body_ipos[:] = masses[i], ipos[i]
            d.qpos[:], d.qvel[:] = sim.qpos[i].double().numpy(), sim.qvel[i].double().numpy()
            mujoco.mj_forward(ref, d)
            w = masses[i][subtree]
            com = (w[:, None] * d.xipos[subtree]).sum(0) / w.sum()
            lin = []
            for b in subtree:
                mujoco.mj_objectVelocity(ref, d, mujoco.mjtObj.mjOBJ_BODY, b, vel6, 0)
                lin.append(vel6[3:].copy())
            com_vel = (w[:, None] * np.array(lin)).sum(0) / w.sum()
            np.testing.assert_allclose(sim.sensor("com_pos")[i].double().numpy(), com, atol=1e-6, rtol=0)
            np.testing.assert_allclose(sim.sensor("com_vel")[i].double().numpy(), com_vel, atol=1e-5, rtol=0)




@pytest.mark.parametrize("backend", ["mujoco", "warp"])
def test_actuator_rows_sample_in_range_vary_per_world_and_reach_the_model(robot_cfg, backend):
    """Joint damping, friction loss and armature (ours, beyond the paper's table): drawn per world
    within their ranges for every actuated joint, written into that world's dofs; the free joint's
    dofs keep the model's values; a row set to None keeps the model's own."""
    import warp as wp

    m = load_model(robot_cfg)
    n = 32
    sim = MujocoSim(m, n, dec(m)) if backend == "mujoco" else WarpSim(m, n, dec(m), device="cpu")
    dr = make_dr(with_actuator_rows(robot_cfg), sim)
    dr.sample(all_worlds(n))
    _, dadr = joint_qpos_adr(m)
    c = robot_cfg.domain_rand
    for k in ("damping", "frictionloss", "armature"):
        lo, hi = getattr(c, f"joint_{k}")
        v = dr.joint[k]
        assert v.shape == (n, m.nu) and v.min() >= lo and v.max() <= hi, k
        assert v.std() > 0.1 * (hi - lo) / np.sqrt(12), f"{k} does not vary across worlds"
        field = np.stack([getattr(mm, f"dof_{k}") for mm in sim.models]) if backend == "mujoco" else \
            wp.to_torch(getattr(sim.m, f"dof_{k}")).numpy()
        np.testing.assert_allclose(field[:, dadr], v.numpy(), rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(field[:, :6], np.broadcast_to(getattr(m, f"dof_{k}")[:6], (n, 6)), atol=1e-9)
    robot_cfg.domain_rand.joint_damping = None
    dr = make_dr(robot_cfg, sim)
    dr.sample(all_worlds(n))
    np.testing.assert_allclose(dr.joint["damping"].numpy(), np.broadcast_to(m.dof_damping[dadr], (n, m.nu)), rtol=1e-6)


def test_more_joint_damping_slows_the_joint_response(robot_cfg):
    """A step in one knee's target: the world whose joints have twice the PD's kd as damping moves
    that knee less in the first 50 ms than the one with none."""
    m = load_model(robot_cfg)
    sim = MujocoSim(m, 2, dec(m))
    dr = make_dr(robot_cfg, sim)
    knee = robot_cfg.asset.joint_names.index(robot_cfg.ik.joints[0][1])
    dr.joint["damping"][:] = torch.tensor([[0.0], [2 * float(-m.actuator_biasprm[knee, 2])]])
    dr._write(all_worlds(2))
    q0 = stand(robot_cfg, sim, 0.3)
    qadr, _ = joint_qpos_adr(m)
    before = sim.qpos[:, qadr[knee]].clone()
    ctrl = q0[:, qadr].clone()
    ctrl[:, knee] += 0.3 * np.sign(float(ctrl[0, knee]) or 1.0)
    for _ in range(5):
        sim.set_ctrl(ctrl)
        sim.step()
    moved = (sim.qpos[:, qadr[knee]] - before).abs()
    assert moved[0] > 0.01 and moved[1] < 0.9 * moved[0], moved


def test_action_latency_applies_each_target_the_drawn_steps_late(robot_cfg):
    """action_latency_steps: each world applies the target of d control steps ago (d drawn per world
    from the row's range), its rest pose before it has any; a reset starts the history again."""
    m = load_model(robot_cfg)
    sim = MujocoSim(m, 16, dec(m))
    dr = make_dr(with_actuator_rows(robot_cfg), sim)
    rest = torch.zeros(m.nu)
    dr.sample(all_worlds(16))
    assert set(dr.delay.tolist()) == {0, 1, 2}
    sent = [torch.full((16, m.nu), float(k + 1)) for k in range(5)]
    applied = [dr.delayed(t) for t in sent]
    for k in range(5):
        for i, d in enumerate(dr.delay.tolist()):
            want = sent[k - d][i] if k >= d else rest
            assert torch.equal(applied[k][i], want), (k, i, d)
    again = torch.zeros(16, dtype=torch.bool)
    again[0] = True
    dr.delay[0] = 2
    dr.sample(again)
    dr.delay[0] = 2   # (the draw may change it; the history is what a reset restarts)
    assert torch.equal(dr.delayed(sent[0])[0], rest)
