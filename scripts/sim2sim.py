"""Run a deploy bundle in plain MuJoCo through the deploy runtime and print the paper's metrics.

    python scripts/sim2sim.py --task go2_jump                     # the shipped bundle deploy/policies/go2_jump
    python scripts/sim2sim.py --task x02_jump --bundle logs/x02_jump/RUN/exported --episodes 200
    python scripts/sim2sim.py --task go2_jump --no_domain_rand --json out.json

Physics at 1 kHz (float64, PD inside), policy at 100 Hz, 10 s episodes, domain randomization on
unless --no_domain_rand. Exit code 2 with a one-line reason when the bundle does not fit the robot.
"""
import json
import os
import sys

from legged_srl.cli import ArgumentParser, positive, writable_file
from legged_srl.envs import task_registry


def main(argv=None):
    from deploy import POLICIES_DIR

    p = ArgumentParser(description="Run a deploy bundle in plain MuJoCo and print the metrics table.")
    p.add_argument("--task", default="x02_jump", help=f"task name: {', '.join(task_registry.names())}")
    p.add_argument("--bundle", help="bundle folder (policy.onnx + deploy.yaml); default deploy/policies/<task>")
    p.add_argument("--episodes", type=positive(int), default=10)
    p.add_argument("--seconds", type=positive(float), default=10.0)
    p.add_argument("--no_domain_rand", action="store_true")
    p.add_argument("--seed", type=positive(int, zero=True), default=0)
    p.add_argument("--physics_dt", type=positive(float), default=0.001,
                   help="physics step (s); 0.001 = PD at 1 kHz as on the robot, 0.005 = the training step")
    p.add_argument("--obs_noise", type=positive(float, zero=True), default=0.0, metavar="LEVEL",
                   help="add the training's observation noise times LEVEL (1: as in training; default 0, as a "
                        "robot's runtime)")
    p.add_argument("--json", help="write per-episode metrics and the summary here")
    args = p.parse_args(argv)
    env_cfg, _ = task_registry.get_cfgs(args.task, p)
    if args.json:
        writable_file(args.json, p, "--json")
    bundle = args.bundle or os.path.join(POLICIES_DIR, args.task)

    from legged_srl.eval.metrics import summarize, table
    from legged_srl.eval.sim2sim import open_runtime, run_sim2sim

    try:   # BundleError: a bundle that does not fit the robot; ValueError: a physics step that does not fit
        runtime = open_runtime(bundle, env_cfg, args.episodes, args.seed)
        runtime.obs_noise_level = args.obs_noise
        if runtime.meta["task"] != args.task:
            print(f"note: bundle was trained on {runtime.meta['task']!r}, running it on {args.task!r}")
        m, _ = run_sim2sim(runtime, env_cfg, args.episodes, args.seconds, not args.no_domain_rand, args.seed,
                           physics_dt=args.physics_dt)
    except ValueError as e:
        p.error(str(e))
    s = summarize(m)
    dr = "off" if args.no_domain_rand else "on"
    noise = f", obs noise x{args.obs_noise:g}" if args.obs_noise else ""
    print(table(s, f"{args.task}: {args.episodes} episodes x {args.seconds:g} s, plain MuJoCo "
                   f"{round(1.0 / args.physics_dt)} Hz, DR {dr}{noise}"))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"task": args.task, "bundle": bundle, "domain_rand": not args.no_domain_rand,
                       "obs_noise": args.obs_noise, "summary": s,
                       "episodes": {k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in m.items()
                                    if not isinstance(v, dict)}}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
