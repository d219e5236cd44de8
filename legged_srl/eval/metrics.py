"""The paper's Tables performance and metrics, measured per episode (numpy, any backend), and the
table they print as. Jumps are counted by ``legged_srl.contact.JumpTracker``, as in the env."""
import math
import warnings

import numpy as np

from ..contact import JumpTracker
from ..math import Arrays, quat_to_rpy
from ..slip.fsm import FLIGHT


class EpisodeRecorder:
    """Per-episode metrics. Fed once per control step; an episode falls at its first |pitch| or
    |roll| over the limit (or a non-finite state) and is not counted after that ("survival": no fall).
    A jump's distance is set beside the command the reference had then.

    "success" counts trials as the paper does: a trial is one commanded jump, from the reference's
    take-off (its entry into state 2, flight) to the next one; it succeeds when the robot lands a jump
    in it and has not fallen by its end. Jumps commanded after a fall fail; the last trial counts
    only once the robot landed or fell in it (the episode may end before its landing). A robot that
    stands scores 0."""

    def __init__(self, n, dt, offset, max_pitch_deg, max_roll_deg, trace_env=0):
        self.n, self.dt, self.offset = n, float(dt), np.asarray(offset, dtype=np.float64)
        self.max_pitch, self.max_roll = np.radians(max_pitch_deg), np.radians(max_roll_deg)
        self.alive = np.ones(n, dtype=bool)
        self.steps = 0
        self.fell_at = np.full(n, -1)
        self.cols = {k: [] for k in ("pos_err", "foot_err", "vx", "vx_target", "speed")}
        self.jump = None   # a JumpTracker from the first update (the CoM's start)
        self.dist_cmd, self.dist_got = [], []
        self.trace_env = trace_env
        self.trials, self.trials_ok = np.zeros(n), np.zeros(n)
        self.trial_open, self.trial_landed = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        self.ref_flight = None   # (N,) the reference was in flight at the last step
        self.on_box = None   # (N,) reached the box top, once update() is given on_box (box jump)
        self.trace = {k: [] for k in ("t", "vx", "vx_target", "vz", "vz_target", "pos_err", "foot_err", "com_z",
                                      "com_z_target")}

    def update(self, base_quat, com, com_vel, slip_com, slip_vel, feet_base, foot_targets, feet_down, command,
               ref_state, on_box=None, fell=None):
        """ref_state: (N,) the reference's state (``SlipTargets.state``; 2 is flight); on_box: (N,)
        every foot down on the box top (box jump); an episode that gets there and does not fall
        counts as a box landing; fell: (N,) worlds that fell in this step by the caller's account (a
        training env resets them within the step: the state given is already their next episode's)."""
        a = lambda x: np.asarray(x, dtype=np.float64)  # noqa: E731
        base_quat, com, com_vel, slip_com, slip_vel = a(base_quat), a(com), a(com_vel), a(slip_com), a(slip_vel)
        feet_base, foot_targets, command = a(feet_base), a(foot_targets), a(command)
        if self.jump is None:
            self.jump = JumpTracker(self.n, Arrays("numpy"))
            self.jump.reset(np.ones(self.n, dtype=bool), com[:, 0])
        self.steps += 1
        roll, pitch, _ = quat_to_rpy(base_quat)
        reported = np.zeros(self.n, dtype=bool) if fell is None else np.asarray(fell, dtype=bool)
        fell = self.alive & ((np.abs(pitch) > self.max_pitch) | (np.abs(roll) > self.max_roll) |
                             ~np.isfinite(com).all(-1) | ~np.isfinite(base_quat).all(-1) | reported)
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
        landed, distance = self.jump.update(air, com, com_vel, self.dt, alive=al)
        self._trials(np.asarray(ref_state) == FLIGHT, landed)
        for i in np.nonzero(landed)[0]:
            self.dist_cmd.append(float(command[i]))
            self.dist_got.append(float(distance[i]))
        e, tr = self.trace_env, self.trace
        tr["t"].append(self.steps * self.dt)
        tr["vx"].append(com_vel[e, 0]); tr["vx_target"].append(slip_vel[e, 0])  # noqa: E702
        tr["vz"].append(com_vel[e, 2]); tr["vz_target"].append(slip_vel[e, 1])  # noqa: E702
        tr["pos_err"].append(pe[e] if al[e] else np.nan); tr["foot_err"].append(fe[e] if al[e] else np.nan)  # noqa: E702
        tr["com_z"].append(com[e, 2]); tr["com_z_target"].append(slip_com[e, 1] + self.offset[e, 1])  # noqa: E702

    def _trials(self, ref_flight, landed):
        commanded = ref_flight & ~(self.ref_flight if self.ref_flight is not None else ref_flight)
        self.ref_flight = ref_flight
        self.trial_landed |= landed & self.trial_open
        ends = commanded & self.trial_open   # the next jump is commanded: the open trial ends
        self.trials += ends
        self.trials_ok += ends & self.trial_landed & self.alive
        self.trial_open |= commanded
        self.trial_landed &= ~commanded

    def trial_counts(self):
        """(trials, successful trials) per episode so far, the open trial counted once it is decided."""
        decided = self.trial_open & (self.trial_landed | ~self.alive)
        return self.trials + decided, self.trials_ok + (decided & self.trial_landed & self.alive)

    def results(self):
        c = {k: np.array(v) for k, v in self.cols.items()}
        trials, ok = self.trial_counts()
        with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            mean_vx, mean_vt = np.nanmean(c["vx"], 0), np.nanmean(c["vx_target"], 0)
            vel_err = 100.0 * (mean_vx - mean_vt) / np.abs(mean_vt)
            jumps = self.jump.summary()
            out = {
                "success": np.where(trials > 0, ok / np.maximum(trials, 1), np.nan),
                "trials": trials, "trials_ok": ok,
                "survival": (self.fell_at < 0).astype(float),
                "episode_s": np.where(self.fell_at < 0, self.steps, self.fell_at) * self.dt,
                "jumps": jumps["jumps"].copy(),
                "jump_height": np.where(jumps["jumps"] > 0, jumps["apex"], np.nan),
                "flight_time": np.where(jumps["jumps"] > 0, jumps["flight_time"], np.nan),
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
    top = env.feet_on_box()
    rec.update(c(env.base_quat), c(env.com_pos), c(env.com_vel), c(t.com_pos), c(t.com_vel), c(env.feet_base),
               c(env.ff.foot_targets(t)), c(env.contact), c(env.ff.gen.command), c(t.state),
               on_box=None if top is None else c(top), fell=c(env.reset_buf & ~env.time_out_buf))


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


METRIC_ROWS = [("success rate (trials: commanded jumps landed, no fall)", "success", "{:.3f}"),
               ("survival (episodes without a fall)", "survival", "{:.3f}"), ("jumps / episode", "jumps", "{:.2f}"),
               ("jump height (m)", "jump_height", "{:.3f}"), ("flight time (s)", "flight_time", "{:.3f}"),
               ("peak velocity (m/s)", "peak_velocity", "{:.3f}"),
               ("body-position error mean (m)", "body_pos_err_mean", "{:.3f}"),
               ("body-position error max (m)", "body_pos_err_max", "{:.3f}"),
               ("foot error mean (m)", "foot_err_mean", "{:.3f}"), ("foot error max (m)", "foot_err_max", "{:.3f}"),
               ("velocity tracking error (%)", "vel_track_err_pct", "{:+.1f}"),
               ("torque / limit, mean (hardest joint)", "torque_mean_frac", "{:.2f}"),
               ("steps at the torque limit (hardest joint)", "torque_at_limit", "{:.3f}"),
               ("jump distance commanded (m)", "jump_distance_commanded", "{:.3f}"),
               ("jump distance achieved (m)", "jump_distance_achieved", "{:.3f}"),
               ("jump distance error, absolute (m)", "jump_distance_abs_err", "{:.3f}"),
               ("box landing rate (box jump)", "box_landed", "{:.3f}")]


def summarize(metrics):
    out = {}
    for _, key, _ in METRIC_ROWS:
        if key not in metrics:   # box landing (box task only) and the per-jump distance error (below)
            continue
        v = np.asarray(metrics[key], dtype=np.float64)
        out[key] = float(np.nanmean(v)) if np.isfinite(v).any() else float("nan")
    trials = float(np.sum(metrics["trials"]))   # pooled over episodes: each trial weighs the same
    out["success"] = float(np.sum(metrics["trials_ok"]) / trials) if trials else float("nan")
    out["trials"] = trials
    got, cmd = np.asarray(metrics["jump_distance_achieved"]), np.asarray(metrics["jump_distance_commanded"])
    out["jump_distance_achieved"] = float(got.mean()) if len(got) else float("nan")
    out["jump_distance_commanded"] = float(cmd.mean()) if len(cmd) else float("nan")
    out["jump_distance_abs_err"] = float(np.abs(got - cmd).mean()) if len(got) else float("nan")
    if "torque_per_joint" in metrics:
        out["torque_per_joint"] = metrics["torque_per_joint"]
    return out


def table(summary, title):
    lines = [f"| {title} | value |", "|---|---|"]
    for label, key, fmt in METRIC_ROWS:
        if key not in summary:
            continue
        v = summary[key]
        lines.append(f"| {label} | {fmt.format(v) if math.isfinite(v) else 'n/a'} |")
    return "\n".join(lines)
