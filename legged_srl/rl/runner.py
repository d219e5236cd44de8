"""The rsl_rl runner (rsl-rl-lib 5.5.1) for our env, on its extension points: a PPO subclass (an
update with no host read inside, fused Adam, the policy step and each mini-batch step replayed from
CUDA graphs on a GPU; the critic warm-up of a fine-tune), a Logger subclass
(episode bookkeeping on the device, the env's statistics once per iteration, the iteration told to
the env) and a runner subclass (checkpoints that carry the curriculum, gloo ranks on the CPU)."""
import os

import torch
from rsl_rl.algorithms import PPO
from rsl_rl.modules.distribution import GaussianDistribution
from rsl_rl.runners import OnPolicyRunner
from rsl_rl.utils.logger import Logger

from ..config import class_to_dict
from .cuda_graph import CapturedCall, buffers_kept_in_place

# the learning rate of the critic-only updates of a fine-tune's warm-up (SrlPPO.start_critic_warmup)
CRITIC_WARMUP_LR = 1e-3
ADAPTIVE_MIN_LR = 1e-5   # rsl_rl's adaptive schedule keeps its rate within these (PPO.update)
ADAPTIVE_MAX_LR = 1e-2


def rsl_rl_cfg(train_cfg):
    """The dict OnPolicyRunner takes, from a LeggedRobotCfgPPO; ValueError (one line) for counts rsl_rl
    would fail on mid-run."""
    pol, alg, run = class_to_dict(train_cfg.policy), class_to_dict(train_cfg.algorithm), class_to_dict(train_cfg.runner)
    for section, key in (("runner", "num_steps_per_env"), ("runner", "save_interval"), ("runner", "max_iterations"),
                         ("algorithm", "num_learning_epochs"), ("algorithm", "num_mini_batches")):
        v = getattr(getattr(train_cfg, section), key)
        if not (isinstance(v, int) and v >= 1):
            raise ValueError(f"{section}.{key} must be a whole number >= 1, got {v!r}")
    model = lambda dims: {"class_name": "MLPModel", "hidden_dims": list(dims),  # noqa: E731
                          "activation": pol["activation"], "obs_normalization": True}
    actor = model(pol["actor_hidden_dims"])
    actor["distribution_cfg"] = {"class_name": "legged_srl.rl.runner:ResidualGaussian", "init_std": pol["init_noise_std"]}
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
        "algorithm": {"class_name": "legged_srl.rl.runner:SrlPPO", **alg},
        "actor": actor,
        "critic": model(pol["critic_hidden_dims"]),
    }


def output_layer(mlp):
    """The last linear layer of an rsl_rl MLP: the one that makes the action mean."""
    return [m for m in mlp.modules() if isinstance(m, torch.nn.Linear)][-1]


class ResidualGaussian(GaussianDistribution):
    """rsl_rl's Gaussian with the mean's output layer at zero: a fresh policy adds nothing to a_ff, so
    SRL starts from the SLIP controller (and RL-only from the stand pose), as residual policies do."""

    def init_mlp_weights(self, mlp):
        last = output_layer(mlp)
        torch.nn.init.zeros_(last.weight)
        torch.nn.init.zeros_(last.bias)


def set_learning_rate(alg, schedule, lr):
    """PPO's schedule and rate, and its optimizer's (rsl_rl writes the optimizer only when adapting);
    a rate held in a device tensor (SrlPPO's) is written in place."""
    alg.schedule, alg.learning_rate = schedule, lr
    for group in alg.optimizer.param_groups:
        if isinstance(group["lr"], torch.Tensor):
            group["lr"].fill_(lr)
        else:
            group["lr"] = lr


def adapted_learning_rate(lr, kl, desired_kl):
    """rsl_rl's adaptive schedule on a device tensor: /1.5 above 2x the desired KL, x1.5 below half of it."""
    down = kl > 2.0 * desired_kl
    up = (kl < 0.5 * desired_kl) & (kl > 0.0)
    raised = torch.where(up, (lr * 1.5).clamp_max(ADAPTIVE_MAX_LR), lr)
    return torch.where(down, (lr / 1.5).clamp_min(ADAPTIVE_MIN_LR), raised)


