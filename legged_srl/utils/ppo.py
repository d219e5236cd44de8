"""PPO presets and the rsl_rl runner (rsl-rl-lib 5.5.1) config built from a task's train config."""
import glob
import os
import re

import torch
from rsl_rl.runners import OnPolicyRunner
from rsl_rl.utils.logger import Logger

from .config import class_to_dict

# The paper's Tables network_architecture and ppo_hyperparams: 32 envs, 20480 (biped: 20240)
# steps per rollout = 640 per env, minibatch 2048 -> 10 minibatches, 3 epochs, fixed lr 3e-4.
PRESETS = {
    "default": {},
    "paper": {
        "num_envs": 32,
        "runner": {"num_steps_per_env": 640},
        "policy": {"actor_hidden_dims": [512, 512, 512], "critic_hidden_dims": [512, 512, 512], "activation": "relu"},
        "algorithm": {"gamma": 0.995, "lam": 0.95, "num_learning_epochs": 3, "num_mini_batches": 10,
                      "entropy_coef": 0.005, "value_loss_coef": 1.0, "clip_param": 0.2, "learning_rate": 3e-4,
                      "schedule": "fixed"},
    },
}


def apply_preset(env_cfg, train_cfg, name):
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; accepted: {', '.join(PRESETS)}")
    p = PRESETS[name]
    if "num_envs" in p:
        env_cfg.env.num_envs = p["num_envs"]
    for section in ("runner", "policy", "algorithm"):
        for k, v in p.get(section, {}).items():
            setattr(getattr(train_cfg, section), k, v)


def rsl_rl_cfg(train_cfg):
    """The dict OnPolicyRunner takes, from a LeggedRobotCfgPPO."""
    pol, alg, run = class_to_dict(train_cfg.policy), class_to_dict(train_cfg.algorithm), class_to_dict(train_cfg.runner)
    model = lambda dims: {"class_name": "MLPModel", "hidden_dims": list(dims),  # noqa: E731
                          "activation": pol["activation"], "obs_normalization": True}
    actor = model(pol["actor_hidden_dims"])
    actor["distribution_cfg"] = {"class_name": "GaussianDistribution", "init_std": pol["init_noise_std"]}
    return {
        "seed": train_cfg.seed,
        "num_steps_per_env": run["num_steps_per_env"],
        "save_interval": run["save_interval"],
        "run_name": run["run_name"],
        "logger": "tensorboard",
        # the env resets non-finite worlds itself and its outputs are finite (LeggedRobot._reset,
        # _compute_observations): rsl_rl's check would read the device from the host every step
        "check_for_nan": False,
        # the actor sees the declared observation; the critic also the privileged group
        "obs_groups": {"actor": ["policy"], "critic": ["policy", "privileged"]},
        "algorithm": {"class_name": "PPO", **alg},
        "actor": actor,
        "critic": model(pol["critic_hidden_dims"]),
    }


# the learning rate of the critic-only updates of a fine-tune's warm-up (SrlRunner.freeze_actor_for)
CRITIC_WARMUP_LR = 1e-3
ADAPTIVE_MIN_LR = 1e-5   # rsl_rl's adaptive schedule never goes below it (PPO.update)


def set_learning_rate(alg, schedule, lr):
    """PPO's schedule and rate, and its optimizer's (rsl_rl writes the optimizer only when adapting)."""
    alg.schedule, alg.learning_rate = schedule, lr
    for group in alg.optimizer.param_groups:
        group["lr"] = lr


