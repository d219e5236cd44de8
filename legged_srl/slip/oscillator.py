"""Cosine oscillator: the feedforward of the paper's "w/o FSM" ablation (§4.3.2).

A fixed-period, time-driven signal replaces the state machine: the CoM target bobs and advances
at the commanded distance per period, and the leg (CoM minus foot) compresses and extends on a
cosine. Nothing reacts to the state of the robot or of a point-mass model. It offers the same
interface as ``SlipFSM`` (reset, step, targets, state, jumps, last_distance), so the env and the
IK use either. ``state`` reports the phase quarter as 0 (crouch), 1 (push), 2 (flight),
3 (landing), for logging only.

Period and amplitudes come from the task's slip config (``oscillator_period_s``,
``oscillator_com_amplitude``, ``oscillator_leg_amplitude``), chosen to match the FSM reference's
cycle time and excursions.
"""
import math

import numpy as np

from ..math import Arrays
from .fsm import SlipTargets


class CosineOscillator:
    def __init__(self, cfg, num_envs, distance_range=(0.0, 0.0), backend="torch", device=None, seed=0):
        get = (lambda k: cfg[k]) if isinstance(cfg, dict) else (lambda k: getattr(cfg, k))
        self.T = float(get("oscillator_period_s"))
        self.a_com = float(get("oscillator_com_amplitude"))
        self.a_leg = float(get("oscillator_leg_amplitude"))
        self.h0 = float(get("stand_height"))
        if not self.T > 0:
            raise ValueError(f"slip.oscillator_period_s must be > 0, got {self.T}")
        if not (0 <= self.a_leg < self.h0):
            raise ValueError(f"slip.oscillator_leg_amplitude must be in [0, stand_height), got {self.a_leg}")
        lo, hi = (float(v) for v in distance_range)
        if not (0 <= lo <= hi):
            raise ValueError(f"distance_range must satisfy 0 <= lo <= hi, got {distance_range}")
        self.distance_range = (lo, hi)
        self.n = int(num_envs)
        self.arr = Arrays(backend, device, dtype=np.float64 if backend == "numpy" else None)
        self.xp = self.arr.xp
        self._rng = self.arr.generator(seed)
        a = self.arr
        self.r0 = a.asarray([0.0, self.h0])
        self.t = a.zeros(self.n)
        self.origin = a.zeros(self.n, 2)     # foot position at the start of the current period
        self.command = a.zeros(self.n)
        self.jumps = a.long(self.n)
        self.last_distance = a.zeros(self.n)
        self.state = a.long(self.n)
        self.reset()

    def _sample(self, mask):
        lo, hi = self.distance_range
        d = lo + (hi - lo) * self.arr.rand(self.n, self._rng)
        self.command = self.xp.where(mask, d, self.command)

    def reset(self, env_ids=None, foot_x=0.0, ground_height=0.0):
        mask = self.arr.mask(self.n, env_ids)
        o = self.arr.zeros(self.n, 2)
        o[:, 0], o[:, 1] = foot_x, ground_height
        self.origin = self.xp.where(mask[:, None], o, self.origin)
        self.t = self.xp.where(mask, 0 * self.t, self.t)
        self.jumps = self.xp.where(mask, 0 * self.jumps, self.jumps)
        self.last_distance = self.xp.where(mask, 0 * self.last_distance, self.last_distance)
        self._sample(mask)

    def step(self, dt):
        xp = self.xp
        self.t = self.t + dt
        wrap = self.t >= self.T   # masked, no host read
        shift = xp.stack([self.command, 0 * self.command], -1)
        self.origin = xp.where(wrap[:, None], self.origin + shift, self.origin)
        self.last_distance = xp.where(wrap, self.command, self.last_distance)
        self.jumps = self.jumps + (wrap.long() if xp is not np else wrap.astype(np.int64))
        self.t = xp.where(wrap, self.t - self.T, self.t)
        self._sample(wrap)
        return self.targets()

    def targets(self):
        xp = self.xp
        w = 2 * math.pi / self.T
        ph = w * self.t
        # CoM: smooth advance by `command` per period (1 - cos easing) and a bob, lowest at phase 0
        ease = 0.5 * (1 - xp.cos(ph / 2))
        x = self.origin[:, 0] + self.command * ease
        z = self.origin[:, 1] + self.h0 - self.a_com * xp.cos(ph)
        vx = self.command * 0.25 * w * xp.sin(ph / 2)
        vz = self.a_com * w * xp.sin(ph)
        # leg: shortest at phase 0 (crouch), longest at phase 1/2 (extension)
        leg_z = self.h0 - self.a_leg * xp.cos(ph)
        com = xp.stack([x, z], -1)
        foot = xp.stack([x, z - leg_z], -1)
        self.state = (4 * self.t / self.T).long() if xp is not np else (4 * self.t / self.T).astype(np.int64)
        return SlipTargets(com, xp.stack([vx, vz], -1), foot, self.state, self.r0)
