"""Domain randomization: every row of the paper's Table domain_rand_params, on both backends.

Per-env parameters are sampled at reset and written into per-world model fields (allocated up
front by the backends), so nothing is rebuilt:

  base mass        body_mass[base] + U[base_mass_delta_kg]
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
"""
import math

import torch

from .base import GRAVITY_FIELD


def restitution_to_dampratio(e, min_dampratio):
    le = torch.log(e.clamp(1e-6, 1.0))
    return (-le / torch.sqrt(math.pi ** 2 + le * le)).clamp_min(min_dampratio)


class DomainRandomizer:
    def __init__(self, cfg, sim, base_body, control_dt, seed=0):
        self.cfg = cfg
        self.sim = sim
        self.n = sim.num_envs
        self.dev = sim.device
        self.nu = sim.model.nu
        self.base = int(base_body)
        self.dt = float(control_dt)
        self.gen = torch.Generator(device=self.dev).manual_seed(int(seed))
        self.nom = {name: sim.nominal(name) for name in
                    ("body_mass", "body_ipos", "geom_friction", "geom_solref", "actuator_gainprm",
                     "actuator_biasprm", "actuator_forcerange", GRAVITY_FIELD)}
        z = lambda *s: torch.zeros(*s, device=self.dev)  # noqa: E731
        o = lambda *s: torch.ones(*s, device=self.dev)  # noqa: E731
        self.mass_delta, self.com_offset = z(self.n), z(self.n, 3)
        self.friction, self.restitution = o(self.n), z(self.n) + 0.5
        self.motor_strength, self.motor_offset = o(self.n, self.nu), z(self.n, self.nu)
        self.kp_scale, self.kd_scale = o(self.n, self.nu), o(self.n, self.nu)
        self.gravity_delta = z(self.n, 3)
        self.pushes = 0

    def _u(self, lo_hi, *shape):
        lo, hi = (float(v) for v in lo_hi)
        return lo + (hi - lo) * torch.rand(*shape, generator=self.gen, device=self.dev)

    @property
    def enabled(self):
        return bool(self.cfg.enabled)

    def sample(self, env_ids):
        """Draw new parameters for env_ids (long tensor) and write them into the model."""
        k = len(env_ids)
        if k == 0:
            return
        c = self.cfg
        if self.enabled:
            self.mass_delta[env_ids] = self._u(c.base_mass_delta_kg, k)
            self.com_offset[env_ids] = self._u(c.com_offset_m, k, 3)
            self.friction[env_ids] = self._u(c.friction, k)
            self.restitution[env_ids] = self._u(c.restitution, k)
            self.motor_strength[env_ids] = self._u(c.motor_strength, k, self.nu)
            self.motor_offset[env_ids] = self._u(c.motor_offset_rad, k, self.nu)
            self.kp_scale[env_ids] = self._u(c.kp_scale, k, self.nu)
            self.kd_scale[env_ids] = self._u(c.kd_scale, k, self.nu)
        self.gravity_delta[env_ids] = 0.0
        self._write(env_ids)

    def _write(self, ids):
        k, nom, s = len(ids), self.nom, self.sim
        mass = nom["body_mass"].repeat(k, 1)
        mass[:, self.base] += self.mass_delta[ids]
        s.write_field("body_mass", ids, mass)
        ipos = nom["body_ipos"].repeat(k, 1, 1)
        ipos[:, self.base] += self.com_offset[ids]
        s.write_field("body_ipos", ids, ipos)
        fr = nom["geom_friction"].repeat(k, 1, 1)
        fr[:, :, 0] = self.friction[ids, None]
        s.write_field("geom_friction", ids, fr)
        sr = nom["geom_solref"].repeat(k, 1, 1)
        if self.enabled:
            sr[:, :, 1] = restitution_to_dampratio(self.restitution[ids], float(self.cfg.min_dampratio))[:, None]
        s.write_field("geom_solref", ids, sr)
        ms, kps, kds, off = self.motor_strength[ids], self.kp_scale[ids], self.kd_scale[ids], self.motor_offset[ids]
        kp = nom["actuator_gainprm"][:, 0] * kps * ms
        kd = -nom["actuator_biasprm"][:, 2] * kds * ms
        gain = nom["actuator_gainprm"].repeat(k, 1, 1)
        bias = nom["actuator_biasprm"].repeat(k, 1, 1)
        gain[:, :, 0] = kp
        bias[:, :, 0], bias[:, :, 1], bias[:, :, 2] = kp * off, -kp, -kd
        s.write_field("actuator_gainprm", ids, gain)
        s.write_field("actuator_biasprm", ids, bias)
        s.write_field("actuator_forcerange", ids, nom["actuator_forcerange"] * ms[:, :, None])
        s.write_field(GRAVITY_FIELD, ids, nom[GRAVITY_FIELD] + self.gravity_delta[ids])

    def step(self, episode_step):
        """Pushes and gravity impulses due at this control step (per-env episode step counters)."""
        if not self.enabled:
            return
        c = self.cfg
        push_every = max(1, int(round(c.push_interval_s / self.dt)))
        due = (episode_step > 0) & (episode_step % push_every == 0)
        if bool(due.any()):
            ids = due.nonzero(as_tuple=False).flatten()
            k = len(ids)
            ang = self._u((0, 2 * math.pi), k)
            v = self._u((0, c.push_vel_xy), k)
            axis = torch.nn.functional.normalize(torch.randn(k, 3, generator=self.gen, device=self.dev), dim=-1)
            w = self._u((0, c.push_ang_vel), k)[:, None] * axis
            qvel = self.sim.qvel[ids].clone()
            qvel[:, 0] += v * torch.cos(ang)
            qvel[:, 1] += v * torch.sin(ang)
            qvel[:, 3:6] += w
            self.sim.set_qvel(ids, qvel)
            self.pushes += k
        g_every = max(1, int(round(c.gravity_interval_s / self.dt)))
        g_len = max(1, int(round(c.gravity_duration_s / self.dt)))
        phase = episode_step % g_every
        start = (episode_step > 0) & (phase == 0)
        stop = (episode_step > g_len) & (phase == g_len)
        if bool((start | stop).any()):
            ids = (start | stop).nonzero(as_tuple=False).flatten()
            on = start[ids]
            delta = self._u((-c.gravity_delta, c.gravity_delta), len(ids), 3) * on[:, None]
            self.gravity_delta[ids] = delta
            self.sim.write_field(GRAVITY_FIELD, ids, self.nom[GRAVITY_FIELD] + delta)

    def privileged(self):
        """(N, 9 + 4 nu) DR parameters for the critic, roughly unit scale."""
        return torch.cat([self.mass_delta[:, None] / 3.0, self.com_offset / 0.1, self.friction[:, None],
                          self.restitution[:, None], self.motor_strength, self.motor_offset / 0.05,
                          self.kp_scale, self.kd_scale, self.gravity_delta], dim=-1)
