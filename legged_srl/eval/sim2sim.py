"""sim2sim: a deploy bundle, through the deploy runtime, in plain MuJoCo (float64).

The physics runs at 1 kHz with the joint PD inside it (position actuators with the bundle's kp, kd
and torque limits: the PD is evaluated every 1 ms step, as on the robot), the policy at the
bundle's control rate (100 Hz). The runtime sees only
sensor-like inputs: the IMU's orientation and gyro, a base-velocity estimate (the IMU velocimeter),
joint encoders. Domain randomization (the training table) is on or off.
"""
import copy
import os
from dataclasses import dataclass

import numpy as np
import torch

from ..contact import feet_down, touched_down
from ..math import quat_rotate_inverse
from ..sim import default_qpos, load_model
from ..sim.base import all_worlds
from ..sim.domain_rand import DomainRandomizer
from ..sim.model import foot_contact_heights, joint_qpos_adr, load_user_model, set_pd_gains
from ..sim.mujoco_sim import MujocoSim
from ..slip.terrain import ground_height, landing_height, on_box
from .metrics import EpisodeRecorder

PHYSICS_DT = 0.001


@dataclass
class Conditions:
    """Conditions outside training (scripts/sim2sim.py's flags), on top of the task's DR; None: the
    DR's own row. joint_*: a number (N m s/rad, N m, kg m^2 on every actuated joint) or "xS" (S times
    the model's own value); latency in ms, a multiple of the bundle's control step."""
    joint_damping: object = None
    joint_frictionloss: object = None
    joint_armature: object = None
    latency_ms: float = None
    push_vel: float = None
    push_interval_s: float = None
    ground_friction: float = None
    mass_scale: float = None
    joint_noise: float = 0.0   # rad, half-width of uniform noise on each joint encoder reading

    def apply(self, dr_cfg, model, base, dofs, control_dt):
        """Set ``dr_cfg`` (a copy of the task's) and ``model`` to these conditions."""
        for k in ("damping", "frictionloss", "armature"):
            v = getattr(self, f"joint_{k}")
            if isinstance(v, str):   # "xS": the model's own values scaled, the DR row off
                getattr(model, f"dof_{k}")[dofs] *= float(v[1:])
                setattr(dr_cfg, f"joint_{k}", None)
            elif v is not None:
                setattr(dr_cfg, f"joint_{k}", (float(v), float(v)))
        if self.latency_ms is not None:
            steps = self.latency_ms / 1e3 / control_dt
            if abs(steps - round(steps)) > 1e-6:
                raise ValueError(f"--latency_ms {self.latency_ms:g} must be a multiple of the bundle's control step "
                                 f"({control_dt * 1e3:g} ms)")
            dr_cfg.action_latency_steps = (int(round(steps)), int(round(steps)))
        if self.push_vel is not None:
            dr_cfg.push_vel_xy = self.push_vel
        if self.push_interval_s is not None:
            dr_cfg.push_interval_s = self.push_interval_s
        if self.ground_friction is not None:
            dr_cfg.friction = (self.ground_friction, self.ground_friction)
        if self.mass_scale is not None:
            delta = (self.mass_scale - 1.0) * float(model.body_mass[base])
            dr_cfg.base_mass_delta_kg = (delta, delta)

    def title(self):
        labels = {"joint_damping": ("joint damping", "N m s/rad"), "joint_frictionloss": ("joint friction loss", "N m"),
                  "joint_armature": ("armature", "kg m^2"), "latency_ms": ("action latency", "ms"),
                  "push_vel": ("pushes up to", "m/s"), "push_interval_s": ("a push every", "s"),
                  "ground_friction": ("ground friction", ""), "mass_scale": ("trunk mass x", ""),
                  "joint_noise": ("encoder noise", "rad")}
        return ", ".join(f"{labels[k][0]} {v:g} {labels[k][1]}".strip() if not isinstance(v, str) else
                         f"{labels[k][0]} {v} the model's" for k, v in vars(self).items() if v not in (None, 0.0))


# sim2sim --robustness: a real actuator's damping and dry friction (MuJoCo Menagerie's Go2: damping 2,
# friction loss 0.2) and a real control loop's latency, one at a time on top of the DR
ROBUSTNESS_CONDITIONS = [("as trained", Conditions()),
                         ("joint damping 2.0 N m s/rad", Conditions(joint_damping=2.0)),
                         ("joint friction loss 0.3 N m", Conditions(joint_frictionloss=0.3)),
                         ("action latency 10 ms", Conditions(latency_ms=10.0)),
                         ("action latency 20 ms", Conditions(latency_ms=20.0))]


