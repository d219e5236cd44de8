"""Evaluate a policy: N episodes with domain randomization, on the training backend and in sim2sim
side by side; write JSON, a Markdown table and the paper's figures (PNG).

    python scripts/evaluate.py --task go2_jump --episodes 200            # the shipped bundle
    python scripts/evaluate.py --task x02_jump --load_run RUN --episodes 200 --out logs/eval/x02
    python scripts/evaluate.py --table performance --robot go2            # paper Table performance
    python scripts/evaluate.py --table performance --robot go2 --methods rlonly nofsm   # only those rows

With --table performance it trains what is missing (runs perf_<method>_s<seed> under
logs/<task>/; existing ones are reused), exports, evaluates in sim2sim and prints our numbers beside
the paper's (legged_srl/eval/table.py).

An episode lasts 10 s; the robot falls when it exceeds 30 deg pitch or roll ("survival": no fall). A
trial is one commanded jump, as in the paper; it succeeds when the robot lands a jump and has not
fallen by the next one ("success rate", legged_srl/eval/metrics.py). Jumps are flights with every foot
off the ground. The training backend runs the bundle's ONNX policy in the training env at the physics
step and with the feedforward and controller it trained with (its noisy observation; a world the env
resets on a fall counts as fallen); sim2sim runs it through the deploy runtime in plain MuJoCo at 1 kHz.
"""
import datetime
import json
import os
import sys

from legged_srl import LOGS_DIR
from legged_srl.cli import ArgumentParser, device_of, positive, writable_dir
from legged_srl.envs import task_registry
from legged_srl.eval.table import METHOD_KEYS

# Paper, Table performance (SRL success rates) and Table metrics (X02-lite, one cycle).
PAPER = {"x02": {"success": 0.985, "peak_velocity": 2.011, "jump_height": 0.127, "flight_time": 0.723},
         "go2": {"success": 0.998}}


def train_backend_cfg(task, meta, episodes, domain_rand):
    """The training env's config for a bundle's episodes (``legged_srl.eval.rollout``): its task at the
    physics step and with the feedforward and controller the policy trained with (the bundle's)."""
    from legged_srl.eval.rollout import eval_env_cfg

    cfg, _ = task_registry.get_cfgs(task)
    cfg.sim.dt = float(meta["sim_dt"])
    cfg.control.feedforward = meta["feedforward"]
    # the bundle's own controller, as the runtime runs it (a shipped bundle may predate the task's)
    for k, v in meta["slip"].items():
        setattr(cfg.slip, k, v)
    cfg.slip.whole_body_com = meta["slip_com_shift"] is not None
    cfg.slip.centroidal = meta.get("slip_centroidal_map") is not None
    for k, v in meta["ik"].items():
        setattr(cfg.ik, k, v)
    for k in ("force_feedforward", "stance_attitude_gain", "resync_touchdown", "offset_window"):
        setattr(cfg.control, k, meta.get(k))
    return eval_env_cfg(cfg, episodes, domain_rand)


def train_backend_episodes(task, meta, bundle, episodes, domain_rand, sim, device, seed):
    """The bundle's ONNX policy in the training env for one episode of ``episodes`` worlds, with the
    bundle's PD."""
    import numpy as np
    import onnxruntime as ort
    import torch

    from legged_srl.eval.metrics import env_recorder, record_env_step
    from legged_srl.eval.rollout import make_eval_env

    env = make_eval_env(task, train_backend_cfg(task, meta, episodes, domain_rand), meta, sim, device, seed)
    sess = ort.InferenceSession(os.path.join(bundle, "policy.onnx"), providers=["CPUExecutionProvider"])
    rec = env_recorder(env)
    obs = env.get_observations()
    for _ in range(env.max_episode_length - 1):   # the last step would time out and reset
        act = sess.run(None, {"obs": obs["policy"].cpu().numpy().astype(np.float32)})[0]
        obs, _, _, _ = env.step(torch.as_tensor(act, device=env.device))
        record_env_step(rec, env)
    return rec.results(), rec, type(env.sim).__name__, float(env.sim.model.opt.timestep)