class EpisodeLogger(Logger):
    """rsl_rl's Logger with its per-step episode bookkeeping kept on the device: the returns and
    lengths of finished episodes are gathered once per iteration (in ``log``) instead of with a host
    read every step. The buffers it fills (last 100 episodes, in step order) are the same."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._finished = []   # per step: (done, return so far, length so far), on the device

    def process_env_step(self, rewards, dones, extras, intrinsic_rewards=None):
        if self.writer is None or intrinsic_rewards is not None:
            return super().process_env_step(rewards, dones, extras, intrinsic_rewards)
        if "episode" in extras or "log" in extras:
            self.ep_extras.append(extras.get("episode", extras.get("log")))
        self.cur_reward_sum += rewards
        self.cur_episode_length += 1
        done = dones > 0
        self._finished.append((done.clone(), self.cur_reward_sum.clone(), self.cur_episode_length.clone()))
        self.cur_reward_sum.masked_fill_(done, 0.0)
        self.cur_episode_length.masked_fill_(done, 0.0)

    def gather_finished(self):
        """Move the finished episodes kept since the last call into the 100-episode buffers."""
        finished, self._finished = self._finished, []
        if finished:
            done, ret, length = (torch.stack(t) for t in zip(*finished))
            self.rewbuffer.extend(ret[done].tolist())
            self.lenbuffer.extend(length[done].tolist())

    def log(self, *args, **kwargs):
        self.gather_finished()
        return super().log(*args, **kwargs)


class SrlRunner(OnPolicyRunner):
    """OnPolicyRunner whose checkpoints also carry the env's step counter (the reward stage), whose
    episode bookkeeping reads the device once per iteration (EpisodeLogger), and whose torchrun path
    also runs on the CPU."""

    def __init__(self, env, train_cfg, log_dir=None, device="cpu"):
        super().__init__(env, train_cfg, log_dir=log_dir, device=device)
        self.logger = EpisodeLogger(log_dir=log_dir, cfg=self.cfg, env_cfg=self.env.cfg, num_envs=self.env.num_envs,
                                    is_distributed=self.is_distributed, gpu_world_size=self.gpu_world_size,
                                    gpu_global_rank=self.gpu_global_rank, device=self.device)
        self._critic_warmup_left = [0]   # critic-only updates still to run (freeze_actor_for)

    def _configure_multi_gpu(self):
        """rsl_rl's set-up (NCCL, one GPU per rank) on GPUs; with --device cpu the same ranks over
        gloo, so ``torchrun --nproc_per_node=N scripts/train.py ... --device cpu`` works (and is tested)."""
        world = int(os.getenv("WORLD_SIZE", "1"))
        if world == 1 or str(self.device) != "cpu":
            return super()._configure_multi_gpu()
        self.gpu_world_size, self.is_distributed = world, True
        self.gpu_local_rank = int(os.getenv("LOCAL_RANK", "0"))
        self.gpu_global_rank = int(os.getenv("RANK", "0"))
        self.cfg["multi_gpu"] = {"global_rank": self.gpu_global_rank, "local_rank": self.gpu_local_rank,
                                 "world_size": world}
        torch.distributed.init_process_group(backend="gloo", rank=self.gpu_global_rank, world_size=world)

    def freeze_actor_for(self, updates, critic_lr=CRITIC_WARMUP_LR):
        """The next ``updates`` PPO updates train the critic alone: the actor's parameters are put
        back after each, so a policy started from a bundle keeps acting as it did while its fresh
        critic learns its values (and Adam's moments settle meanwhile, so the first real update does
        not jolt every weight by the learning rate). Those updates run at the fixed ``critic_lr``:
        the adaptive schedule would read the KL of actor steps that are undone and sit at its 1e-5
        floor, where a fresh critic takes hundreds of updates to fit. After them the run's own
        schedule applies: a fixed one at its learning rate, the adaptive one from its floor (where
        it stood after the warm-up before, and it climbs while the actor's KL allows)."""
        alg, update, left = self.alg, self.alg.update, [int(updates)]
        own = (alg.schedule, alg.learning_rate)
        self._critic_warmup_left = left   # saved with each checkpoint: a resumed run finishes the warm-up
        if left[0] > 0:
            set_learning_rate(alg, "fixed", critic_lr)

        def update_critic_first():
            if left[0] <= 0:
                return update()
            left[0] -= 1
            kept = [q.detach().clone() for q in alg.actor.parameters()]
            try:
                return update()
            finally:
                with torch.no_grad():
                    for q, k in zip(alg.actor.parameters(), kept):
                        q.copy_(k)
                if left[0] == 0:
                    set_learning_rate(alg, own[0], ADAPTIVE_MIN_LR if own[0] == "adaptive" else own[1])

        alg.update = update_critic_first

    def save(self, path, infos=None):
        infos = dict(infos or {})
        infos["common_step_counter"] = int(self.env.common_step_counter)
        infos["curriculum"] = self.env.curriculum_state()
        infos["critic_warmup_left"] = self._critic_warmup_left[0]
        # written next to the target and renamed: a save cut short (a kill, a full disk) never
        # leaves a truncated model_*.pt for --resume to pick up
        tmp = path + ".tmp"
        super().save(tmp, infos)
        os.replace(tmp, path)

    def load_checkpoint(self, path):
        """Load a checkpoint and continue after its iteration; a bad file raises ValueError in one line."""
        try:
            infos = self.load(path, map_location=self.device)
        except (OSError, RuntimeError, KeyError, EOFError, ValueError) as e:
            raise ValueError(f"checkpoint {path} could not be loaded ({type(e).__name__}: {str(e).splitlines()[0][:120]})")
        self.current_learning_iteration += 1
        stored = infos or {}
        if "common_step_counter" in stored:
            self.env.common_step_counter = int(stored["common_step_counter"])
        self.env.load_curriculum_state(stored.get("curriculum"))
        if self.alg.schedule == "fixed":
            # rsl_rl's load takes the optimizer's stored rate; a fixed schedule runs the one given now
            # (the command line's or the config's), as a resumed fine-tune at another rate expects
            set_learning_rate(self.alg, "fixed", float(self.cfg["algorithm"]["learning_rate"]))
        left = int(stored.get("critic_warmup_left", 0))
        if left > 0:   # interrupted during an --init_from warm-up: finish it, then the run's schedule
            self.freeze_actor_for(left)
        return infos


def check_checkpoint(path):
    """Raise ValueError (one line) unless ``path`` is an rsl_rl checkpoint."""
    try:
        d = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # noqa: BLE001  (pickle, zip and IO errors alike mean a bad file)
        raise ValueError(f"checkpoint {path} could not be loaded ({type(e).__name__}: {str(e).splitlines()[0][:100]})")
    if not isinstance(d, dict) or "actor_state_dict" not in d:
        raise ValueError(f"checkpoint {path} could not be loaded: no actor_state_dict (not an rsl_rl checkpoint)")
    return d


def find_checkpoint(log_root, load_run=-1, checkpoint=-1):
    """logs/<experiment>/<run>/model_<it>.pt: the latest run and checkpoint unless named."""
    if not os.path.isdir(log_root):
        raise ValueError(f"no runs to resume under {log_root}")
    runs = sorted(d for d in os.listdir(log_root) if os.path.isdir(os.path.join(log_root, d)))
    if str(load_run) in ("-1", "None", ""):
        with_models = [r for r in runs if glob.glob(os.path.join(log_root, r, "model_*.pt"))]
        if not with_models:
            raise ValueError(f"no checkpoint (model_*.pt) in any run under {log_root}")
        run = with_models[-1]
    elif str(load_run) in runs:
        run = str(load_run)
    else:
        raise ValueError(f"--load_run {load_run!r} not found under {log_root}; runs: {', '.join(runs[-5:]) or 'none'}")
    run_dir = os.path.join(log_root, run)
    models = glob.glob(os.path.join(run_dir, "model_*.pt"))
    its = sorted(int(re.findall(r"model_(\d+)\.pt", os.path.basename(m))[0]) for m in models)
    if str(checkpoint) in ("-1", "None", ""):
        if not its:
            raise ValueError(f"no checkpoint (model_*.pt) in {run_dir}")
        return os.path.join(run_dir, f"model_{its[-1]}.pt")
    path = os.path.join(run_dir, f"model_{checkpoint}.pt")
    if not os.path.isfile(path):
        raise ValueError(f"--checkpoint {checkpoint} not found in {run_dir}; checkpoints: {its[-5:]}")
    return path


def device_of(name):
    """Validate a --device value."""
    if name is None:
        return "cuda:0" if torch.cuda.is_available() else "cpu"
    if name == "cpu" or re.fullmatch(r"cuda(:\d+)?", name):
        return name if name != "cuda" else "cuda:0"
    raise ValueError(f"--device {name!r}: accepted are cpu, cuda, cuda:N")
