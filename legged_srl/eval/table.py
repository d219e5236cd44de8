"""The paper's Table performance on our stack: baselines and ablations trained, then evaluated.

Each method is a set of train.py flags. "Training steps" are env steps until the paper's convergence
(the mean episode length stays above 950 and the reward is stable, ``curves.converged_iteration``) and
until the policy first makes 5 jumps per episode (``curves.jumping_iteration``), so that standing does
not pass for learning — per seed, mean and spread, through ``run_steps``; "success" is the share of
sim2sim trials (plain MuJoCo, DR on, 10 s episodes of the last checkpoint) that succeed as the paper
counts them: each commanded jump landed without a fall (``metrics.EpisodeRecorder``). SLIP-only is the feedforward with k_b = 0 (a zero policy, no learning): our stand-in for
the paper's SLIP-based MPC row, named as what it is. Beside the paper's two columns the table gives
the jumps per episode and the distance per jump of the same sim2sim trials: a policy that only stands
survives as well as one that jumps.
"""
import os
import subprocess
import sys

import numpy as np

from .. import ROOT_DIR
from ..rl.checkpoints import read_run_config
from .curves import EPISODE_LENGTH, JUMPS, MEAN_REWARD, converged_iteration, jumping_iteration, read_run, resume_chain

ROBOT_TASKS = {"go2": "go2_jump", "x02": "x02_jump"}

# name, key (run-name part), train.py flags (None: no training), paper (steps 1e6, success) per robot
METHODS = [
    ("SRL", "srl", [], {"x02": (5.7, 0.985), "go2": (1.1, 0.998)}),
    # legged_gym's clip at 0 for RL from scratch (the paper: RL-only has its own reward structure); on the
    # Go2's unclipped total it learns to fall (docs/experiments.md)
    ("RL-only (PPO, no SLIP feedforward)", "rlonly", ["--feedforward", "none", "--cfg", "rewards.only_positive_rewards=true"],
     {"x02": (7.2, 0.913), "go2": (3.8, 0.957)}),
    ("SLIP-only (k_b = 0, no learning; paper: SLIP-based MPC)", "sliponly", None,
     {"x02": (None, 0.680), "go2": (None, 0.752)}),
    ("w/o FSM (cosine oscillator)", "nofsm", ["--feedforward", "oscillator"], {"x02": (7.5, 0.803), "go2": (3.8, 0.886)}),
    ("w/o velocity reward", "novel", ["--disable_reward", "velocity"], {"x02": (6.2, 0.895), "go2": (1.6, 0.912)}),
]
METHOD_KEYS = [m[1] for m in METHODS]   # the rows, in table order (evaluate.py --methods)
MULTI_SEED = ("srl", "rlonly")   # >= 3 seeds for these (issue spec), one for each ablation


def method_seeds(key, seeds):
    """The seeds a method of the table is trained with: `seeds` for SRL and RL-only, one otherwise."""
    return range(seeds if key in MULTI_SEED else 1)


def run_name(key, seed):
    return f"perf_{key}_s{seed}"


def find_run(log_root, name):
    """The newest run dir whose name ends with _<name> and that holds a checkpoint, else None."""
    if not os.path.isdir(log_root):
        return None
    runs = sorted(d for d in os.listdir(log_root) if d.endswith("_" + name)
                  and any(f.startswith("model_") for f in os.listdir(os.path.join(log_root, d))))
    return os.path.join(log_root, runs[-1]) if runs else None


def train_many(task, jobs, max_iterations, num_envs, device, parallel, log=print):
    """Train jobs [(name, flags, seed)] with scripts/train.py, a clean process per run, up to
    ``parallel`` at once (one GPU runs several: each gets a share of it); RuntimeError naming the
    first that failed."""
    pending, running = list(jobs), []
    while pending or running:
        while pending and len(running) < max(1, parallel):
            name, flags, seed = pending.pop(0)
            log(f"training {task} {name} ({max_iterations or 'train.py default'} iterations) ...")
            cmd = train_cmd(task, name, flags, seed, max_iterations, num_envs, device)
            running.append((name, subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                                   env=run_env(device, parallel))))
        name, proc = running.pop(0)
        _, err = proc.communicate()
        if proc.returncode:
            for _, other in running:
                other.terminate()
            last = err.strip().splitlines()[-1] if err.strip() else f"exit {proc.returncode}"
            raise RuntimeError(f"training {name} failed: {last}")


