"""Train an SRL jumping policy with PPO (rsl-rl-lib).

    python scripts/train.py --task x02_jump                      # GPU (MuJoCo Warp) if present, else CPU
    python scripts/train.py --task go2_jump --num_envs 8 --max_iterations 2 --device cpu
    python scripts/train.py --task go2_jump --resume             # continue the latest run
    torchrun --nproc_per_node=2 scripts/train.py --task go2_jump # several GPUs (or ranks on the CPU: --device cpu)

Logs: logs/<experiment>/<date_time>_<run_name>/ with tensorboard events, model_<it>.pt
checkpoints and the resolved config (config.yaml). --resume continues a run with its config.yaml
whole, the command line on top. Ctrl-C (or SIGTERM) writes a checkpoint first.
"""
import datetime
import os
import signal
import sys
import time

from legged_srl import LOGS_DIR
from legged_srl.cli import ArgumentParser, add_cfg_arg, add_legged_gym_args, apply_overrides, device_of, positive, writable_dir
from legged_srl.envs import task_registry

CPU_NUM_ENVS = 64  # native MuJoCo on 2 cores: ~4k env steps/s
# steps per env of a CPU iteration: 64 x 24 samples per update are too few, PPO's noisy steps walk the
# Go2 away from its jumps (docs/experiments.md); iteration counts scale so the env steps stay the same
CPU_STEPS_PER_ENV = 96


def parse(argv):
    p = ArgumentParser(description="Train an SRL jumping policy with PPO.")
    add_legged_gym_args(p)
    p.add_argument("--preset", choices=("default", "paper"),
                   help="PPO preset of a new run: default (thousands of envs, tuned for one GPU) or paper (its tables, 32 envs)")
    p.add_argument("--feedforward", choices=("slip", "oscillator", "none"),
                   help="a_ff source: slip (SRL), oscillator (w/o FSM ablation), none (RL-only PPO baseline)")
    p.add_argument("--disable_reward", action="append", default=[], metavar="NAME",
                   help="switch a reward term off by name, its weights to 0 (velocity: the w/o velocity reward ablation)")
    p.add_argument("--no_domain_rand", action="store_true", help="switch domain randomization off")
    p.add_argument("--init_from", metavar="BUNDLE",
                   help="start the actor from a deploy bundle's policy (e.g. deploy/policies/x02_jump) to fine-tune it; "
                        "the critic starts fresh; the exploration std is the bundle's where it carries one, else "
                        "policy.init_noise_std")
    p.add_argument("--critic_warmup", type=positive(int, zero=True), default=100, metavar="N",
                   help="with --init_from: the first N PPO updates train the fresh critic alone (the actor put back after "
                        "each), at a fixed learning rate of 1e-3; then the run's schedule applies (the adaptive one "
                        "from its 1e-5 floor); --resume of a run cut short during the warm-up finishes it")
    add_cfg_arg(p, help="override a task or PPO config value, e.g. rewards.late_stage_iteration=100 or policy.init_noise_std=0.2 (YAML value); "
                    "one entry of a mapping: rewards.weights.velocity=[4,4] ([early, late] weights)")
    return p, p.parse_args(argv)