def main(argv=None):
    p = ArgumentParser(description="Evaluate a policy on the training backend and in sim2sim.")
    p.add_argument("--task", default="go2_jump", help=f"task name: {', '.join(task_registry.names())}")
    p.add_argument("--bundle", help="bundle folder (default deploy/policies/<task>)")
    p.add_argument("--load_run", help="evaluate a training run instead: exports its checkpoint first")
    p.add_argument("--checkpoint", type=int, default=-1)
    p.add_argument("--episodes", type=positive(int), default=200,
                   help="10 s episodes per evaluation (about 6 commanded jumps, trials, each)")
    p.add_argument("--no_domain_rand", action="store_true")
    p.add_argument("--sim", choices=("auto", "warp", "mujoco"), default="auto", help="training backend")
    p.add_argument("--device")
    p.add_argument("--seed", type=positive(int, zero=True), default=0)
    p.add_argument("--out", help="output folder (default logs/eval/<task>_<date_time>)")
    p.add_argument("--table", choices=("performance",), help="reproduce a paper table instead")
    p.add_argument("--robot", choices=("go2", "x02"), default="go2", help="with --table")
    p.add_argument("--seeds", type=positive(int), default=3, help="with --table: seeds of SRL and RL-only")
    p.add_argument("--max_iterations", type=positive(int), help="with --table: PPO iterations per run (task default)")
    p.add_argument("--num_envs", type=positive(int), help="with --table: envs per training run")
    p.add_argument("--methods", nargs="+", choices=METHOD_KEYS, metavar="KEY",
                   help=f"with --table: only these rows ({', '.join(METHOD_KEYS)}; default all)")
    p.add_argument("--parallel", type=positive(int), default=1,
                   help="with --table: training runs at once (one GPU runs several side by side)")
    args = p.parse_args(argv)
    try:
        device = device_of(args.device)
    except ValueError as e:
        p.error(str(e))
    if args.table:
        return performance(p, args, device)
    env_cfg, train_cfg = task_registry.get_cfgs(args.task, p)

    from deploy import POLICIES_DIR
    from deploy.runtime import BundleError
    from legged_srl.eval.figures import trace_plots
    from legged_srl.eval.metrics import METRIC_ROWS, summarize
    from legged_srl.eval.sim2sim import open_runtime, run_sim2sim

    out = writable_dir(args.out or os.path.join(LOGS_DIR, "eval", f"{args.task}_{datetime.datetime.now():%Y-%m-%d_%H-%M-%S}"), p,
                       "--out" if args.out else "logs")
    bundle = args.bundle or os.path.join(POLICIES_DIR, args.task)
    if args.load_run:
        from legged_srl.eval.table import export_run

        try:
            bundle = export_run(args.task, os.path.join(LOGS_DIR, train_cfg.runner.experiment_name, args.load_run),
                                device, args.checkpoint)
        except RuntimeError as e:
            p.error(str(e))
    try:
        runtime = open_runtime(bundle, env_cfg, args.episodes, args.seed)
    except BundleError as e:
        p.error(str(e))
    meta = runtime.meta
    dr = not args.no_domain_rand
    m_train, rec_train, backend, train_dt = train_backend_episodes(args.task, meta, bundle, args.episodes, dr, args.sim,
                                                                 device, args.seed)
    m_s2s, rec_s2s = run_sim2sim(runtime, env_cfg, args.episodes, 10.0, dr, args.seed)
    s_train, s_s2s = summarize(m_train), summarize(m_s2s)
    paper = PAPER.get(meta["robot"].split("_")[0], {})
    head = f"{args.task}: {args.episodes} episodes x 10 s ({s_s2s['trials']:.0f} trials in sim2sim), DR {'on' if dr else 'off'}"
    lines = [f"| {head} | training backend ({backend}, {train_dt * 1e3:g} ms step) | sim2sim (MuJoCo 1 kHz) | paper |",
             "|---|---|---|---|"]
    nan = float("nan")
    for label, key, fmt in METRIC_ROWS:
        if key not in s_train and key not in s_s2s:
            continue
        f = lambda v: fmt.format(v) if v == v else "n/a"  # noqa: E731
        ref = paper.get(key)
        lines.append(f"| {label} | {f(s_train.get(key, nan))} | {f(s_s2s.get(key, nan))} | {'' if ref is None else ref} |")
    md = "\n".join(lines)
    print(md)
    with open(os.path.join(out, "eval.md"), "w") as fh:
        fh.write(md + "\n")
    with open(os.path.join(out, "eval.json"), "w") as fh:
        json.dump({"task": args.task, "bundle": bundle, "episodes": args.episodes, "domain_rand": dr,
                   "training_backend": {"sim": backend, "sim_dt": train_dt, "summary": s_train},
                   "sim2sim": {"summary": s_s2s}, "paper": paper}, fh, indent=1)
    files = trace_plots(out, {f"training ({backend})": rec_train.trace, "sim2sim": rec_s2s.trace}, args.task)
    print(f"wrote {out}/eval.json, eval.md, " + ", ".join(os.path.basename(f) for f in files))
    return 0


def performance(p, args, device):
    from legged_srl.eval.table import ROBOT_TASKS, performance_table

    task = ROBOT_TASKS[args.robot]
    _, train_cfg = task_registry.get_cfgs(task)
    out = writable_dir(args.out or os.path.join(LOGS_DIR, "eval", f"performance_{args.robot}_{datetime.datetime.now():%Y-%m-%d_%H-%M-%S}"),
                       p, "--out" if args.out else "logs")
    try:
        rows, md = performance_table(os.path.join(LOGS_DIR, train_cfg.runner.experiment_name), args.robot,
                                     args.seeds, args.max_iterations,
                                     args.num_envs, args.episodes, device, parallel=args.parallel, methods=args.methods)
    except RuntimeError as e:
        p.error(str(e))
    print(md)
    with open(os.path.join(out, "performance.md"), "w") as fh:
        fh.write(md + "\n")
    with open(os.path.join(out, "performance.json"), "w") as fh:
        json.dump({"robot": args.robot, "episodes": args.episodes, "rows": rows}, fh, indent=1)
    print(f"wrote {out}/performance.json, performance.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