class SrlPPO(PPO):
    """rsl_rl's PPO with a critic warm-up for a policy started from a bundle (train.py --init_from):
    the next ``critic_warmup_left`` updates train the fresh critic alone (the actor put back after
    each, while Adam's moments settle) at the fixed ``critic_lr``, since the adaptive schedule would
    read the KL of undone actor steps and sit at its floor. Then the run's own schedule applies: a
    fixed one at its rate, the adaptive one from its floor."""

    critic_warmup_left = 0

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._device_update = type(self.optimizer) is torch.optim.Adam and isinstance(
            self.actor.distribution, GaussianDistribution) and not (
            self.rnd or self.symmetry or self.is_multi_gpu or self.actor.is_recurrent or self.critic.is_recurrent
            or self.use_mixed_precision)
        if self._device_update:
            # fused Adam, its rate a device tensor that the adaptive schedule writes in place; on a GPU
            # its step is captured with the rest of the mini-batch step (capturable)
            params = [q for group in self.optimizer.param_groups for q in group["params"]]
            lr = torch.tensor(float(self.learning_rate), device=self.device)
            self._capturable = torch.device(self.device).type == "cuda"
            self.optimizer = torch.optim.Adam(params, lr=lr, fused=True, capturable=self._capturable)
            self._act_call = CapturedCall(self._policy_step, self.device, "the policy step", warmup=2)
            self._act_obs = None
        self._gradient_steps = {}   # per schedule kind (adaptive or not): its captured mini-batch step
        self._advantages = None     # the update's fixed copy of the rollout's advantages

    def load(self, loaded_dict, load_cfg, strict):
        lr = self.optimizer.param_groups[0]["lr"]
        out = super().load(loaded_dict, load_cfg, strict)
        if isinstance(lr, torch.Tensor):   # the stored rate (a float or a tensor) into our device tensor
            stored = float(self.optimizer.param_groups[0]["lr"])
            for group in self.optimizer.param_groups:   # a checkpoint's groups replace ours: ours back
                group["lr"], group["capturable"] = lr, self._capturable
            lr.fill_(stored)
            self.learning_rate = stored
        self._gradient_steps = {}   # the optimizer's state tensors were replaced: capture again
        return out

    def start_critic_warmup(self, updates, critic_lr=CRITIC_WARMUP_LR):
        self.critic_warmup_left = int(updates)
        self._own_schedule = (self.schedule, self.learning_rate)
        if self.critic_warmup_left > 0:
            set_learning_rate(self, "fixed", critic_lr)

    def update(self):
        if self.critic_warmup_left <= 0:
            return self._update()
        self.critic_warmup_left -= 1
        kept = [q.detach().clone() for q in self.actor.parameters()]
        try:
            return self._update()
        finally:
            with torch.no_grad():
                for q, k in zip(self.actor.parameters(), kept):
                    q.copy_(k)
            if self.critic_warmup_left == 0:
                schedule, lr = self._own_schedule
                set_learning_rate(self, schedule, ADAPTIVE_MIN_LR if schedule == "adaptive" else lr)

    @property
    def graphs_captured(self):
        """True once the policy step and every mini-batch step replay CUDA graphs (on a GPU, from the
        first iteration on; a failed capture leaves them eager, with a warning)."""
        steps = list(self._gradient_steps.values())
        return self._device_update and self._act_call.graph is not None and bool(steps) and \
            all(s.graph is not None for s in steps)

    def act(self, obs):
        """rsl_rl's PPO.act as one CUDA graph on a GPU: obs is copied into a fixed TensorDict and the
        action noise drawn before the replay (random numbers cannot be drawn inside the capture); the
        transition holds the graph's outputs until the next act."""
        if not self._device_update:
            return super().act(obs)
        if self._act_obs is None:
            self._act_obs = obs.clone()
            self._noise = torch.empty(obs.batch_size[0], self.actor.distribution.output_dim, device=self.device)
        else:
            self._act_obs.copy_(obs)
        self._noise.normal_()   # as torch.normal(mean, std) draws: mean + std * N(0, 1)
        t = self.transition
        t.actions, t.values, t.actions_log_prob, t.distribution_params = self._act_call()
        t.hidden_states, t.observations = (None, None), obs
        return t.actions

    def _policy_step(self):
        obs = self._act_obs
        self._distribution(obs)
        mean, std = self.actor.output_distribution_params
        actions = (mean + std * self._noise).detach()
        values = self.critic(obs).detach()
        log_prob = self.actor.get_output_log_prob(actions).detach()
        return actions, values, log_prob, (mean.detach(), std.detach())

    def _distribution(self, obs):
        """The actor's action distribution for obs, without the sample its forward draws."""
        self.actor.distribution.update(self.actor.mlp(self.actor.get_latent(obs)))

    def _update(self):
        """PPO.update's epochs over shuffled mini-batches with no host read inside: the adaptive rate
        is adapted on the device and the losses summed there, read once at the end; on a GPU each
        mini-batch step is one CUDA graph replay. The same arithmetic as rsl_rl's
        (tests/test_runner.py); rsl_rl's own for the features it adds (RND, symmetry, recurrent
        models, mixed precision, several GPUs)."""
        if not self._device_update:
            return super().update()
        st = self.storage
        adaptive = self.desired_kl is not None and self.schedule == "adaptive"
        if adaptive not in self._gradient_steps:
            self._gradient_steps[adaptive] = CapturedCall(lambda: self._gradient_step(adaptive), self.device,
                                                          "the PPO mini-batch step", warmup=3)
        step = self._gradient_steps[adaptive]
        mini_batch = st.num_envs * st.num_transitions_per_env // self.num_mini_batches
        if self._advantages is None:   # the rollout's size is fixed: the fixed inputs once
            self._advantages = torch.empty_like(st.advantages.flatten(0, 1))
            self._batch = torch.zeros(mini_batch, dtype=torch.long, device=self.device)
            self._sums = torch.zeros(3, device=self.device)
        self._advantages.copy_(st.advantages.flatten(0, 1))   # compute_returns assigns a new tensor
        self._sums.zero_()
        # rsl_rl's mini_batch_generator: one permutation, the same mini-batches in every epoch
        indices = torch.randperm(self.num_mini_batches * mini_batch, device=self.device)
        for _ in range(self.num_learning_epochs):
            for i in range(self.num_mini_batches):
                self._batch.copy_(indices[i * mini_batch:(i + 1) * mini_batch])
                step()
        obs = st.observations.flatten(0, 1)
        with buffers_kept_in_place([self.actor, self.critic]):
            self.actor.update_normalization(obs)
            self.critic.update_normalization(obs)
        st.clear()
        lr = self.optimizer.param_groups[0]["lr"]
        n = self.num_learning_epochs * self.num_mini_batches
        out = torch.cat([self._sums / n, lr.reshape(1)]).tolist()
        self.learning_rate = out[3]
        return {"value": out[0], "surrogate": out[1], "entropy": out[2]}

    def _gradient_step(self, adaptive):
        """One PPO gradient step on the mini-batch ``self._batch`` (indices into the flat rollout)."""
        st, idx = self.storage, self._batch
        flat = lambda x: x.flatten(0, 1)[idx]  # noqa: E731 (tensors and the observations' TensorDict alike)
        observations, actions, returns = flat(st.observations), flat(st.actions), flat(st.returns)
        old_values, old_log_prob = flat(st.values), flat(st.actions_log_prob).squeeze(-1)
        old_params = tuple(flat(p) for p in st.distribution_params)
        advantages = self._advantages[idx].squeeze(-1)
        if self.normalize_advantage_per_mini_batch:
            advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
        self._distribution(observations)
        log_prob = self.actor.get_output_log_prob(actions)
        values = self.critic(observations)
        entropy = self.actor.output_entropy.mean()
        lr = self.optimizer.param_groups[0]["lr"]
        if adaptive:
            with torch.no_grad():
                kl = self.actor.get_kl_divergence(old_params, self.actor.output_distribution_params).mean()
                lr.copy_(adapted_learning_rate(lr, kl, self.desired_kl))
        ratio = torch.exp(log_prob - old_log_prob)
        clipped = ratio.clamp(1.0 - self.clip_param, 1.0 + self.clip_param)
        surrogate = torch.max(-advantages * ratio, -advantages * clipped).mean()
        value_loss = (values - returns).pow(2)
        if self.use_clipped_value_loss:
            v_clipped = old_values + (values - old_values).clamp(-self.clip_param, self.clip_param)
            value_loss = torch.max(value_loss, (v_clipped - returns).pow(2))
        value_loss = value_loss.mean()
        loss = surrogate + self.value_loss_coef * value_loss - self.entropy_coef * entropy
        self.optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.actor.parameters(), self.max_grad_norm)
        torch.nn.utils.clip_grad_norm_(self.critic.parameters(), self.max_grad_norm)
        self.optimizer.step()
        self._sums += torch.stack([value_loss, surrogate, entropy]).detach()