def main(argv=None):
    parser, args = parse(argv)
    env_cfg, train_cfg = task_registry.get_cfgs(args.task, parser)

    import torch

    from legged_srl.rl.checkpoints import check_checkpoint, find_checkpoint, load_run, write_run_config
    from legged_srl.rl.presets import apply_preset
    from legged_srl.rl.runner import SrlRunner, rsl_rl_cfg
    from legged_srl.sim.model import model_facts

    world = int(os.getenv("WORLD_SIZE", "1"))
    rank = int(os.getenv("LOCAL_RANK", "0"))
    if args.resume and args.init_from:
        parser.error("--resume and --init_from: give one (a checkpoint to continue, or a bundle to start from)")
    if args.resume and args.preset:
        parser.error("--preset sets up a new run; a resumed run keeps its own (its config.yaml)")
    if not args.resume and (args.load_run != "-1" or args.checkpoint != -1):
        parser.error("--load_run/--checkpoint pick the checkpoint to continue: add --resume "
                     "(or --init_from BUNDLE to start from an exported policy)")
    cpu_defaults = False
    try:
        device = device_of(args.device)
        if world > 1 and device != "cpu":
            device = f"cuda:{rank}"   # torchrun: one GPU per rank (on the CPU: ranks over gloo)
        resume_path = None
        if args.resume:   # the run's config whole; the command line below goes on top
            log_root = os.path.join(LOGS_DIR, args.experiment_name or train_cfg.runner.experiment_name)
            resume_path = find_checkpoint(log_root, args.load_run, args.checkpoint)
            check_checkpoint(resume_path)
            load_run(os.path.dirname(resume_path), args.task, env_cfg, train_cfg)
        else:
            apply_preset(env_cfg, train_cfg, args.preset or "default")
            if device == "cpu" and not args.num_envs and (args.preset or "default") == "default":
                env_cfg.env.num_envs = CPU_NUM_ENVS
                scale = train_cfg.runner.num_steps_per_env / CPU_STEPS_PER_ENV
                train_cfg.runner.num_steps_per_env = CPU_STEPS_PER_ENV
                train_cfg.runner.max_iterations = max(1, round(train_cfg.runner.max_iterations * scale))
                env_cfg.rewards.late_stage_iteration = round(env_cfg.rewards.late_stage_iteration * scale)
                cpu_defaults = True
    except ValueError as e:
        parser.error(str(e))
    if args.num_envs:
        env_cfg.env.num_envs = args.num_envs
    if args.seed is not None:
        train_cfg.seed = args.seed
    if args.max_iterations:
        train_cfg.runner.max_iterations = args.max_iterations
    if args.experiment_name:
        train_cfg.runner.experiment_name = args.experiment_name
    if args.run_name:
        train_cfg.runner.run_name = args.run_name
    if args.feedforward:
        env_cfg.control.feedforward = args.feedforward
    for name in args.disable_reward:
        if name not in env_cfg.rewards.weights:
            parser.error(f"--disable_reward {name!r}: reward terms are {', '.join(env_cfg.rewards.weights)}")
        env_cfg.rewards.weights = {**env_cfg.rewards.weights, name: (0.0, 0.0)}
    if args.no_domain_rand:
        env_cfg.domain_rand.enabled = False
    apply_overrides(env_cfg, train_cfg, args.cfg, parser)
    if cpu_defaults:
        r = train_cfg.runner
        print(f"CPU run: {env_cfg.env.num_envs} envs x {r.num_steps_per_env} steps per iteration, {r.max_iterations} "
              "iterations (the GPU default is thousands of envs; --num_envs to change)")
    torch.manual_seed(train_cfg.seed + rank)

    log_root = os.path.join(LOGS_DIR, train_cfg.runner.experiment_name)
    if rank == 0:
        writable_dir(log_root, parser)   # before the set-up, which can take minutes on a GPU
    t0 = time.time()
    # a config the env refuses (a reward term, a weight, a scene) is a one-line error
    env = task_registry.make_env(args.task, env_cfg, parser, sim_backend=args.sim, sim_device=device,
                                 seed=train_cfg.seed + rank)
    stamp = datetime.datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    run = stamp + (f"_{train_cfg.runner.run_name}" if train_cfg.runner.run_name else "")
    log_dir = os.path.join(log_root, run) if rank == 0 else None
    try:   # a PPO value rsl_rl refuses (an activation, a count) is a one-line error too
        runner = SrlRunner(env, rsl_rl_cfg(train_cfg), log_dir=log_dir, device=device)
    except ValueError as e:
        parser.error(str(e))
    if resume_path:
        try:
            runner.load_checkpoint(resume_path)
        except ValueError as e:
            parser.error(str(e))
        print(f"resumed from {resume_path} at iteration {runner.current_learning_iteration}")
    if args.init_from:
        from legged_srl.rl.export import load_bundle_actor

        try:
            facts = load_bundle_actor(runner.alg.get_policy(), env, args.task, args.init_from)
        except ValueError as e:
            parser.error(str(e))
        runner.alg.start_critic_warmup(args.critic_warmup)
        std = "the bundle's" if "action_std" in facts else f"policy.init_noise_std {train_cfg.policy.init_noise_std}"
        print(f"actor from the bundle {args.init_from}, exploration std {std}; "
              f"the fresh critic trains alone for {args.critic_warmup} iterations")
    if log_dir:
        write_run_config(log_dir, args.task, env_cfg, train_cfg, sim=type(env.sim).__name__, device=device,
                         model_facts=model_facts(env.model, env_cfg), resumed_from=resume_path, init_from=args.init_from)
    print(f"{args.task}: {env.num_envs} envs on {type(env.sim).__name__} ({device}), "
          f"obs {env.n_obs}, actions {env.num_actions}, set-up {time.time() - t0:.1f} s, logs {log_dir}")

    def on_term(signum, frame):
        # one interrupt is enough: a second Ctrl-C (or the SIGINT a wrapper like `timeout` relays)
        # must not cut the checkpoint below short
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_term)
    # also when SIGINT came in ignored (a job started in the background of a script): Python then
    # installs no handler of its own, and kill -INT would end nothing, checkpoint or not
    signal.signal(signal.SIGINT, on_term)
    try:
        # random episode lengths at the start, resumed runs too (every world restarts then): with all
        # worlds in step, time-outs come in one burst every 1000 steps and the mean episode length
        # (rsl_rl: the last 100 finished episodes) saw-tooths with that period between the bursts
        runner.learn(train_cfg.runner.max_iterations, init_at_random_ep_len=True)
        if torch.distributed.is_initialized():
            # torchrun: every rank waits for rank 0's last save, then the ranks leave the group
            # together (a rank that exits alone leaves the others' gloo/NCCL sockets to its teardown)
            torch.distributed.barrier()
            torch.distributed.destroy_process_group()
    except KeyboardInterrupt:
        if log_dir:
            print("\ninterrupted: writing a checkpoint ...", flush=True)
            path = os.path.join(log_dir, f"model_{runner.current_learning_iteration}.pt")
            runner.save(path)
            print(f"interrupted: checkpoint written to {path}")
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
