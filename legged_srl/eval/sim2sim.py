"""sim2sim: a deploy bundle, through the deploy runtime, in plain MuJoCo (float64).

The physics runs at 1 kHz with the joint PD inside it (position actuators with the bundle's kp, kd
and torque limits: the PD is evaluated every 1 ms step, as on the robot), the policy at the
bundle's control rate (100 Hz). The runtime sees only
sensor-like inputs: the IMU's orientation and gyro, a base-velocity estimate (the IMU velocimeter),
joint encoders. Domain randomization (the training table) is on or off.
"""
import os

import numpy as np
import torch

from ..contact import feet_down, touched_down
from ..math import quat_rotate_inverse
from ..sim import default_qpos, load_model
from ..sim.base import all_worlds
from ..sim.domain_rand import DomainRandomizer
from ..sim.model import foot_contact_heights, joint_qpos_adr, set_pd_gains
from ..sim.mujoco_sim import MujocoSim
from ..slip.terrain import ground_height, landing_height, on_box
from .metrics import EpisodeRecorder

PHYSICS_DT = 0.001


def open_runtime(bundle, cfg, num_robots, seed=0):
    """The deploy runtime for a bundle on this task's model: the bundle present, robot and joints
    checked (BundleError)."""
    from deploy.runtime import BundleError, SrlRuntime

    if not os.path.isfile(os.path.join(bundle, "policy.onnx")):
        raise BundleError(f"no bundle at {bundle} (policy.onnx missing); export one with scripts/play.py --bundle")
    model = load_model(cfg)
    names = [model.actuator(i).name for i in range(model.nu)]
    return SrlRuntime(bundle, joint_names=names, robot=cfg.asset.scene.split("/")[0], num_robots=num_robots, seed=seed)


def run_sim2sim(runtime, cfg, episodes, seconds=10.0, domain_rand=True, seed=0, nthread=None, physics_dt=PHYSICS_DT):
    """Roll out ``episodes`` robots in parallel; return (per-episode metrics, recorder with a trace)."""
    model = load_model(cfg)
    model.opt.timestep = physics_dt
    set_pd_gains(model, runtime.meta)  # the robot runs the bundle's own PD
    decimation = int(round(runtime.dt / physics_dt))
    if decimation < 1 or abs(decimation * physics_dt - runtime.dt) > 1e-9:
        raise ValueError(f"--physics_dt {physics_dt:g} must divide the bundle's control step {runtime.dt:g} s")
    n = episodes
    sim = MujocoSim(model, n, decimation, nthread=nthread)
    dr = DomainRandomizer(cfg.domain_rand, sim, model.body(cfg.asset.base_body).id, runtime.dt, seed=seed)
    if not domain_rand:
        dr.cfg.enabled = False
    everyone = all_worlds(n)
    dr.sample(everyone)
    q0 = torch.as_tensor(default_qpos(model, cfg), dtype=torch.float32).repeat(n, 1)
    sim.reset(everyone, q0, torch.zeros(n, model.nv))
    qadr, dadr = joint_qpos_adr(model)
    feet = [f"{s}_pos" for s in cfg.asset.foot_sites]
    foot_h = foot_contact_heights(model, cfg.asset.foot_sites)
    sens = lambda name: sim.sensor(name).numpy().astype(np.float64)  # noqa: E731
    com0 = sens("com_pos")
    runtime.reset(None, com_x=com0[:, 0])
    gen = runtime.ff.gen   # the SLIP FSM, or the cosine oscillator of a w/o-FSM bundle
    t = gen.targets()      # the reference, as of the last update (each step's, from the loop below)
    rec = EpisodeRecorder(n, runtime.dt, com0[:, [0, 2]] - t.com_pos, cfg.termination.max_pitch_deg,
                          cfg.termination.max_roll_deg)
    step = torch.zeros(n, dtype=torch.long)
    touchdown = np.zeros(n, dtype=bool)
    terrain = cfg.terrain
    slip_offset_x = com0[:, 0] - t.com_pos[:, 0]
    tau_max = runtime.tau_max[runtime.to_robot]
    alive_steps, frac_sum, at_limit = np.zeros(n), np.zeros((n, model.nu)), np.zeros((n, model.nu))
    for _ in range(int(round(seconds / runtime.dt))):
        qpos, qvel = sim.qpos.numpy().astype(np.float64), sim.qvel.numpy().astype(np.float64)
        # box jump: the height where this jump lands, from the known scene (on a robot: perception)
        land = landing_height(gen, terrain, slip_offset_x) if terrain.box_front_x is not None else None
        target = runtime.step(sens("imu_quat"), sens("imu_gyro"), sens("imu_linvel"), qpos[:, qadr], qvel[:, dadr],
                              touchdown=touchdown, landing_height=land)
        # the PD's torque demand at this update (its first 1 kHz step), against the torque limits
        frac = np.abs(runtime.torques(target, qpos[:, qadr], qvel[:, dadr], clamp=False)) / tau_max
        sim.set_ctrl(torch.as_tensor(target))
        sim.step()
        step += 1
        dr.step(step)
        qpos = sim.qpos.numpy().astype(np.float64)
        fw = np.stack([sens(f) for f in feet], 1)
        down = feet_down(fw[..., 2], foot_h, ground_height(fw[..., 0], terrain))
        touchdown = touched_down(down)
        fb = quat_rotate_inverse(np.repeat(qpos[:, None, 3:7], len(feet), 1), fw - qpos[:, None, 0:3])
        t = gen.targets()
        rec.update(qpos[:, 3:7], sens("com_pos"), sens("com_vel"), t.com_pos, t.com_vel, fb,
                   runtime.ff.foot_targets(t), down, gen.command, on_box=on_box(down, fw[..., 0], terrain))
        alive = rec.alive[:, None]
        alive_steps += rec.alive
        frac_sum += np.where(alive, frac, 0.0)
        at_limit += alive & (frac >= 1.0)
    out = rec.results()
    steps = np.maximum(alive_steps, 1)[:, None]
    # per episode, the joint that works hardest: its mean |torque| / limit, its share of steps at the limit
    out["torque_mean_frac"] = (frac_sum / steps).max(-1)
    out["torque_at_limit"] = (at_limit / steps).max(-1)
    total = max(float(alive_steps.sum()), 1.0)   # the actuators are asset.joint_names, in order (load_model)
    out["torque_per_joint"] = {nm: {"mean_frac": float(frac_sum[:, i].sum() / total),
                                    "at_limit": float(at_limit[:, i].sum() / total)}
                               for i, nm in enumerate(cfg.asset.joint_names)}
    out["runtime_damping"] = runtime.damping.astype(float)
    return out, rec
