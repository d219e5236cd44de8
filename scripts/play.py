"""Roll a trained policy out in the training simulator and export the deploy bundle.

    python scripts/play.py --task go2_jump                        # latest run, latest checkpoint
    python scripts/play.py --task go2_jump --load_run RUN --checkpoint 300 --bundle deploy/policies/go2_jump
    python scripts/play.py --task go2_jump --video                # + play/play.mp4 of world 0

The run is its config.yaml: the env it trained in, with the PD gains it trained with. Writes
policy.onnx (normalizer inside, metadata) and deploy.yaml to logs/<experiment>/<run>/exported/ (and
to --bundle when given), prints the jump metrics and the reward per SLIP state (each weighted term,
the total before clipping, how often it is < 0), and writes the figures of world 0 (velocity vs
target, body-position error, foot error; PNG) to logs/<experiment>/<run>/play/. --video renders
world 0 to play.mp4 there with MuJoCo's offscreen renderer (EGL on a GPU machine, OSMesa on a CPU
machine; MUJOCO_GL overrides).
"""
import os
import sys

from legged_srl import LOGS_DIR
from legged_srl.cli import ArgumentParser, add_cfg_arg, add_legged_gym_args, apply_overrides, device_of, positive, writable_dir
from legged_srl.envs import task_registry


def main(argv=None):
    p = ArgumentParser(description="Roll out a policy and export policy.onnx + deploy.yaml.")
    add_legged_gym_args(p)
    p.add_argument("--steps", type=positive(int), default=999,
                   help="control steps to roll out (999: one episode, before its time-out reset)")
    p.add_argument("--bundle", help="also write the bundle to this folder (e.g. deploy/policies/go2_jump)")
    p.add_argument("--no_domain_rand", action="store_true")
    p.add_argument("--video", action="store_true", help="render world 0 to <run>/play/play.mp4")
    add_cfg_arg(p, help="roll out under a task config value the run did not train with, as in train.py "
                    "(e.g. terrain.box_height=0.1); applied on top of the run's config")
    args = p.parse_args(argv)
    if args.video:
        from legged_srl.eval.video import choose_gl

        choose_gl()   # before mujoco is imported
    env_cfg, train_cfg = task_registry.get_cfgs(args.task, p)

    import torch

    from legged_srl.eval.figures import trace_plots
    from legged_srl.eval.metrics import RewardByState, env_recorder, record_env_step
    from legged_srl.eval.rollout import eval_env_cfg, make_eval_env
    from legged_srl.rl.checkpoints import check_checkpoint, find_checkpoint, load_run
    from legged_srl.rl.export import export_bundle
    from legged_srl.rl.runner import SrlRunner, rsl_rl_cfg

    try:
        device = device_of(args.device)
        log_root = os.path.join(LOGS_DIR, args.experiment_name or train_cfg.runner.experiment_name)
        path = find_checkpoint(log_root, args.load_run, args.checkpoint)
        check_checkpoint(path)
        run_dir = os.path.dirname(path)
        run = load_run(run_dir, args.task, env_cfg, train_cfg)
    except ValueError as e:
        p.error(str(e))
    eval_env_cfg(env_cfg, args.num_envs or 16, domain_rand=not args.no_domain_rand)
    apply_overrides(env_cfg, train_cfg, args.cfg, p)
    env = make_eval_env(args.task, env_cfg, run["model_facts"], args.sim, device, parser=p)
    if args.bundle:
        writable_dir(args.bundle, p, "--bundle")
    try:
        runner = SrlRunner(env, rsl_rl_cfg(train_cfg), log_dir=None, device=device)
        runner.load_checkpoint(path)
    except ValueError as e:
        p.error(str(e))
    policy = runner.get_inference_policy(device)
    play_dir = os.path.join(run_dir, "play")
    video = None
    if args.video:
        from legged_srl.eval.video import FRAME_EVERY, VideoError, VideoRecorder

        try:
            video = VideoRecorder(env.model, env_cfg.asset.base_body, fps=1.0 / (FRAME_EVERY * env.dt))
        except VideoError as e:
            p.error(str(e))
    rec = env_recorder(env, n=1)
    by_state = RewardByState(env.reward_weights)
    obs = env.get_observations()
    falls = 0
    with torch.inference_mode():
        for i in range(args.steps):
            obs, _, dones, extras = env.step(policy(obs))
            falls += int((dones & ~extras["time_outs"]).sum())
            record_env_step(rec, env)
            by_state.update(env.targets.state.cpu().numpy(), env.reward_terms.cpu().numpy())
            if video is not None and i % FRAME_EVERY == 0:
                video.add(env.sim.qpos[0].cpu().numpy())
    s = env.jump.summary()
    print(f"{args.task} ({path}): {env.num_envs} envs x {args.steps} steps, falls {falls}, "
          f"jumps/env {s['jumps'].mean():.1f}, apex {s['apex'].mean():.3f} m, flight {s['flight_time'].mean():.3f} s, "
          f"distance/jump {s['distance'].mean():.3f} m (command {tuple(env_cfg.commands.jump_distance)})")
    print("reward per step by SLIP state (weighted terms, total before clipping):\n" + by_state.table())
    files = trace_plots(play_dir, {f"world 0 ({type(env.sim).__name__})": rec.trace}, args.task)
    if video is not None:
        files.append(video.save(os.path.join(play_dir, "play.mp4")))
        video.close()
    print("wrote " + ", ".join(os.path.relpath(f) for f in files))
    for out in [os.path.join(run_dir, "exported")] + ([args.bundle] if args.bundle else []):
        export_bundle(runner.alg.get_policy(), env, args.task, out)
        print(f"bundle written: {out}/policy.onnx, {out}/deploy.yaml")
    return 0


if __name__ == "__main__":
    sys.exit(main())