def run_env(device, parallel):
    """The environment of one of ``parallel`` CPU runs at once: the cores split between them
    (OMP_NUM_THREADS, which torch and MujocoSim follow), as oversubscribed threads slow each run tenfold."""
    env = dict(os.environ)
    if parallel > 1 and str(device or "cpu") == "cpu" and "OMP_NUM_THREADS" not in env:
        env["OMP_NUM_THREADS"] = str(max(1, (os.cpu_count() or 1) // parallel))
    return env


def train_cmd(task, name, flags, seed, max_iterations, num_envs, device):
    cmd = [sys.executable, os.path.join(ROOT_DIR, "scripts", "train.py"), "--task", task, "--run_name", name,
           "--seed", str(seed), "--headless", *flags]
    if max_iterations:   # None: train.py's own (on the CPU scaled to its longer rollouts)
        cmd += ["--max_iterations", str(max_iterations)]
    if num_envs:
        cmd += ["--num_envs", str(num_envs)]
    if device:
        cmd += ["--device", device]
    return cmd


def _run(cmd, what):
    """Run a script; RuntimeError with its last stderr line (its one-line error) if it fails."""
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode:
        last = r.stderr.strip().splitlines()[-1] if r.stderr.strip() else f"exit {r.returncode}"
        raise RuntimeError(f"{what} failed: {last}")


def _steps_cfg(run_dir):
    """(envs x steps per iteration, iterations per episode) from the run's config.yaml; RuntimeError
    naming the run if it has none train.py wrote."""
    cfg = read_run_config(run_dir)
    try:
        env, per_env = cfg["env"], cfg["train"]["runner"]["num_steps_per_env"]
        episode = env["env"]["episode_length_s"] / env["control"]["control_dt"]
        return env["env"]["num_envs"] * per_env, int(np.ceil(episode / per_env))
    except (KeyError, TypeError, ZeroDivisionError):
        raise RuntimeError(f"{run_dir}: no config.yaml from train.py (env.env.num_envs, episode_length_s, "
                           "control.control_dt, train.runner.num_steps_per_env)") from None


def run_steps(run_dir):
    """(env steps until convergence, until the first 5-jump iteration — None: not reached —, env steps
    trained), from the run's log and those of the runs it was resumed from, read once.

    Each --resume sitting starts its episodes at random lengths while the runner counts them from 0,
    so its first episode's worth of iterations logs short episodes: those are left out of the criterion."""
    per_iter, warmup = _steps_cfg(run_dir)
    starts = []
    log = read_run(resume_chain(run_dir), (EPISODE_LENGTH, MEAN_REWARD, JUMPS), require=False, starts=starts)
    it, length = log[EPISODE_LENGTH]
    reward = dict(zip(*log[MEAN_REWARD]))   # logged with the episode length, at the same iterations
    resumed = [s for s in starts[1:] if s is not None]
    keep = [i for i, x in enumerate(it) if not any(s <= x < s + warmup for s in resumed)]
    first = converged_iteration([it[i] for i in keep], [length[i] for i in keep], [reward[it[i]] for i in keep])
    jumping = jumping_iteration(*log[JUMPS])
    steps = lambda i: None if i is None else (i + 1) * per_iter  # noqa: E731
    return steps(first), steps(jumping), (it[-1] + 1) * per_iter if it else 0


def zero_policy_bundle(task, out, device="cpu", cfgs=None):
    """A bundle whose policy always outputs 0: the SLIP feedforward alone (k_b = 0 in effect);
    cfgs: (env_cfg, train_cfg) to export instead of the task's own (not modified)."""
    import copy

    from ..envs import task_registry
    from ..rl.export import export_bundle
    from ..rl.runner import SrlRunner, rsl_rl_cfg

    env_cfg, train_cfg = copy.deepcopy(cfgs) if cfgs else task_registry.get_cfgs(task)
    env_cfg.env.num_envs = 1
    env = task_registry.make_env(task, env_cfg, sim_backend="mujoco", sim_device=device)
    runner = SrlRunner(env, rsl_rl_cfg(train_cfg), log_dir=None, device=device)
    export_bundle(runner.alg.get_policy(), env, task, out)   # a fresh actor outputs 0 (ResidualGaussian)
    return out


def sim2sim_summary(bundle, task, episodes, seed):
    """sim2sim's summary (success, jumps, jump_distance_achieved, ...) of ``episodes`` DR episodes."""
    from ..envs import task_registry
    from .metrics import summarize
    from .sim2sim import open_runtime, run_sim2sim

    env_cfg, _ = task_registry.get_cfgs(task)
    runtime = open_runtime(bundle, env_cfg, episodes, seed)
    metrics, _ = run_sim2sim(runtime, env_cfg, episodes, 10.0, True, seed)
    return summarize(metrics)


def export_run(task, run_dir, device, checkpoint=-1):
    """Export a run's checkpoint (-1: the last) with play.py, which applies the run's trained PD
    gains; return the bundle folder."""
    cmd = [sys.executable, os.path.join(ROOT_DIR, "scripts", "play.py"), "--task", task, "--experiment_name",
           os.path.basename(os.path.dirname(run_dir)), "--load_run", os.path.basename(run_dir),
           "--checkpoint", str(checkpoint), "--steps", "1"]
    if device:
        cmd += ["--device", device]
    _run(cmd, f"export of {run_dir}")
    return os.path.join(run_dir, "exported")


def mean_spread(values):
    v = [x for x in values if x is not None]
    if not v:
        return None, None
    return float(np.mean(v)), float(np.max(v) - np.min(v)) if len(v) > 1 else 0.0


def performance_table(log_root, robot, seeds, max_iterations, num_envs, episodes, device, log=print,
                      parallel=1, methods=None):
    """Train what is missing (runs named perf_<method>_s<seed>; ``parallel`` at once), evaluate,
    return (rows, markdown). ``methods``: the keys of the rows to make (default all, in table order)."""
    task = ROBOT_TASKS[robot]
    chosen = [m for m in METHODS if methods is None or m[1] in methods]
    missing = [(run_name(key, seed), flags, seed) for _, key, flags, _ in chosen if flags is not None
               for seed in method_seeds(key, seeds) if find_run(log_root, run_name(key, seed)) is None]
    train_many(task, missing, max_iterations, num_envs, device, parallel, log)
    rows = []
    for label, key, flags, paper in chosen:
        steps, jumping, trained, runs, summaries = [], [], [], [], []
        if flags is None:
            # beside the evaluations, not among the runs (where play.py would take it for the latest run)
            bundle = zero_policy_bundle(task, os.path.join(os.path.dirname(log_root), "eval", f"{task}_sliponly_bundle"))
            summaries.append(sim2sim_summary(bundle, task, episodes, 0))
        else:
            for seed in method_seeds(key, seeds):
                run = find_run(log_root, run_name(key, seed))
                log(f"using {run}")
                runs.append(run)
                reached, jumped, done = run_steps(run)
                steps.append(reached)
                jumping.append(jumped)
                trained.append(done)
                summaries.append(sim2sim_summary(export_run(task, run, device), task, episodes, seed))
        rows.append({"method": label, "key": key, "runs": runs, "training_steps": steps, "jumping_steps": jumping,
                     "trained_steps": trained,
                     "success": [s["success"] for s in summaries], "trials": [s["trials"] for s in summaries],
                     "survival": [s["survival"] for s in summaries],
                     "jumps_per_episode": [s["jumps"] for s in summaries],
                     "distance_per_jump": [s["jump_distance_achieved"] for s in summaries],
                     "paper_steps_M": paper[robot][0], "paper_success": paper[robot][1]})
    return rows, markdown(rows, robot, episodes)


def steps_cell(row, key):
    """A row's env steps to a criterion (M): mean ± half the spread over seeds, how many reached it."""
    values = row[key]
    if row["key"] == "sliponly":
        return "no training"
    mean, spread = mean_spread([None if s is None else s / 1e6 for s in values])
    if mean is None:
        return f"not reached in {max(row['trained_steps']) / 1e6:.1f}"
    n = len(values)
    if n == 1:
        return f"{mean:.1f}"
    return f"{mean:.1f} ± {spread / 2:.1f} ({sum(s is not None for s in values)}/{n} seeds)"


def markdown(rows, robot, episodes):
    fmt = lambda v, f: "n/a" if v is None else f.format(v)  # noqa: E731
    lines = [f"| {robot}: method | training steps (M): converged, ours | paper | to 5 jumps / episode, ours "
             f"| success ({episodes} sim2sim episodes, DR; per commanded jump), ours | paper | survival, ours "
             "| jumps / episode, ours | distance per jump (m), ours |",
             "|---" * 9 + "|"]
    for r in rows:
        c_mean, c_spread = mean_spread(r["success"])
        succ = f"{c_mean:.3f} ± {c_spread / 2:.3f}" if len(r["success"]) > 1 else fmt(c_mean, "{:.3f}")
        cells = [r["method"], steps_cell(r, "training_steps"), fmt(r["paper_steps_M"], "{:.1f}"),
                 steps_cell(r, "jumping_steps"), succ, f"{r['paper_success']:.3f}",
                 fmt(mean_spread(r["survival"])[0], "{:.3f}"), fmt(mean_spread(r["jumps_per_episode"])[0], "{:.1f}"),
                 fmt(mean_spread([d for d in r["distance_per_jump"] if np.isfinite(d)])[0], "{:+.2f}")]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
