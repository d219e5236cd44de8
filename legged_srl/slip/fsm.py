"""Six-state SLIP finite-state machine (paper §3.2), batched over environments.

A point mass m on a massless spring leg in the sagittal (x, z) plane. Each environment has its own
state, commanded jump distance and landing height. The force on the mass is paper eq. (1),

    F_i = -k_i * dL_i * n  -  c_i * v_m,      dL_i = |p_m - p_f| - L_i,   n = (p_m - p_f) / |p_m - p_f|

with stiffness k_i, damping c_i and rest length L_i of state i; gravity acts throughout and no
force acts in flight (state 2). The states and their transitions (paper §3.2.1-3.2.6):

  -1 init          p_f0 = foot on the ground, p_m0 = p_f0 + r_lean(d): the mass is drawn to the
                   lean pose of the commanded distance d (the CoM ahead of the foot, as in a standing
                   broad jump). Here, as in state 4, the displacement is the vector
                   (p_m - p_f) - r_target and the ground carries the weight. The target moves from
                   the stand pose r0 to r_lean over ``lean_ramp_s`` (smoothstep; 0: at once), so the
                   spring force does not step and the robot can lean without tipping over its soles.
                   -> 0 when settled.
   0 ground contact  L_0 = |r_lean|: gravity compresses the leg and the spring pushes back.
                   -> 1 when the leg is compressed by at least ``compress_min`` and v_z > 0.
   1 acceleration  L_1 = L_0 + ``push_extension``, stiffer spring: drives the mass up and forward.
                   -> 2 when dL (vs. L_0) exceeds ``takeoff_extension``.
   2 flight        no force; the foot follows the mass and swings from its take-off offset to the
                   landing offset, reached at rest at the apex (a smoothstep in time; ahead by
                   ``landing_lead_s`` * v_x, leg at ``stand_height``;
                   plus ``placement_gain`` * (the robot's forward speed - v_x) where the env sets
                   ``robot_vx``: Raibert's foot placement, a robot faster than its SLIP lands its feet
                   further ahead and is braked, a slower one less),
                   drawn up by ``flight_tuck`` (m) at the apex: up over the rise, back down with the
                   mass's height above touch-down, so the feet clear a step (the box's front face).
                   The foot is massless: the tuck moves the foot targets, not the mass.
                   -> 3 when v_z < 0 and the foot reaches the landing height, or when the robot
                   itself has touched down (``touchdown``, the robot's feet down, set by the env; after
                   ``min_flight_s``, and only once the robot has left the ground in this flight: a
                   robot that stays down does not cut the reference's flight short).
   3 landing       L_3 = leg length at touch-down, cushioning spring and damping.
                   -> 4 when v_z >= -``settle_vel``.
   4 recovery      vector spring back to the stand pose r0 = (0, stand_height) over the foot.
                   -> -1 when |(p_m - p_f) - r0| < ``settle_pos`` and |v_m| < ``settle_vel``.

The forward lean r_lean(d) that makes one cycle move the mass by d is found by simulating this
same model over a grid of leans (``calibrate``), so the reference reaches its command by
construction; the grid's largest distance is the model's reach. A robot travels less (or more)
than its point mass: with ``distance_gain`` g and the robot's forward speed (``robot_vx``, set by the
env and the runtime) each cycle integrates the robot's own travel, and the next jump's lean is the
one of d + b, b += g (d - travel) after every jump (jump-to-jump distance feedback; 0: open loop).

The code uses only functions numpy and torch share, so the deploy runtime runs this same class
with numpy (see ``legged_srl/math/arrays.py``).
"""
import math
from dataclasses import dataclass

import numpy as np

from ..math import Arrays

STATES = (-1, 0, 1, 2, 3, 4)
INIT, CONTACT, ACCEL, FLIGHT, LANDING, RECOVERY = STATES
PARAM_NAMES = ("mass", "gravity", "stand_height", "stiffness", "damping", "push_extension",
               "compress_min", "takeoff_extension", "landing_lead_s", "settle_pos", "settle_vel",
               "substeps", "lean_max", "calibration_points", "min_flight_s", "flight_tuck", "lean_ramp_s",
               "placement_gain", "distance_gain")


