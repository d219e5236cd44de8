"""Domain randomization: every row of the paper's Table domain_rand_params, on both backends.

Per-env parameters are sampled at reset and written into per-world model fields (allocated up
front by the backends), so nothing is rebuilt:

  base mass        body_mass[base] + U[base_mass_delta_kg], and body_subtreemass of the base and its
                   ancestors with it (both engines divide the subtree CoM sensors by it)
  CoM offset       body_ipos[base] + U[com_offset_m]^3. The paper's +-0.15 m is scaled per robot
                   in its config (a 0.15 m shift would put the Go2's CoM past its feet).
  ground friction  geom_friction[:, 0] = U[friction] on every geom (MuJoCo takes the max of a pair)
  restitution      e = U[restitution] -> contact damping ratio zeta = -ln e / sqrt(pi^2 + ln^2 e)
                   (the damped-spring restitution law), in geom_solref[:, 1]; zeta is floored at
                   ``min_dampratio`` (0.2, i.e. e <= 0.53 in effect): a near-undamped contact at a
                   5 ms step chatters and makes the physics chaotic (seen: backends diverge)
  motor strength   s in U[motor_strength]: PD gains and torque limits x s
  motor offset     o in U[motor_offset_rad]: the PD set point shifts by o (biasprm[0] = kp o)
  joint Kp / Kd    gainprm[0], biasprm[1] x U[kp_scale]; biasprm[2] x U[kd_scale]
  pushes           every ``push_interval_s``: base velocity += a random-direction xy velocity of
                   magnitude U[0, push_vel_xy] and angular velocity of magnitude U[0, push_ang_vel]
  gravity          every ``gravity_interval_s``, for ``gravity_duration_s``: gravity = g0 + d with
                   d ~ U[-gravity_delta, gravity_delta]^3 m/s^2 ("[-0.5, 0.5] x default m/s^2")

Ours, beyond the paper's table (each row None: the model's own value, no latency):
  joint damping, friction loss, armature   dof_damping / dof_frictionloss / dof_armature of each
                   actuated joint = U[joint_damping] / U[joint_frictionloss] / U[joint_armature]
  action latency   d in {action_latency_steps}: the target is applied d control steps late
                   (``delayed``; a world's first targets after a reset are its rest pose)
"""
import math

import torch

from .base import GRAVITY_FIELD
from .model import ancestors, joint_qpos_adr


def restitution_to_dampratio(e, min_dampratio):
    """zeta = -ln e / sqrt(pi^2 + ln^2 e), 1 (critically damped, MuJoCo's default) at e = 0."""
    le = torch.log(e.clamp(1e-6, 1.0))
    zeta = torch.where(e > 0, -le / torch.sqrt(math.pi ** 2 + le * le), torch.ones_like(le))
    return zeta.clamp_min(min_dampratio)