class EpisodeLogger(Logger):
    """rsl_rl's Logger with its per-step episode bookkeeping kept on the device: the returns and
    lengths of finished episodes are gathered once per iteration (in ``log``) instead of with a host
    read every step; the buffers it fills (last 100 episodes, in step order) are the same. Once per
    iteration it also logs the env's episode statistics (``env.episode_log()``) and tells the env the
    next iteration (``env.set_iteration``)."""

    def __init__(self, env, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.env = env
        self._finished = []   # per step: (done, return so far, length so far), on the device

    def process_env_step(self, rewards, dones, extras, intrinsic_rewards=None):
        if self.writer is None or intrinsic_rewards is not None:
            return super().process_env_step(rewards, dones, extras, intrinsic_rewards)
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

    def log(self, it, *args, **kwargs):
        self.gather_finished()
        episodes = self.env.episode_log()
        if self.writer is not None:
            self.ep_extras.append(episodes)
        super().log(it, *args, **kwargs)
        self.env.set_iteration(it + 1)


class SrlRunner(OnPolicyRunner):
    """OnPolicyRunner with our PPO and logger, checkpoints that carry the env's curriculum and the
    critic warm-up, and a torchrun path that also runs on the CPU."""

    def __init__(self, env, train_cfg, log_dir=None, device="cpu"):
        super().__init__(env, train_cfg, log_dir=log_dir, device=device)
        self.logger = EpisodeLogger(env, log_dir=log_dir, cfg=self.cfg, env_cfg=self.env.cfg, num_envs=self.env.num_envs,
                                    is_distributed=self.is_distributed, gpu_world_size=self.gpu_world_size,
                                    gpu_global_rank=self.gpu_global_rank, device=self.device)

    def learn(self, num_learning_iterations, init_at_random_ep_len=False):
        self.env.set_iteration(self.current_learning_iteration)
        return super().learn(num_learning_iterations, init_at_random_ep_len)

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

    def save(self, path, infos=None):
        infos = dict(infos or {})
        infos["curriculum"] = self.env.curriculum_state()
        infos["critic_warmup_left"] = self.alg.critic_warmup_left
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
        self.env.load_curriculum_state(stored.get("curriculum"))
        if self.alg.schedule == "fixed":
            # rsl_rl's load takes the optimizer's stored rate; a fixed schedule runs the one given now
            # (the command line's or the config's), as a resumed fine-tune at another rate expects
            set_learning_rate(self.alg, "fixed", float(self.cfg["algorithm"]["learning_rate"]))
        self.alg.start_critic_warmup(int(stored.get("critic_warmup_left", 0)))   # one cut short: finish it
        return infos
