"""Jump metrics measured on the robot (not the reference): take-offs, landings, apex, distance.

A flight is a stretch of at least ``min_flight_s`` with no foot in contact. Per environment it
counts jumps and sums apex height (CoM above its height at take-off), flight time, and distance
(CoM x from one landing to the next; the first jump from the episode start). Written with the
functions numpy and torch share, so training, evaluation and sim2sim measure alike.
"""
import warnings

import numpy as np

from .xp import Arrays


CONTACT_HEIGHT_M = 0.02  # a foot within this of the ground (above its resting height) is down


def feet_down(feet_z, rest_height, ground=0.0):
    """(..., L) bool: each foot within CONTACT_HEIGHT_M of the ground."""
    return feet_z - rest_height - ground < CONTACT_HEIGHT_M


def ground_height(x, terrain, box_height=None):
    """Ground height (m) under world x ((N,) or (N, k)) for a task's ``terrain`` config: flat 0, or
    the box's height from its front face on (the box-jump scene); box_height: (N,) per world (the
    training curriculum's), else terrain.box_height."""
    from .xp import namespace

    xp = namespace(x)
    if terrain.box_front_x is None:
        return 0 * x
    h = float(terrain.box_height) if box_height is None else box_height.reshape((-1,) + (1,) * (x.ndim - 1))
    return xp.where(x >= float(terrain.box_front_x), 0 * x + h, 0 * x)


def on_box(down, feet_x, terrain):
    """(N,) every foot down on the box top (box-jump scene), or None on flat ground."""
    if terrain.box_front_x is None:
        return None
    return (down & (feet_x >= float(terrain.box_front_x))).all(-1)


def touched_down(down):
    """(...,) the robot has landed: both feet of a biped, or at least a pair of a quadruped's."""
    return down.all(-1) if down.shape[-1] == 2 else down.sum(-1) >= 2


class JumpTracker:
    def __init__(self, num_envs, arr: Arrays, min_flight_s=0.05):
        self.n, self.arr, self.min_flight = num_envs, arr, float(min_flight_s)
        a = arr
        self.air_time = a.zeros(num_envs)
        self.takeoff_z = a.zeros(num_envs)
        self.max_z = a.zeros(num_envs)
        self.last_land_x = a.zeros(num_envs)
        self.peak_vel = a.zeros(num_envs)
        self.jumps = a.zeros(num_envs)
        self.sum_apex = a.zeros(num_envs)
        self.sum_flight = a.zeros(num_envs)
        self.sum_dist = a.zeros(num_envs)
        self.was_air = a.bool(num_envs)

    def reset(self, env_ids, com_x):
        xp = self.arr.xp
        m = self.arr.mask(self.n, env_ids)
        for name in ("air_time", "takeoff_z", "max_z", "jumps", "sum_apex", "sum_flight", "sum_dist", "peak_vel"):
            setattr(self, name, xp.where(m, 0 * getattr(self, name), getattr(self, name)))
        self.last_land_x = xp.where(m, com_x + 0 * self.last_land_x, self.last_land_x)
        self.was_air = xp.where(m, self.was_air & False, self.was_air)

    def update(self, airborne, com_pos, com_vel, dt):
        """airborne: (N,) no foot in contact; com_pos, com_vel: (N, 3) world frame."""
        xp = self.arr.xp
        takeoff = airborne & ~self.was_air
        land = ~airborne & self.was_air
        self.takeoff_z = xp.where(takeoff, com_pos[:, 2], self.takeoff_z)
        self.max_z = xp.where(takeoff, com_pos[:, 2], xp.maximum(self.max_z, com_pos[:, 2]))
        self.air_time = xp.where(airborne, self.air_time + dt, self.air_time)
        speed = xp.sqrt((com_vel * com_vel).sum(-1))
        self.peak_vel = xp.maximum(self.peak_vel, speed)
        counted = land & (self.air_time >= self.min_flight)
        self.jumps = self.jumps + counted
        self.sum_apex = self.sum_apex + xp.where(counted, self.max_z - self.takeoff_z, 0 * self.max_z)
        self.sum_flight = self.sum_flight + xp.where(counted, self.air_time, 0 * self.air_time)
        self.sum_dist = self.sum_dist + xp.where(counted, com_pos[:, 0] - self.last_land_x, 0 * self.max_z)
        self.last_land_x = xp.where(counted, com_pos[:, 0], self.last_land_x)
        self.air_time = xp.where(land, 0 * self.air_time, self.air_time)
        self.was_air = airborne

    def summary(self, idx):
        """Per-episode means over environments idx: jumps, apex (m), flight time (s), distance (m), peak speed."""
        j = self.jumps[idx]
        denom = j.clip(1, None) if self.arr.xp.__name__ == "numpy" else j.clamp_min(1)
        return {"jumps": j, "apex": self.sum_apex[idx] / denom, "flight_time": self.sum_flight[idx] / denom,
                "distance": self.sum_dist[idx] / denom, "peak_vel": self.peak_vel[idx]}


