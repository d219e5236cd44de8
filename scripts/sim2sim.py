"""Run a deploy bundle in plain MuJoCo through the deploy runtime and print the paper's metrics.

    python scripts/sim2sim.py --task go2_jump                     # the shipped bundle deploy/policies/go2_jump
    python scripts/sim2sim.py --task x02_jump --bundle logs/x02_jump/RUN/exported --episodes 200
    python scripts/sim2sim.py --task go2_jump --no_domain_rand --json out.json
    python scripts/sim2sim.py --task go2_jump --joint_damping 2.0 --latency_ms 10   # conditions outside training
    python scripts/sim2sim.py --task go2_jump --robustness --episodes 50   # nominal, damping, friction, 10 and 20 ms: one table
    python scripts/sim2sim.py --task go2_jump --slip_only --episodes 200   # the SLIP controller alone, no policy
    python scripts/sim2sim.py --task x02_jump --slip_only --cfg slip.placement_gain=0.2   # ... with a controller value changed

Physics at 1 kHz (float64, PD inside), policy at 100 Hz, 10 s episodes, domain randomization on
unless --no_domain_rand. Exit code 2 with a one-line reason when the bundle does not fit the robot.
"""
import argparse
import json
import math
import os
import sys
import tempfile

from legged_srl.cli import ArgumentParser, add_cfg_arg, apply_overrides, positive, writable_file
from legged_srl.envs import task_registry


def per_joint(text):
    """A joint parameter: a number >= 0 (absolute) or xS (S times the model's own)."""
    scaled = text.startswith("x")
    try:
        v = float(text[1:] if scaled else text)
    except ValueError:
        v = float("nan")
    if not v >= 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r}: expected a number >= 0 or xS (S times the model's value), e.g. 2.0 or x5")
    return f"x{v:g}" if scaled else v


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
    p.add_argument("--slip_only", action="store_true",
                   help="the SLIP-based controller alone (k_b = 0, no policy): the task's, or --bundle's feedforward")
    p.add_argument("--json", help="write per-episode metrics and the summary here")
    p.add_argument("--model", metavar="MJCF", help="run on another MJCF of the robot (your own description): joints J or "
                   "J_joint by the bundle's names, its actuators replaced by the bundle's PD, feet and sensors added "
                   "where it has none")
    add_cfg_arg(p, help="with --slip_only: override a task config value for the controller and the simulation, as in "
                        "train.py (e.g. slip.placement_gain=0.2 or domain_rand.kd_scale=[1,1]); a trained bundle "
                        "carries its own controller")
    stress = p.add_argument_group("conditions outside training (on top of the DR, which they need on)")
    stress.add_argument("--robustness", action="store_true",
                        help="run as trained and under joint damping 2.0, friction loss 0.3, 10 and 20 ms of latency, "
                             "one at a time: one table")
    stress.add_argument("--joint_damping", type=per_joint, metavar="V|xS", help="joint damping, N m s/rad")
    stress.add_argument("--joint_frictionloss", type=per_joint, metavar="V|xS", help="joint dry friction, N m")
    stress.add_argument("--joint_armature", type=per_joint, metavar="V|xS", help="rotor armature, kg m^2")
    stress.add_argument("--latency_ms", type=positive(float, zero=True), help="action latency, a multiple of the control step")
    stress.add_argument("--push_vel", type=positive(float, zero=True), help="push speed up to this, m/s")
    stress.add_argument("--push_interval", type=positive(float), metavar="S", help="a push every S seconds")
    stress.add_argument("--ground_friction", type=positive(float), help="ground friction coefficient")
    stress.add_argument("--mass_scale", type=positive(float), help="trunk mass times this")
    stress.add_argument("--joint_noise", type=positive(float, zero=True), default=0.0, metavar="RAD",
                        help="uniform noise of this half-width on each joint encoder reading")
    args = p.parse_args(argv)
    from legged_srl.eval.sim2sim import Conditions

    conditions = Conditions(args.joint_damping, args.joint_frictionloss, args.joint_armature, args.latency_ms,
                            args.push_vel, args.push_interval, args.ground_friction, args.mass_scale, args.joint_noise)
    if args.no_domain_rand and (conditions.title() or args.robustness):
        what = conditions.title() or "--robustness"
        p.error(f"{what}: these set rows of the domain randomization; drop --no_domain_rand")
    if args.robustness and conditions.title():
        p.error(f"--robustness runs its own conditions; drop {conditions.title()}")
    env_cfg, train_cfg = task_registry.get_cfgs(args.task, p)
    if args.cfg and not (args.slip_only and not args.bundle):
        p.error("--cfg needs --slip_only without --bundle: a trained bundle runs the controller it was exported with")
    apply_overrides(env_cfg, train_cfg, args.cfg, p)
    if args.json:
        writable_file(args.json, p, "--json")
    bundle = args.bundle or os.path.join(POLICIES_DIR, args.task)

    from legged_srl.eval.metrics import summarize, table
    from legged_srl.eval.sim2sim import ROBUSTNESS_CONDITIONS, open_runtime, run_sim2sim

    def rollout(conditions, note=False):
        runtime = open_runtime(bundle, env_cfg, args.episodes, args.seed)
        if args.slip_only:
            runtime.k_b = 0 * runtime.k_b
        runtime.obs_noise_level = args.obs_noise
        if note and runtime.meta["task"] != args.task:
            print(f"note: bundle was trained on {runtime.meta['task']!r}, running it on {args.task!r}")
        return run_sim2sim(runtime, env_cfg, args.episodes, args.seconds, not args.no_domain_rand, args.seed,
                           physics_dt=args.physics_dt, conditions=conditions, model_path=args.model)[0]

    # what runs, for the table's title: the model, the controller alone and its overrides, observation noise
    setup = f", model {args.model}" if args.model else ""
    setup += ", SLIP controller alone (k_b = 0)" if args.slip_only else ""
    setup += "".join(f", {item}" for item in args.cfg)
    obs = f", obs noise x{args.obs_noise:g}" if args.obs_noise else ""
    try:   # BundleError: a bundle that does not fit the robot; ValueError: a physics step that does not fit
        if args.slip_only and not args.bundle:   # this version's controller: a bundle of the task's config
            from legged_srl.eval.table import zero_policy_bundle

            bundle = zero_policy_bundle(args.task, tempfile.mkdtemp(prefix="slip_only_"), cfgs=(env_cfg, train_cfg))
        if args.robustness:
            return robustness(args, bundle, setup + ", DR on" + obs, [(name, summarize(rollout(c, note=not k)))
                                             for k, (name, c) in enumerate(ROBUSTNESS_CONDITIONS)])
        m = rollout(conditions, note=True)
    except ValueError as e:
        p.error(str(e))
    s = summarize(m)
    dr = "off" if args.no_domain_rand else "on"
    noise = obs + (f", {conditions.title()}" if conditions.title() else "")
    print(table(s, f"{args.task}: {args.episodes} episodes x {args.seconds:g} s ({s['trials']:.0f} trials), plain MuJoCo "
                   f"{round(1.0 / args.physics_dt)} Hz{setup}, DR {dr}{noise}"))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"task": args.task, "bundle": bundle, "domain_rand": not args.no_domain_rand,
                       "obs_noise": args.obs_noise, "conditions": vars(conditions), "model": args.model, "cfg": args.cfg,
                       "summary": s,
                       "episodes": {k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in m.items()
                                    if not isinstance(v, dict)}}, f, indent=1)
    return 0


