"""Run a deploy bundle in plain MuJoCo through the deploy runtime and print the paper's metrics.

    python scripts/sim2sim.py --task go2_jump                     # the shipped bundle deploy/policies/go2_jump
    python scripts/sim2sim.py --task x02_jump --bundle logs/x02_jump/RUN/exported --episodes 200
    python scripts/sim2sim.py --task go2_jump --no_domain_rand --json out.json
    python scripts/sim2sim.py --task x02_jump --attitude_servo ankle_pitch=2,0.05   # + an ankle servo on the trunk pitch in the push

Physics at 1 kHz (float64, PD inside), policy at 100 Hz, 10 s episodes, domain randomization on
unless --no_domain_rand. Exit code 2 with a one-line reason when the bundle does not fit the robot.
"""
import argparse
import json
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from legged_srl.utils.cli import ArgumentParser, positive  # noqa: E402
from legged_srl.utils.task_registry import task_registry  # noqa: E402


def servo_gain(text):
    """'JOINT=KP,KD' -> (JOINT, [KP, KD])."""
    try:
        joint, gains = text.split("=")
        kp, kd = (float(v) for v in gains.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected JOINT=KP,KD, e.g. ankle_pitch=2,0.05")
    return joint, [kp, kd]


def main(argv=None):
    p = ArgumentParser(description="Run a deploy bundle in plain MuJoCo and print the metrics table.")
    p.add_argument("--task", default="x02_jump")
    p.add_argument("--bundle", help="bundle folder (policy.onnx + deploy.yaml); default deploy/policies/<task>")
    p.add_argument("--episodes", type=positive(int), default=10)
    p.add_argument("--seconds", type=positive(float), default=10.0)
    p.add_argument("--no_domain_rand", action="store_true")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--physics_dt", type=positive(float), default=0.001,
                   help="physics step (s); 0.001 = PD at 1 kHz as on the robot, 0.005 = the training step")
    p.add_argument("--obs_noise", type=positive(float, zero=True), default=0.0, metavar="LEVEL",
                   help="add the training's observation noise times LEVEL (1: as in training; default 0, as a "
                        "robot's runtime)")
    p.add_argument("--hold_attitude", type=positive(float, zero=True), default=0.0, metavar="W",
                   help="diagnosis only: hold the trunk level with an outside PD torque of natural frequency W "
                        "rad/s (legged_srl/sim/assist.py), to see what the policy's own attitude control costs")
    p.add_argument("--attitude_servo", nargs="+", type=servo_gain, metavar="JOINT=KP,KD",
                   help="run the bundle with this ankle-strategy servo (kp * pitch + kd * pitch rate added to the "
                        "feedforward of joints matching JOINT in the push; control.attitude_servo) instead of its own")
    p.add_argument("--json", help="write per-episode metrics and the summary here")
    args = p.parse_args(argv)
    env_cfg, _ = task_registry.get_cfgs(args.task, p)
    bundle = args.bundle or os.path.join(ROOT, "deploy", "policies", args.task)

    from deploy.runtime import BundleError
    from legged_srl.utils.sim2sim import open_runtime, run_sim2sim, summarize, table

    try:
        runtime = open_runtime(bundle, env_cfg, args.episodes, args.seed)
    except BundleError as e:
        p.error(str(e))
    runtime.obs_noise_level = args.obs_noise
    if args.attitude_servo:
        from legged_srl.slip.feedforward import servo_gains

        gains = servo_gains(runtime.meta["joint_names"], dict(args.attitude_servo))
        unmatched = [j for j, _ in args.attitude_servo if not any(j in n for n in runtime.meta["joint_names"])]
        if unmatched:
            p.error(f"--attitude_servo: {unmatched} match no joint of the bundle ({', '.join(runtime.meta['joint_names'])})")
        runtime.servo = (np.asarray(gains, dtype=np.float64), list(env_cfg.control.attitude_servo_states))
    if runtime.meta.get("task") != args.task:
        print(f"note: bundle was trained on {runtime.meta.get('task')!r}, running it on {args.task!r}")
    m, _ = run_sim2sim(runtime, env_cfg, args.episodes, args.seconds, not args.no_domain_rand, args.seed,
                       physics_dt=args.physics_dt, hold_attitude=args.hold_attitude)
    s = summarize(m)
    dr = "off" if args.no_domain_rand else "on"
    hz = round(1.0 / args.physics_dt)
    noise = f", obs noise x{args.obs_noise:g}" if args.obs_noise else ""
    noise += f", trunk held level from outside (W {args.hold_attitude:g} rad/s)" if args.hold_attitude else ""
    noise += f", attitude servo {dict(args.attitude_servo)}" if args.attitude_servo else ""
    print(table(s, f"{args.task}: {args.episodes} episodes x {args.seconds:g} s, plain MuJoCo {hz} Hz, DR {dr}{noise}"))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"task": args.task, "bundle": bundle, "domain_rand": not args.no_domain_rand, "obs_noise": args.obs_noise,
                       "hold_attitude": args.hold_attitude, "attitude_servo": dict(args.attitude_servo or []),
                       "summary": s, "episodes": {k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in m.items()
                                                if not isinstance(v, dict)}},
                      f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