class DomainRandomizer:
    def __init__(self, cfg, sim, base_body, control_dt, seed=0, rest_target=None):
        """rest_target: (nu,) the joint targets a world holds before its first (delayed) one."""
        self.cfg = cfg
        self.sim = sim
        self.n = sim.num_envs
        self.dev = sim.device
        self.nu = sim.model.nu
        self.base = int(base_body)
        # the subtrees its mass is part of; a device index: a list index copies from the host every write
        self._mass_chain = torch.tensor([self.base] + ancestors(sim.model, self.base), device=self.dev)
        # masked draws (and the env's masked resets) every step on a GPU instead of looking on the host first
        self.sync_free = self.dev.type != "cpu"
        self.dt = float(control_dt)
        self.gen = torch.Generator(device=self.dev).manual_seed(int(seed))
        self.nom = {name: sim.nominal(name) for name in
                    ("body_mass", "body_subtreemass", "body_ipos", "geom_friction", "geom_solref", "actuator_gainprm",
                     "actuator_biasprm", "actuator_forcerange", "dof_damping", "dof_frictionloss", "dof_armature",
                     GRAVITY_FIELD)}
        z = lambda *s: torch.zeros(*s, device=self.dev)  # noqa: E731
        o = lambda *s: torch.ones(*s, device=self.dev)  # noqa: E731
        self.mass_delta, self.com_offset = z(self.n), z(self.n, 3)
        self.friction, self.restitution = o(self.n), z(self.n) + 0.5
        self.motor_strength, self.motor_offset = o(self.n, self.nu), z(self.n, self.nu)
        self.kp_scale, self.kd_scale = o(self.n, self.nu), o(self.n, self.nu)
        self.gravity_delta = z(self.n, 3)
        self.dofs = torch.as_tensor(joint_qpos_adr(sim.model)[1], device=self.dev)
        self.joint = {k: self.nom[f"dof_{k}"][self.dofs].repeat(self.n, 1) for k in ("damping", "frictionloss", "armature")}
        latency = cfg.action_latency_steps if self.enabled and cfg.action_latency_steps is not None else (0, 0)
        self.latency_range = tuple(int(v) for v in latency)
        if not 0 <= self.latency_range[0] <= self.latency_range[1]:
            raise ValueError(f"domain_rand.action_latency_steps {latency!r} must be whole numbers 0 <= lo <= hi")
        rest = torch.zeros(self.nu, device=self.dev) if rest_target is None else torch.as_tensor(
            rest_target, dtype=torch.float32, device=self.dev)
        self.delay = torch.zeros(self.n, dtype=torch.long, device=self.dev)
        self._rest = rest
        self._targets = rest.repeat(self.n, self.latency_range[1] + 1, 1)   # (N, max delay + 1, nu), newest first

    def _u(self, lo_hi, *shape):
        lo, hi = (float(v) for v in lo_hi)
        return lo + (hi - lo) * torch.rand(*shape, generator=self.gen, device=self.dev)

    @property
    def enabled(self):
        return bool(self.cfg.enabled)

    def sample(self, m):
        """Draw new parameters for the worlds of the (N,) bool mask m and write them into the model.

        Masked throughout: values are drawn for every env and kept where the mask is set, so a
        training step never reads the mask on the host (no sync; CUDA-graph capturable)."""
        c, n, nu = self.cfg, self.n, self.nu
        keep = lambda new, old: torch.where(m.view((n,) + (1,) * (old.dim() - 1)), new, old)  # noqa: E731
        if self.enabled:
            self.mass_delta.copy_(keep(self._u(c.base_mass_delta_kg, n), self.mass_delta))
            self.com_offset.copy_(keep(self._u(c.com_offset_m, n, 3), self.com_offset))
            self.friction.copy_(keep(self._u(c.friction, n), self.friction))
            self.restitution.copy_(keep(self._u(c.restitution, n), self.restitution))
            self.motor_strength.copy_(keep(self._u(c.motor_strength, n, nu), self.motor_strength))
            self.motor_offset.copy_(keep(self._u(c.motor_offset_rad, n, nu), self.motor_offset))
            self.kp_scale.copy_(keep(self._u(c.kp_scale, n, nu), self.kp_scale))
            self.kd_scale.copy_(keep(self._u(c.kd_scale, n, nu), self.kd_scale))
            for k, v in self.joint.items():
                lo_hi = getattr(c, f"joint_{k}")
                if lo_hi is not None:
                    v.copy_(keep(self._u(lo_hi, n, nu), v))
            lo, hi = self.latency_range
            self.delay.copy_(keep(torch.randint(lo, hi + 1, (n,), generator=self.gen, device=self.dev), self.delay))
        self._targets = torch.where(m[:, None, None], self._rest, self._targets)
        self.gravity_delta.copy_(keep(torch.zeros_like(self.gravity_delta), self.gravity_delta))
        self._write(m)

    def _write(self, m):
        """Write the model fields of the masked worlds from the current parameters."""
        n, nom, s = self.n, self.nom, self.sim
        mass = nom["body_mass"].repeat(n, 1)
        mass[:, self.base] += self.mass_delta
        s.write_field("body_mass", m, mass)
        subtree = nom["body_subtreemass"].repeat(n, 1)
        subtree[:, self._mass_chain] += self.mass_delta[:, None]
        s.write_field("body_subtreemass", m, subtree)
        ipos = nom["body_ipos"].repeat(n, 1, 1)
        ipos[:, self.base] += self.com_offset
        s.write_field("body_ipos", m, ipos)
        fr = nom["geom_friction"].repeat(n, 1, 1)
        fr[:, :, 0] = self.friction[:, None]
        s.write_field("geom_friction", m, fr)
        sr = nom["geom_solref"].repeat(n, 1, 1)
        if self.enabled:
            sr[:, :, 1] = restitution_to_dampratio(self.restitution, float(self.cfg.min_dampratio))[:, None]
        s.write_field("geom_solref", m, sr)
        ms, kps, kds, off = self.motor_strength, self.kp_scale, self.kd_scale, self.motor_offset
        kp = nom["actuator_gainprm"][:, 0] * kps * ms
        kd = -nom["actuator_biasprm"][:, 2] * kds * ms
        gain = nom["actuator_gainprm"].repeat(n, 1, 1)
        bias = nom["actuator_biasprm"].repeat(n, 1, 1)
        gain[:, :, 0] = kp
        bias[:, :, 0], bias[:, :, 1], bias[:, :, 2] = kp * off, -kp, -kd
        s.write_field("actuator_gainprm", m, gain)
        s.write_field("actuator_biasprm", m, bias)
        s.write_field("actuator_forcerange", m, nom["actuator_forcerange"] * ms[:, :, None])
        s.write_field(GRAVITY_FIELD, m, nom[GRAVITY_FIELD] + self.gravity_delta)
        for k, v in self.joint.items():
            dof = nom[f"dof_{k}"].repeat(n, 1)
            dof[:, self.dofs] = v
            s.write_field(f"dof_{k}", m, dof)

    def delayed(self, target):
        """(N, nu) the targets to apply now: each world's from ``delay`` control steps ago."""
        if self.latency_range[1] == 0:
            return target
        self._targets = torch.cat([target[:, None], self._targets[:, :-1]], 1)
        return self._targets[torch.arange(self.n, device=self.dev), self.delay]

    def step(self, episode_step):
        """Pushes and gravity impulses due at this control step (per-env episode step counters).
        Masked like ``sample``: no host sync."""
        if not self.enabled:
            return
        c, n = self.cfg, self.n
        push_every = max(1, int(round(c.push_interval_s / self.dt)))
        due = (episode_step > 0) & (episode_step % push_every == 0)
        g_every = max(1, int(round(c.gravity_interval_s / self.dt)))
        g_len = max(1, int(round(c.gravity_duration_s / self.dt)))
        phase = episode_step % g_every
        start = (episode_step > 0) & (phase == 0)
        stop = (episode_step > g_len) & (phase == g_len)
        change = start | stop
        if not self.sync_free and not bool((due | change).any()):
            return   # the CPU may look (no device to sync with): nothing due, nothing to draw
        ang = self._u((0, 2 * math.pi), n)
        v = self._u((0, c.push_vel_xy), n)
        axis = torch.nn.functional.normalize(torch.randn(n, 3, generator=self.gen, device=self.dev), dim=-1)
        w = self._u((0, c.push_ang_vel), n)[:, None] * axis
        kick = torch.cat([(v * torch.cos(ang))[:, None], (v * torch.sin(ang))[:, None],
                          torch.zeros(n, 1, device=self.dev), w], -1)
        qvel = self.sim.qvel.clone()
        qvel[:, 0:6] += kick.to(qvel.dtype)
        self.sim.set_qvel(due, qvel)
        delta = self._u((-c.gravity_delta, c.gravity_delta), n, 3) * start[:, None]
        self.gravity_delta.copy_(torch.where(change[:, None], delta, self.gravity_delta))
        self.sim.write_field(GRAVITY_FIELD, change, self.nom[GRAVITY_FIELD] + self.gravity_delta)

    def privileged(self):
        """(N, 10 + 7 nu) DR parameters for the critic, roughly unit scale."""
        j = self.joint
        return torch.cat([self.mass_delta[:, None] / 3.0, self.com_offset / 0.1, self.friction[:, None],
                          self.restitution[:, None], self.motor_strength, self.motor_offset / 0.05,
                          self.kp_scale, self.kd_scale, self.gravity_delta, j["damping"], j["frictionloss"] * 5.0,
                          j["armature"] * 50.0, self.delay[:, None].float()], dim=-1)
