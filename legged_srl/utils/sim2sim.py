"""sim2sim: a deploy bundle, through the deploy runtime, in plain MuJoCo (float64).

The physics runs at 1 kHz with the joint PD inside it (position actuators: the PD is evaluated every
1 ms step, as on the robot), the policy at the bundle's control rate (100 Hz). The runtime sees only
sensor-like inputs: the IMU's orientation and gyro, a base-velocity estimate (the IMU velocimeter),
joint encoders. Domain randomization (the training table) is on or off.
"""
import math

import numpy as np
import torch

from .. import obs as obs_decl
from ..sim import default_qpos, load_model
from ..sim.domain_rand import DomainRandomizer
from ..sim.model import joint_qpos_adr
from ..sim.mujoco_sim import MujocoSim

PHYSICS_DT = 0.001


def check_bundle_matches(meta, model, cfg):
    """One-line reason if the bundle cannot drive this model, else None."""
    names = [model.actuator(i).name for i in range(model.nu)]
    if meta["robot"] != cfg.asset.scene.split("/")[0]:
        return f"bundle is for robot {meta['robot']!r}, the task's model is {cfg.asset.scene.split('/')[0]!r}"
    if sorted(meta["joint_names"]) != sorted(names):
        return f"bundle joints {meta['joint_names']} do not match the model's {names}"
    if meta["obs_dim"] != obs_decl.obs_dim(len(names)):
        return f"bundle observation size {meta['obs_dim']} != {obs_decl.obs_dim(len(names))} for {len(names)} joints"
    return None