def robustness(args, bundle, setup, rows):
    """Print (and write with --json) the --robustness table: one row per condition; setup: the title's
    account of what runs (main's, as for the one-condition table)."""
    cols = [("success", "success", "{:.3f}"), ("survival", "survival", "{:.3f}"), ("jumps / episode", "jumps", "{:.2f}"),
            ("jump height (m)", "jump_height", "{:.3f}"), ("distance per jump (m)", "jump_distance_achieved", "{:.3f}"),
            ("velocity error (%)", "vel_track_err_pct", "{:+.1f}"), ("steps at the torque limit", "torque_at_limit", "{:.3f}")]
    print(f"{args.task}: {args.episodes} episodes x {args.seconds:g} s per condition, plain MuJoCo "
          f"{round(1.0 / args.physics_dt)} Hz{setup}; command {rows[0][1]['jump_distance_commanded']:.3f} m per jump")
    print("| condition | " + " | ".join(c[0] for c in cols) + " |")
    print("|---" * (len(cols) + 1) + "|")
    for name, s in rows:
        print(f"| {name} | " + " | ".join(fmt.format(s[key]) if math.isfinite(s[key]) else "n/a" for _, key, fmt in cols) + " |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"task": args.task, "bundle": bundle, "cfg": args.cfg, "episodes": args.episodes,
                       "robustness": {name: {k: v for k, v in s.items() if not isinstance(v, (dict, list))}
                                      for name, s in rows}}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
