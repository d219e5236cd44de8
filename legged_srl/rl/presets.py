"""PPO presets: ``default`` (the task's own config: thousands of envs on one GPU) and ``paper``."""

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