def run_sim2sim(runtime, cfg, episodes, seconds=10.0, domain_rand=True, seed=0, nthread=None):
    """Roll out ``episodes`` robots in parallel; return per-episode metrics (dict of arrays)."""
    model = load_model(cfg)
    model.opt.timestep = PHYSICS_DT
    decimation = int(round(runtime.dt / PHYSICS_DT))
    n = episodes
    sim = MujocoSim(model, n, decimation, nthread=nthread)
    base = model.body(cfg.asset.base_body).id
    dr = DomainRandomizer(cfg.domain_rand, sim, base, runtime.dt, seed=seed)
    if not domain_rand:
        dr.cfg.enabled = False
    dr.sample(torch.arange(n))
    q0 = torch.as_tensor(default_qpos(model, cfg), dtype=torch.float32).repeat(n, 1)
    sim.reset(None, q0, torch.zeros(n, model.nv))
    qadr, dadr = joint_qpos_adr(model)
    names = [model.actuator(i).name for i in range(model.nu)]
    feet = [f"{s}_pos" for s in cfg.asset.foot_sites]
    com0 = sim.sensor("com_pos").numpy().astype(np.float64).copy()
    runtime.reset(None, com_x=com0[:, 0])
    gen = runtime.ff.gen
    offset = com0[:, [0, 2]] - gen.p_m
    steps = int(round(seconds / runtime.dt))
    alive = np.ones(n, dtype=bool)
    fell_at = np.full(n, steps)
    pos_err, foot_err, vx, vx_target, speed = [], [], [], [], []
    air_prev = np.zeros(n, dtype=bool)
    air_t, take_z, max_z = np.zeros(n), np.zeros(n), np.zeros(n)
    jumps, apex_sum, flight_sum = np.zeros(n), np.zeros(n), np.zeros(n)
    foot_h = np.array([0.022 if model.geom_type[[g for g in range(model.ngeom) if model.geom_bodyid[g] ==
                       model.site_bodyid[model.site(s).id] and model.geom_conaffinity[g]][0]] == 2 else 0.0
                       for s in cfg.asset.foot_sites])
    step = torch.zeros(n, dtype=torch.long)
    touchdown = np.zeros(n, dtype=bool)
    for k in range(steps):
        s = sim.sensordata.numpy().astype(np.float64)
        qpos = sim.qpos.numpy().astype(np.float64)
        qvel = sim.qvel.numpy().astype(np.float64)
        quat = s[:, sim._sensor_slices["imu_quat"]]
        gyro = s[:, sim._sensor_slices["imu_gyro"]]
        linvel = s[:, sim._sensor_slices["imu_linvel"]]
        target = runtime.step(quat, gyro, linvel, qpos[:, qadr], qvel[:, dadr], touchdown=touchdown)
        sim.set_ctrl(torch.as_tensor(target))
        sim.step()
        step += 1
        dr.step(step)
        s = sim.sensordata.numpy().astype(np.float64)
        qpos = sim.qpos.numpy().astype(np.float64)
        roll, pitch, _ = obs_decl.quat_to_rpy(qpos[:, 3:7])
        fell = alive & ((np.abs(pitch) > math.radians(cfg.termination.max_pitch_deg)) |
                        (np.abs(roll) > math.radians(cfg.termination.max_roll_deg)) | ~np.isfinite(qpos).all(-1))
        fell_at[fell] = k + 1
        alive &= ~fell
        com = s[:, sim._sensor_slices["com_pos"]]
        comv = s[:, sim._sensor_slices["com_vel"]]
        t = gen.targets()
        pos_err.append(np.where(alive, np.linalg.norm(com[:, [0, 2]] - t.com_pos - offset, axis=-1), np.nan))
        fw = np.stack([s[:, sim._sensor_slices[f]] for f in feet], 1)
        fb = obs_decl.quat_rotate_inverse(np.repeat(qpos[:, None, 3:7], len(feet), 1), fw - qpos[:, None, 0:3])
        fe = np.linalg.norm(fb - runtime.ff.foot_targets(t), axis=-1).mean(-1)
        foot_err.append(np.where(alive, fe, np.nan))
        vx.append(np.where(alive, comv[:, 0], np.nan))
        vx_target.append(np.where(alive, t.com_vel[:, 0], np.nan))
        speed.append(np.where(alive, np.linalg.norm(comv, axis=-1), np.nan))
        down = fw[..., 2] - foot_h < 0.02
        touchdown = down.all(-1) if down.shape[1] == 2 else down.sum(-1) >= 2   # as the env does
        air = ~down.any(-1) & alive
        took = air & ~air_prev
        take_z = np.where(took, com[:, 2], take_z)
        max_z = np.where(took, com[:, 2], np.maximum(max_z, com[:, 2]))
        air_t = np.where(air, air_t + runtime.dt, air_t)
        landed = ~air & air_prev & (air_t >= 0.05)
        jumps += landed
        apex_sum += np.where(landed, max_z - take_z, 0)
        flight_sum += np.where(landed, air_t, 0)
        air_t = np.where(~air, 0, air_t)
        air_prev = air
    pos_err, foot_err = np.array(pos_err), np.array(foot_err)
    vx, vx_target, speed = np.array(vx), np.array(vx_target), np.array(speed)
    mean_vx, mean_vt = np.nanmean(vx, 0), np.nanmean(vx_target, 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        vel_err = 100.0 * (mean_vx - mean_vt) / np.abs(mean_vt)
    j = np.maximum(jumps, 1)
    return {
        "success": (fell_at == steps).astype(float),
        "episode_s": fell_at * runtime.dt,
        "jumps": jumps,
        "jump_height": np.where(jumps > 0, apex_sum / j, np.nan),
        "flight_time": np.where(jumps > 0, flight_sum / j, np.nan),
        "peak_velocity": np.nanmax(speed, 0),
        "body_pos_err_mean": np.nanmean(pos_err, 0), "body_pos_err_max": np.nanmax(pos_err, 0),
        "foot_err_mean": np.nanmean(foot_err, 0), "foot_err_max": np.nanmax(foot_err, 0),
        "vel_track_err_pct": vel_err,
        "runtime_damping": runtime.damping.astype(float),
        "joint_names": names,
    }


METRIC_ROWS = [("success rate", "success", "{:.3f}"), ("jumps / episode", "jumps", "{:.2f}"),
               ("jump height (m)", "jump_height", "{:.3f}"), ("flight time (s)", "flight_time", "{:.3f}"),
               ("peak velocity (m/s)", "peak_velocity", "{:.3f}"),
               ("body-position error mean (m)", "body_pos_err_mean", "{:.3f}"),
               ("body-position error max (m)", "body_pos_err_max", "{:.3f}"),
               ("foot error mean (m)", "foot_err_mean", "{:.3f}"), ("foot error max (m)", "foot_err_max", "{:.3f}"),
               ("velocity tracking error (%)", "vel_track_err_pct", "{:+.1f}")]


def summarize(metrics):
    return {key: float(np.nanmean(metrics[key])) if np.isfinite(metrics[key]).any() else float("nan")
            for _, key, _ in METRIC_ROWS}


def table(summary, title):
    lines = [f"| {title} | value |", "|---|---|"]
    for label, key, fmt in METRIC_ROWS:
        v = summary[key]
        lines.append(f"| {label} | {fmt.format(v) if math.isfinite(v) else 'n/a'} |")
    return "\n".join(lines)