@dataclass
class SlipTargets:
    """Reference of one control step, world frame (x, z) of each environment."""
    com_pos: object        # (N, 2) p_m
    com_vel: object        # (N, 2) v_m
    foot_pos: object       # (N, 2) p_f
    state: object          # (N,) int FSM state in -1..4
    stand_offset: object   # (2,) r0 = (0, stand_height): p_m - p_f at rest


def _state_params(values, name):
    vals = [float(v) for v in values]
    if len(vals) != len(STATES):
        raise ValueError(f"slip.{name} needs one value per state {STATES}, got {len(vals)}")
    for s, v in zip(STATES, vals):
        if not math.isfinite(v) or v < 0:
            raise ValueError(f"slip.{name}[state {s}] must be a finite value >= 0, got {v}")
    return vals


class SlipFSM:
    def __init__(self, cfg, num_envs, distance_range=(0.0, 0.0), backend="torch", device=None, seed=0,
                 calibration=None, fixed_lean=None):
        """cfg: a task's ``slip`` config (object or dict with PARAM_NAMES); distance_range: (lo, hi) m of
        the commanded jump distance, resampled per jump (lo == hi: fixed); calibration: a table from
        ``calibrate`` (computed when None); fixed_lean: (N,) leans used as they are (calibration runs)."""
        get = (lambda k: cfg[k]) if isinstance(cfg, dict) else (lambda k: getattr(cfg, k))
        has = (lambda k: k in cfg) if isinstance(cfg, dict) else (lambda k: hasattr(cfg, k))
        missing = [k for k in PARAM_NAMES if not has(k)]
        if missing:
            raise ValueError(f"slip config is missing {missing}")
        self.params = {k: get(k) for k in PARAM_NAMES}
        p = self.params
        self.k = _state_params(p["stiffness"], "stiffness")
        self.c = _state_params(p["damping"], "damping")
        if self.k[FLIGHT + 1] != 0 or self.c[FLIGHT + 1] != 0:
            raise ValueError("slip.stiffness and slip.damping of state 2 (flight) must be 0: no force in flight")
        for name in ("mass", "gravity", "stand_height", "substeps", "calibration_points"):
            if not float(p[name]) > 0:
                raise ValueError(f"slip.{name} must be > 0, got {p[name]}")
        for name in ("push_extension", "compress_min", "takeoff_extension", "landing_lead_s",
                     "settle_pos", "settle_vel", "lean_max", "flight_tuck", "lean_ramp_s", "placement_gain",
                     "distance_gain"):
            if not float(p[name]) >= 0:
                raise ValueError(f"slip.{name} must be >= 0, got {p[name]}")
        if p["takeoff_extension"] >= p["push_extension"]:
            raise ValueError(f"slip.takeoff_extension ({p['takeoff_extension']}) must be < slip.push_extension "
                             f"({p['push_extension']}): the leg must still push when it takes off")
        lo, hi = (float(v) for v in distance_range)
        if not (0 <= lo <= hi):
            raise ValueError(f"distance_range must satisfy 0 <= lo <= hi, got {distance_range}")
        self.m, self.g = float(p["mass"]), float(p["gravity"])
        self.h0 = float(p["stand_height"])
        self.tuck = float(p["flight_tuck"])
        self.lean_ramp = float(p["lean_ramp_s"])
        self.distance_gain = float(p["distance_gain"])
        if self.tuck >= self.h0:
            raise ValueError(f"slip.flight_tuck ({self.tuck}) must be < slip.stand_height ({self.h0}): the leg cannot fold past the mass")
        self.n = int(num_envs)
        self.arr = Arrays(backend, device, dtype=np.float64 if backend == "numpy" else None)
        self.xp = self.arr.xp
        self.distance_range = (lo, hi)
        self._rng = self.arr.generator(seed)
        self.r0 = self.arr.asarray([0.0, self.h0])
        # constants of every step, made once
        self._k_t, self._c_t = self.arr.asarray(self.k), self.arr.asarray(self.c)
        self._states_t = self.arr.asarray(STATES)
        self._weight = self.arr.asarray([0.0, self.m * self.g])
        self._gvec = self.arr.asarray([0.0, -self.g])
        self._alloc()
        self.fixed_lean = None if fixed_lean is None else self.arr.asarray(fixed_lean)
        self.k_env = None   # (N, 6) stiffness per env and state (a training curriculum's); None: slip.stiffness
        if self.fixed_lean is not None:
            calibration = ([0.0, 1.0], [0.0, 1.0], [0.0, 0.0])  # unused: leans are given
        elif calibration is None:
            calibration = self.calibrate(self.params, backend="numpy")
        self.calib_lean, self.calib_distance, self.calib_cycle_time = (np.asarray(v, dtype=np.float64) for v in calibration)
        self.max_distance = float(self.calib_distance[-1])
        if hi > self.max_distance + 1e-9:
            raise ValueError(f"commanded distance {hi} m exceeds this SLIP's reach of {self.max_distance:.3f} m "
                             f"(raise slip.lean_max or slip.push_extension)")
        self.reset()

    # ---------------------------------------------------------------- state
    def _alloc(self):
        a, n = self.arr, self.n
        self.state = a.long(n)
        self.p_m, self.v_m, self.p_f = a.zeros(n, 2), a.zeros(n, 2), a.zeros(n, 2)
        self.r_target = a.zeros(n, 2)       # vector pose held in states -1 / 4
        self.rest_len = a.zeros(n)          # L_i of the radial states
        self.ref_len = a.zeros(n)           # L_0 = |r_lean|, the "initial value" of dL
        self.r_takeoff = a.zeros(n, 2)
        self.vx_takeoff = a.zeros(n)
        self.t_state = a.zeros(n)
        self.t_apex = a.zeros(n)
        self.command = a.zeros(n)           # commanded distance of the current jump
        self.lean = a.zeros(n)
        self.landing_height = a.zeros(n)    # ground height where this jump lands
        self.cycle_start_x = a.zeros(n)
        self.last_distance = a.zeros(n)     # CoM displacement of the last full cycle
        self.apex = a.zeros(n)              # max CoM height over the stand height, this flight
        self.last_apex = a.zeros(n)
        self.last_flight_time = a.zeros(n)
        self.jumps = a.long(n)
        self.touchdown = a.bool(n)          # set by the env: the robot's feet are down (re-sync)
        self.robot_left = a.bool(n)         # the robot has been off the ground since the reference took off
        self.robot_vx = None                # set by the env: (N,) the robot's forward speed, for placement_gain
        self.travel = a.zeros(n)            # the robot's forward travel this cycle (distance_gain)
        self.distance_bias = a.zeros(n)     # added to the command when the lean is chosen (distance_gain)

    def _sample_command(self, mask):
        lo, hi = self.distance_range
        u = self.arr.rand(self.n, self._rng)
        d = lo + (hi - lo) * u
        self.command = self.xp.where(mask, d, self.command)

    def _lean_of(self, d):
        """Interpolate the calibrated lean for commanded distances d."""
        if self.xp is np:
            return np.interp(d, self.calib_distance, self.calib_lean)
        import torch

        if getattr(self, "_calib_t", None) is None or self._calib_t[0].device != d.device:
            self._calib_t = (torch.as_tensor(self.calib_distance, dtype=d.dtype, device=d.device),
                             torch.as_tensor(self.calib_lean, dtype=d.dtype, device=d.device))
        xs, ys = self._calib_t
        i = torch.clamp(torch.searchsorted(xs, d.contiguous()), 1, len(xs) - 1)
        x0, x1, y0, y1 = xs[i - 1], xs[i], ys[i - 1], ys[i]
        return y0 + (y1 - y0) * torch.clamp((d - x0) / (x1 - x0).clamp_min(1e-12), 0, 1)

    def reset(self, env_ids=None, foot_x=0.0, ground_height=0.0):
        """Put environments at rest in state -1 with the foot at (foot_x, ground_height)."""
        mask = self.arr.mask(self.n, env_ids)
        m2 = mask[:, None]
        foot = self.arr.zeros(self.n, 2)
        foot[:, 0] = foot_x
        foot[:, 1] = ground_height
        self.p_f = self.xp.where(m2, foot, self.p_f)
        self.p_m = self.xp.where(m2, foot + self.r0, self.p_m)
        self.v_m = self.xp.where(m2, 0 * self.v_m, self.v_m)
        self.landing_height = self.xp.where(mask, foot[:, 1], self.landing_height)
        for name in ("t_state", "last_distance", "apex", "last_apex", "last_flight_time"):
            setattr(self, name, self.xp.where(mask, 0 * getattr(self, name), getattr(self, name)))
        self.jumps = self.xp.where(mask, 0 * self.jumps, self.jumps)
        self.robot_left = self.robot_left & ~mask
        self.distance_bias = self.xp.where(mask, 0 * self.distance_bias, self.distance_bias)
        self.state = self.xp.where(mask, 0 * self.state + INIT, self.state)
        self._enter_init(mask)

    def _enter_init(self, mask):
        xp = self.xp
        if self.distance_gain and self.robot_vx is not None:   # a jump ended (not a reset): correct by its shortfall
            bias = (self.distance_bias + self.distance_gain * (self.command - self.travel)).clip(-self.max_distance,
                                                                                                 self.max_distance)
            self.distance_bias = xp.where(mask & (self.jumps > 0), bias, self.distance_bias)
        self.travel = xp.where(mask, 0 * self.travel, self.travel)
        self._sample_command(mask)
        aim = (self.command + self.distance_bias).clip(0.0, self.max_distance)
        lean = self._lean_of(aim) if self.fixed_lean is None else self.fixed_lean
        self.lean = self.xp.where(mask, lean, self.lean)
        r = self.xp.stack([self.lean, 0 * self.lean + self.h0], -1)
        self.r_target = self.xp.where(mask[:, None], r, self.r_target)
        self.cycle_start_x = self.xp.where(mask, self.p_m[:, 0], self.cycle_start_x)

    # ---------------------------------------------------------------- dynamics
    def force(self, state=None, p_m=None, v_m=None, p_f=None):
        """Paper eq. (1) for every environment in its state: (N, 2) force on the mass (gravity excluded)."""
        xp = self.xp
        state = self.state if state is None else state
        p_m = self.p_m if p_m is None else p_m
        v_m = self.v_m if v_m is None else v_m
        p_f = self.p_f if p_f is None else p_f
        if self.k_env is None:
            k = self._k_t[state + 1]
        else:   # each env's own row, picked by its state (no gather: numpy and torch alike)
            k = (self.k_env * (state[:, None] == self._states_t)).sum(-1)
        c = self._c_t[state + 1]
        leg = p_m - p_f
        length = xp.sqrt((leg * leg).sum(-1)).clip(1e-6, None)
        n = leg / length[:, None]
        radial = (-k * (length - self.rest_len))[:, None] * n
        target = self.r_target
        if self.lean_ramp > 0:   # state -1 eases from the stand pose into the lean
            w = (self.t_state / self.lean_ramp).clip(0.0, 1.0)
            w = xp.where(state == INIT, w * w * (3 - 2 * w), 0 * w + 1)[:, None]
            target = self.r0 + w * (self.r_target - self.r0)
        hold = -k[:, None] * (leg - target)
        hold = hold + self._weight   # the ground carries the weight
        vector = ((state == INIT) | (state == RECOVERY))[:, None]
        spring = xp.where(vector, hold, radial)
        f = spring - c[:, None] * v_m
        return xp.where((state == FLIGHT)[:, None], 0 * f, f)

    def step(self, dt):
        """Advance every environment by dt (semi-implicit Euler in ``substeps``) and return the targets.

        ``touchdown`` (set before the call, cleared after it) re-synchronizes the reference to the
        robot: an env whose robot has landed leaves flight for landing now, whatever its own clock."""
        h = dt / int(self.params["substeps"])
        for _ in range(int(self.params["substeps"])):
            a = self.force() / self.m + self._gvec
            self.v_m = self.v_m + h * a
            self.p_m = self.p_m + h * self.v_m
            self.t_state = self.t_state + h
            if self.distance_gain and self.robot_vx is not None:
                self.travel = self.travel + h * self.robot_vx
            self._flight_foot()
            self._transitions()
        self.touchdown = self.touchdown & False
        return self.targets()

    def targets(self):
        return SlipTargets(self.p_m, self.v_m, self.p_f, self.state, self.r0)

    def _flight_foot(self):
        xp = self.xp
        fl = self.state == FLIGHT
        s = (self.t_state / self.t_apex.clip(1e-3, None)).clip(0.0, 1.0)
        s = s * s * (3 - 2 * s)   # the swing ends at the apex at rest: no kick to the CoM there
        ahead = float(self.params["landing_lead_s"]) * self.vx_takeoff
        k = float(self.params["placement_gain"])
        if k and self.robot_vx is not None:
            ahead = ahead + k * (self.robot_vx - self.vx_takeoff)
        r_td = xp.stack([-ahead, 0 * s + self.h0], -1)
        r = self.r_takeoff + s[:, None] * (r_td - self.r_takeoff)
        above_td = self.p_m[:, 1] - self.landing_height - self.h0   # the mass over its touch-down height
        if self.tuck > 0:   # 0 at take-off and touch-down, the whole tuck at the apex
            down = (above_td / self.apex.clip(1e-3, None)).clip(0.0, 1.0)
            fold = xp.where(self.t_state < self.t_apex, xp.sin(0.5 * math.pi * s), down)
            r = r - self.tuck * xp.stack([0 * fold, fold], -1)
        self.p_f = xp.where(fl[:, None], self.p_m - r, self.p_f)
        self.apex = xp.where(fl, xp.maximum(self.apex, above_td), self.apex)

    def _transitions(self):
        xp, p = self.xp, self.params
        st, vz = self.state, self.v_m[:, 1]
        leg = self.p_m - self.p_f
        length = xp.sqrt((leg * leg).sum(-1))
        dL = length - self.ref_len
        settled = (xp.sqrt(((leg - self.r_target) ** 2).sum(-1)) < float(p["settle_pos"])) & \
                  (xp.sqrt((self.v_m ** 2).sum(-1)) < float(p["settle_vel"]))
        to_contact = (st == INIT) & settled
        to_accel = (st == CONTACT) & (dL < -float(p["compress_min"])) & (vz > 0)
        to_flight = (st == ACCEL) & (dL > float(p["takeoff_extension"]))
        foot_z = self.p_m[:, 1] - self.h0
        left = self.robot_left | ((st == FLIGHT) & ~self.touchdown)
        to_landing = (st == FLIGHT) & (((vz < 0) & (foot_z <= self.landing_height)) |
                                       (self.touchdown & left & (self.t_state > float(p["min_flight_s"]))))
        to_recovery = (st == LANDING) & (vz >= -float(p["settle_vel"]))
        to_init = (st == RECOVERY) & settled

        # entering 0: the radial spring's reference is the lean pose's length
        self.ref_len = xp.where(to_contact, length, self.ref_len)
        self.rest_len = xp.where(to_contact, length, self.rest_len)
        self.rest_len = xp.where(to_accel, self.ref_len + float(p["push_extension"]), self.rest_len)
        self.robot_left = left & ~to_flight
        # entering 2: remember the take-off for the foot swing and the flight time
        self.r_takeoff = xp.where(to_flight[:, None], leg, self.r_takeoff)
        self.vx_takeoff = xp.where(to_flight, self.v_m[:, 0], self.vx_takeoff)
        self.t_apex = xp.where(to_flight, (vz / self.g).clip(1e-3, None), self.t_apex)
        self.apex = xp.where(to_flight, 0 * self.apex - 1e9, self.apex)
        # entering 3: the foot is on the ground; the cushion starts at the touch-down length
        pf_land = xp.stack([self.p_f[:, 0], self.landing_height], -1)
        self.p_f = xp.where(to_landing[:, None], pf_land, self.p_f)
        leg_td = self.p_m - self.p_f
        self.rest_len = xp.where(to_landing, xp.sqrt((leg_td * leg_td).sum(-1)), self.rest_len)
        self.last_flight_time = xp.where(to_landing, self.t_state, self.last_flight_time)
        self.last_apex = xp.where(to_landing, self.apex, self.last_apex)
        # entering 4: hold the stand pose over the foot
        self.r_target = xp.where(to_recovery[:, None], self.r0 + 0 * self.r_target, self.r_target)
        # entering -1: a jump is complete
        self.last_distance = xp.where(to_init, self.p_m[:, 0] - self.cycle_start_x, self.last_distance)
        self.jumps = self.jumps + (to_init.long() if xp is not np else to_init.astype(np.int64))

        new = xp.where(to_contact, 0 * st + CONTACT, st)
        new = xp.where(to_accel, 0 * st + ACCEL, new)
        new = xp.where(to_flight, 0 * st + FLIGHT, new)
        new = xp.where(to_landing, 0 * st + LANDING, new)
        new = xp.where(to_recovery, 0 * st + RECOVERY, new)
        new = xp.where(to_init, 0 * st + INIT, new)
        changed = new != st
        self.t_state = xp.where(changed, 0 * self.t_state, self.t_state)
        self.state = new
        self._enter_init(to_init)  # masked: no host sync on the GPU

    # ---------------------------------------------------------------- calibration
    @classmethod
    def one_jump(cls, params, leans, k_env=None, control_dt=0.01, horizon_s=6.0):
        """Simulate one jump (numpy) per lean, each env with its k_env row if given; return
        (distance, cycle_time) per lean, or ValueError if some never completes a jump."""
        n = len(leans)
        fsm = cls(params, n, backend="numpy", fixed_lean=leans)
        fsm.k_env = None if k_env is None else np.asarray(k_env, dtype=np.float64)
        t, done_t = 0.0, np.full(n, np.nan)
        while t < horizon_s and np.isnan(done_t).any():
            fsm.step(control_dt)
            t += control_dt
            done_t[(fsm.jumps >= 1) & np.isnan(done_t)] = t
        if np.isnan(done_t).any():
            bad = np.asarray(leans)[np.isnan(done_t)]
            raise ValueError(f"slip: no complete jump within {horizon_s} s for leans {np.round(bad[:3], 3)} m; "
                             f"check slip.stiffness/damping/settle_* (the FSM never returned to state -1)")
        return fsm.last_distance.copy(), done_t

    @classmethod
    def calibrate(cls, params, backend="numpy", control_dt=0.01, horizon_s=6.0):
        """Simulate one jump per lean on a grid [0, lean_max]; return (lean, distance, cycle_time).

        The returned table is sorted and strictly increasing in distance (leans past the model's
        peak reach are cut), so it inverts by interpolation."""
        leans = np.linspace(0.0, float(params["lean_max"]), int(params["calibration_points"]))
        dist, done_t = cls.one_jump(params, leans, control_dt=control_dt, horizon_s=horizon_s)
        keep = np.concatenate([[True], np.diff(dist) > 1e-6])
        keep &= np.cumprod(keep).astype(bool)  # the increasing head of the curve
        return leans[keep], dist[keep], done_t[keep]
