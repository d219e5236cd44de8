"""The training env set up to evaluate a trained policy (play.py, evaluate.py): one place."""
from ..envs import task_registry
from ..sim.model import model_facts


def eval_env_cfg(env_cfg, num_envs, domain_rand=True):
    """``env_cfg`` for evaluation: ``num_envs`` worlds, the task's full box (not a curriculum level),
    the late-stage reward weights a trained policy ends with, domain randomization on or off."""
    env_cfg.env.num_envs = int(num_envs)
    env_cfg.terrain.box_curriculum = False
    env_cfg.rewards.late_stage_iteration = 0
    if not domain_rand:
        env_cfg.domain_rand.enabled = False
    return env_cfg


def make_eval_env(task, env_cfg, pd_facts, sim="auto", device=None, seed=0, parser=None):
    """The env of ``eval_env_cfg``, running the PD the policy was trained with (``pd_facts``: kp, kd
    and torque limits by joint name: a run's recorded model facts or a bundle's), whatever the MJCF
    says now."""
    env = task_registry.make_env(task, env_cfg, parser, sim_backend=sim, sim_device=device, seed=seed)
    ours = model_facts(env.model, env_cfg)
    if any(ours[k] != list(pd_facts[k]) for k in ("kp", "kd", "torque_limit")):
        print("note: the model's PD gains differ from the policy's; running with the policy's")
        env.use_pd_gains(pd_facts)
    return env