def open_runtime(bundle, cfg, num_robots, seed=0):
    """The deploy runtime for a bundle on this task's model: the bundle present, robot and joints
    checked (BundleError)."""
    from deploy.runtime import BundleError, SrlRuntime

    if not os.path.isfile(os.path.join(bundle, "policy.onnx")):
        raise BundleError(f"no bundle at {bundle} (policy.onnx missing); export one with scripts/play.py --bundle")
    model = load_model(cfg)
    names = [model.actuator(i).name for i in range(model.nu)]
    return SrlRuntime(bundle, joint_names=names, robot=cfg.asset.scene.split("/")[0], num_robots=num_robots, seed=seed)


def imu_lever_arm(model, base):
    """(3,) the IMU site's position in the base frame (its frame is the base's: imu_quat reads the
    base's orientation); ValueError where the site sits on another body."""
    site = model.site("imu")
    if model.site_bodyid[site.id] != base:
        raise ValueError(f"the imu site is on body {model.body(model.site_bodyid[site.id]).name!r}, not the base")
    return np.asarray(site.pos, dtype=np.float64).copy()


def base_velocity(imu_linvel, gyro, lever):
    """(N, 3) the base origin's velocity in the base frame, as the policy observed it in training: the
    IMU velocimeter's reading less omega x r (lever: ``imu_lever_arm``)."""
    return imu_linvel - np.cross(gyro, lever)


def run_sim2sim(runtime, cfg, episodes, seconds=10.0, domain_rand=True, seed=0, nthread=None, physics_dt=PHYSICS_DT,
                conditions=None, model_path=None):
    """Roll out ``episodes`` robots in parallel; return (per-episode metrics, recorder with a trace).
    conditions: ``Conditions`` outside training, on top of the DR (which they need on); model_path:
    another MJCF of the robot (``load_user_model``) instead of the task's."""
    conditions = conditions or Conditions()
    model = load_user_model(model_path, cfg) if model_path else load_model(cfg)
    model.opt.timestep = physics_dt
    set_pd_gains(model, runtime.meta)  # the robot runs the bundle's own PD
    decimation = int(round(runtime.dt / physics_dt))
    if decimation < 1 or abs(decimation * physics_dt - runtime.dt) > 1e-9:
        raise ValueError(f"--physics_dt {physics_dt:g} must divide the bundle's control step {runtime.dt:g} s")
    n = episodes
    dr_cfg = copy.copy(cfg.domain_rand)
    dr_cfg.enabled = bool(domain_rand)
    q0 = torch.as_tensor(default_qpos(model, cfg), dtype=torch.float32).repeat(n, 1)
    qadr, dadr = joint_qpos_adr(model)
    base = model.body(cfg.asset.base_body).id
    conditions.apply(dr_cfg, model, base, dadr, runtime.dt)
    sim = MujocoSim(model, n, decimation, nthread=nthread)
    noise_rng = np.random.default_rng(seed)
    dr = DomainRandomizer(dr_cfg, sim, base, runtime.dt, seed=seed, rest_target=q0[0, qadr])
    everyone = all_worlds(n)
    dr.sample(everyone)
    sim.reset(everyone, q0, torch.zeros(n, model.nv))
    feet = [f"{s}_pos" for s in cfg.asset.foot_sites]
    foot_h = foot_contact_heights(model, cfg.asset.foot_sites)
    sens = lambda name: sim.sensor(name).numpy().astype(np.float64)  # noqa: E731
    com0 = sens("com_pos")
    lever = imu_lever_arm(model, base)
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
        q_read = qpos[:, qadr]
        if conditions.joint_noise:
            q_read = q_read + conditions.joint_noise * noise_rng.uniform(-1.0, 1.0, q_read.shape)
        gyro = sens("imu_gyro")
        lin_vel = base_velocity(sens("imu_linvel"), gyro, lever)
        target = runtime.step(sens("imu_quat"), gyro, lin_vel, q_read, qvel[:, dadr],
                              touchdown=touchdown, landing_height=land)
        # the PD's torque demand at this update (its first 1 kHz step), against the torque limits
        frac = np.abs(runtime.torques(target, qpos[:, qadr], qvel[:, dadr], clamp=False)) / tau_max
        sim.set_ctrl(dr.delayed(torch.as_tensor(target, dtype=torch.float32)))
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
                   runtime.ff.foot_targets(t), down, gen.command, t.state, on_box=on_box(down, fw[..., 0], terrain, foot_h))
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