class EpisodeRecorder:
    """Per-episode metrics of the paper's Tables performance and metrics (numpy, any backend).

    Fed once per control step; an episode fails at its first |pitch| or |roll| over the limit (or a
    non-finite state) and is not counted after that. Jumps are flights of >= ``min_flight_s`` with
    every foot off the ground; a jump's distance is the CoM x from the previous landing (or the
    start) to its landing, set beside the command the reference had then."""

    def __init__(self, n, dt, offset, max_pitch_deg, max_roll_deg, min_flight_s=0.05, trace_env=0):
        self.n, self.dt, self.offset = n, float(dt), np.asarray(offset, dtype=np.float64)
        self.max_pitch, self.max_roll = np.radians(max_pitch_deg), np.radians(max_roll_deg)
        self.min_flight = float(min_flight_s)
        self.alive = np.ones(n, dtype=bool)
        self.steps = 0
        self.fell_at = np.full(n, -1)
        self.cols = {k: [] for k in ("pos_err", "foot_err", "vx", "vx_target", "speed")}
        self.air_prev = np.zeros(n, dtype=bool)
        self.air_t, self.take_z, self.max_z = np.zeros(n), np.zeros(n), np.zeros(n)
        self.jumps, self.apex_sum, self.flight_sum = np.zeros(n), np.zeros(n), np.zeros(n)
        self.last_land_x = None
        self.dist_cmd, self.dist_got = [], []
        self.trace_env = trace_env
        self.on_box = None   # (N,) reached the box top, once update() is given on_box (box jump)
        self.trace = {k: [] for k in ("t", "vx", "vx_target", "vz", "vz_target", "pos_err", "foot_err", "com_z",
                                      "com_z_target")}

    def update(self, base_quat, com, com_vel, slip_com, slip_vel, feet_base, foot_targets, feet_down, command,
               on_box=None):
        """on_box: (N,) every foot down on the box top (box jump); an episode that gets there and
        does not fall counts as a box landing."""
        from ..obs import quat_to_rpy

        a = lambda x: np.asarray(x, dtype=np.float64)  # noqa: E731
        base_quat, com, com_vel, slip_com, slip_vel = a(base_quat), a(com), a(com_vel), a(slip_com), a(slip_vel)
        feet_base, foot_targets, command = a(feet_base), a(foot_targets), a(command)
        if self.last_land_x is None:
            self.last_land_x = com[:, 0].copy()
        self.steps += 1
        roll, pitch, _ = quat_to_rpy(base_quat)
        fell = self.alive & ((np.abs(pitch) > self.max_pitch) | (np.abs(roll) > self.max_roll) |
                             ~np.isfinite(com).all(-1) | ~np.isfinite(base_quat).all(-1))
        self.fell_at[fell] = self.steps
        self.alive &= ~fell
        al = self.alive
        pe = np.linalg.norm(com[:, [0, 2]] - slip_com - self.offset, axis=-1)
        fe = np.linalg.norm(feet_base - foot_targets, axis=-1).mean(-1)
        c = self.cols
        c["pos_err"].append(np.where(al, pe, np.nan))
        c["foot_err"].append(np.where(al, fe, np.nan))
        c["vx"].append(np.where(al, com_vel[:, 0], np.nan))
        c["vx_target"].append(np.where(al, slip_vel[:, 0], np.nan))
        c["speed"].append(np.where(al, np.linalg.norm(com_vel, axis=-1), np.nan))
        if on_box is not None:
            seen = self.on_box if self.on_box is not None else np.zeros(self.n, dtype=bool)
            self.on_box = seen | (np.asarray(on_box, dtype=bool) & al)
        air = ~np.asarray(feet_down, dtype=bool).any(-1) & al
        took = air & ~self.air_prev
        self.take_z = np.where(took, com[:, 2], self.take_z)
        self.max_z = np.where(took, com[:, 2], np.maximum(self.max_z, com[:, 2]))
        self.air_t = np.where(air, self.air_t + self.dt, self.air_t)
        landed = ~air & self.air_prev & (self.air_t >= self.min_flight) & al
        self.jumps += landed
        self.apex_sum += np.where(landed, self.max_z - self.take_z, 0)
        self.flight_sum += np.where(landed, self.air_t, 0)
        for i in np.nonzero(landed)[0]:
            self.dist_cmd.append(float(command[i]))
            self.dist_got.append(float(com[i, 0] - self.last_land_x[i]))
        self.last_land_x = np.where(landed, com[:, 0], self.last_land_x)
        self.air_t = np.where(~air, 0, self.air_t)
        self.air_prev = air
        e, tr = self.trace_env, self.trace
        tr["t"].append(self.steps * self.dt)
        tr["vx"].append(com_vel[e, 0]); tr["vx_target"].append(slip_vel[e, 0])  # noqa: E702
        tr["vz"].append(com_vel[e, 2]); tr["vz_target"].append(slip_vel[e, 1])  # noqa: E702
        tr["pos_err"].append(pe[e] if al[e] else np.nan); tr["foot_err"].append(fe[e] if al[e] else np.nan)  # noqa: E702
        tr["com_z"].append(com[e, 2]); tr["com_z_target"].append(slip_com[e, 1] + self.offset[e, 1])  # noqa: E702

    def results(self):
        c = {k: np.array(v) for k, v in self.cols.items()}
        with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            mean_vx, mean_vt = np.nanmean(c["vx"], 0), np.nanmean(c["vx_target"], 0)
            vel_err = 100.0 * (mean_vx - mean_vt) / np.abs(mean_vt)
            j = np.maximum(self.jumps, 1)
            out = {
                "success": (self.fell_at < 0).astype(float),
                "episode_s": np.where(self.fell_at < 0, self.steps, self.fell_at) * self.dt,
                "jumps": self.jumps.copy(),
                "jump_height": np.where(self.jumps > 0, self.apex_sum / j, np.nan),
                "flight_time": np.where(self.jumps > 0, self.flight_sum / j, np.nan),
                "peak_velocity": np.nanmax(c["speed"], 0),
                "body_pos_err_mean": np.nanmean(c["pos_err"], 0), "body_pos_err_max": np.nanmax(c["pos_err"], 0),
                "foot_err_mean": np.nanmean(c["foot_err"], 0), "foot_err_max": np.nanmax(c["foot_err"], 0),
                "vel_track_err_pct": vel_err,
            }
        if self.on_box is not None:
            out["box_landed"] = (self.on_box & (self.fell_at < 0)).astype(float)
        out["jump_distance_commanded"] = np.array(self.dist_cmd)
        out["jump_distance_achieved"] = np.array(self.dist_got)
        return out


def env_recorder(env, n=None):
    """An EpisodeRecorder over the first ``n`` (default all) worlds of a training env, with the
    env's body offset from the SLIP reference (set at each world's reset)."""
    n = env.num_envs if n is None else n
    term = env.cfg.termination
    return EpisodeRecorder(n, env.dt, env.slip_offset[:n].cpu().numpy(), term.max_pitch_deg, term.max_roll_deg)


def record_env_step(rec, env):
    """Feed one control step of a training env (its first ``rec.n`` worlds) to ``rec``."""
    n, t = rec.n, env.targets
    c = lambda x: x[:n].detach().cpu().numpy()  # noqa: E731
    top = on_box(env.contact, env.feet_world[..., 0], env.cfg.terrain)
    rec.update(c(env.base_quat), c(env.com_pos), c(env.com_vel), c(t.com_pos), c(t.com_vel), c(env.feet_base),
               c(env.ff.foot_targets(t)), c(env.contact), c(env.ff.gen.command), on_box=None if top is None else c(top))


class RewardByState:
    """The per-step reward per SLIP state (play.py): the share of steps in each state, each weighted
    term's mean, the total before clipping and the share of steps whose total was negative, which
    ``rewards.only_positive_rewards`` clips to 0 (on those steps a better tracking earns nothing)."""

    def __init__(self, names):
        self.names = list(names)
        self.count, self.sums, self.negative = {}, {}, {}

    def update(self, state, terms):
        state, terms = np.asarray(state).astype(int), np.asarray(terms, dtype=np.float64)
        total = terms.sum(-1)
        for s in np.unique(state):
            m = state == s
            self.count[s] = self.count.get(s, 0) + int(m.sum())
            self.sums[s] = self.sums.get(s, 0.0) + terms[m].sum(0)
            self.negative[s] = self.negative.get(s, 0) + int((total[m] < 0).sum())

    def table(self):
        n = max(1, sum(self.count.values()))
        lines = ["| SLIP state | share of steps | " + " | ".join(self.names) + " | total | total < 0 |",
                 "|---" * (len(self.names) + 4) + "|"]
        for s in sorted(self.count):
            mean = self.sums[s] / self.count[s]
            lines.append(f"| {s} | {self.count[s] / n:.2f} | " + " | ".join(f"{v:+.2f}" for v in mean)
                         + f" | {mean.sum():+.2f} | {self.negative[s] / self.count[s]:.2f} |")
        total = sum(self.sums.values()) / n
        lines.append("| all | 1.00 | " + " | ".join(f"{v:+.2f}" for v in total)
                     + f" | {total.sum():+.2f} | {sum(self.negative.values()) / n:.2f} |")
        return "\n".join(lines)
