"""Our PPO update (legged_srl/rl/runner.py: SrlPPO._update) against rsl_rl's own PPO.update."""
import copy
from itertools import chain

import pytest
import torch
from rsl_rl.algorithms import PPO

from legged_srl.envs import task_registry
from legged_srl.rl.cuda_graph import CapturedCall
from legged_srl.rl.runner import SrlRunner, rsl_rl_cfg, set_learning_rate


def rollout(alg, env, steps):
    obs = env.get_observations()
    alg.train_mode()
    with torch.inference_mode():   # as rsl_rl's learn loop (and our act's fixed inputs) run it
        for _ in range(steps):
            actions = alg.act(obs)
            obs, rew, done, extras = env.step(actions)
            alg.process_env_step(obs, rew, done, extras)
        alg.compute_returns(obs)


def _runner(num_envs, backend, device, **algorithm):
    """A go2_jump runner (DR off, seed 0) with the given PPO algorithm settings."""
    cfg, tcfg = task_registry.get_cfgs("go2_jump")
    cfg.env.num_envs, cfg.domain_rand.enabled = num_envs, False
    for k, v in algorithm.items():
        setattr(tcfg.algorithm, k, v)
    env = task_registry.make_env("go2_jump", cfg, sim_backend=backend, sim_device=device)
    torch.manual_seed(0)
    return SrlRunner(env, rsl_rl_cfg(tcfg), log_dir=None, device=device), tcfg


def _cpu_ppo(**algorithm):
    runner, tcfg = _runner(8, "mujoco", "cpu", **algorithm)
    return runner.alg, runner.env, tcfg


@pytest.mark.parametrize("schedule", ["adaptive", "fixed"])
def test_device_update_matches_rsl_rl(schedule):
    """One iteration from the same rollout and seed: the same parameters, rate and losses as
    rsl_rl's PPO.update with its plain Adam, to float tolerance."""
    # desired_kl small: the adaptive rate moves at every mini-batch
    alg, env, tcfg = _cpu_ppo(schedule=schedule, desired_kl=1e-4)
    assert isinstance(alg.optimizer.param_groups[0]["lr"], torch.Tensor) and alg.optimizer.defaults["fused"]
    rollout(alg, env, tcfg.runner.num_steps_per_env)
    start = [q.detach().clone() for q in alg.actor.parameters()]
    ref = copy.deepcopy(alg)
    ref.optimizer = torch.optim.Adam(chain(ref.actor.parameters(), ref.critic.parameters()), lr=alg.learning_rate)
    torch.manual_seed(1)
    want = PPO.update(ref)
    torch.manual_seed(1)
    got = alg.update()
    for name in ("actor", "critic"):
        for (k, a), b in zip(getattr(alg, name).state_dict().items(), getattr(ref, name).state_dict().values()):
            torch.testing.assert_close(a, b, atol=2e-5, rtol=1e-4, msg=f"{name}.{k}")
    assert max(float((q - q0).abs().max()) for q, q0 in zip(alg.actor.parameters(), start)) > 1e-4   # it learned
    assert got["value"] == pytest.approx(want["value"], rel=1e-4)
    assert got["surrogate"] == pytest.approx(want["surrogate"], rel=1e-3, abs=1e-6)
    assert got["entropy"] == pytest.approx(want["entropy"], rel=1e-5)
    assert alg.learning_rate == pytest.approx(ref.learning_rate, rel=1e-5)
    if schedule == "adaptive":
        assert alg.learning_rate != tcfg.algorithm.learning_rate   # the schedule did move it


def test_learning_rate_tensor_survives_a_checkpoint(tmp_path):
    """A resumed run adapts the very tensor the fused optimizer reads."""
    cfg, tcfg = task_registry.get_cfgs("go2_jump")
    cfg.env.num_envs = 4
    env = task_registry.make_env("go2_jump", cfg, sim_backend="mujoco", sim_device="cpu")
    runner = SrlRunner(env, rsl_rl_cfg(tcfg), log_dir=None, device="cpu")
    set_learning_rate(runner.alg, "adaptive", 3e-4)
    runner.save(str(tmp_path / "model_0.pt"))
    other = SrlRunner(env, rsl_rl_cfg(tcfg), log_dir=None, device="cpu")
    other.load_checkpoint(str(tmp_path / "model_0.pt"))
    lr = other.alg.optimizer.param_groups[0]["lr"]
    assert isinstance(lr, torch.Tensor) and float(lr) == pytest.approx(3e-4) and other.alg.learning_rate == pytest.approx(3e-4)
    assert all(g["lr"] is lr for g in other.alg.optimizer.param_groups)


def test_update_keeps_the_normalizer_buffers_in_place():
    """rsl_rl's normalizer assigns a new std each update; ours copies it into the tensor a captured
    policy step reads."""
    alg, env, tcfg = _cpu_ppo()
    norm = alg.actor.obs_normalizer
    std = norm._std
    before = std.clone()
    rollout(alg, env, tcfg.runner.num_steps_per_env)
    alg.update()
    assert norm._std is std and not torch.equal(std, before)
    torch.testing.assert_close(std, torch.sqrt(norm._var))


def test_act_draws_what_rsl_rl_draws():
    """Our act (the noise drawn before the policy step) samples the actions rsl_rl's PPO.act samples
    from the same seed, with the same values, log-probabilities and distribution."""
    alg, env, _ = _cpu_ppo()
    obs = env.get_observations()
    with torch.no_grad():
        torch.manual_seed(3)
        ours = alg.act(obs)
        got = (ours.clone(), alg.transition.values.clone(), alg.transition.actions_log_prob.clone(),
               *(p.clone() for p in alg.transition.distribution_params))
        torch.manual_seed(3)
        want = (PPO.act(alg, obs), alg.transition.values, alg.transition.actions_log_prob,
                *alg.transition.distribution_params)
    for a, b in zip(got, want):
        torch.testing.assert_close(a, b.expand_as(a))


def _gpu_ppo(num_envs=256):
    runner, tcfg = _runner(num_envs, "warp", "cuda:0")
    runner.learn(1)   # the policy step and the mini-batch step are captured in the first iteration
    return runner, tcfg


@pytest.mark.skipif(not torch.cuda.is_available(), reason="CUDA graph capture needs a GPU (run on the GPU machine)")
def test_captured_act_and_update_match_eager_on_the_gpu(monkeypatch):
    """From one state and one rollout (MuJoCo Warp is not bitwise reproducible, so the comparison
    shares the rollout): the replayed policy step gives the eager one's outputs, and two updates
    replayed from the graphs end with the parameters, normalizer and rate of two eager ones."""
    runner, tcfg = _gpu_ppo()
    alg = runner.alg
    assert alg.graphs_captured
    rollout(alg, runner.env, tcfg.runner.num_steps_per_env)
    obs = runner.env.get_observations()
    state = copy.deepcopy((alg.actor.state_dict(), alg.critic.state_dict(), alg.optimizer.state_dict()))
    outs = []
    for captured in (True, False):
        with monkeypatch.context() as m:
            if not captured:
                m.setattr(CapturedCall, "__call__", lambda self: self.fn())
            alg.actor.load_state_dict(state[0])
            alg.critic.load_state_dict(state[1])
            if not captured:   # (the captured run goes first, from this state; a load would replace
                alg.optimizer.load_state_dict(copy.deepcopy(state[2]))   # the tensors its graph reads)
            with torch.inference_mode():   # the policy step's inputs are inference tensors (learn's rollout)
                alg._noise.zero_()
                alg._act_obs.copy_(obs)
                act = tuple(t.clone() for t in alg._act_call()[:3])
            for _ in range(2):   # (an update reads the rollout and leaves it as it was)
                torch.manual_seed(5)
                alg.update()
            params = {**alg.actor.state_dict(), **{"critic." + k: v for k, v in alg.critic.state_dict().items()}}
            outs.append((act, {k: v.clone() for k, v in params.items()}, alg.learning_rate))
    (act_g, graph, lr_g), (act_e, eager, lr_e) = outs
    for a, b in zip(act_g, act_e):
        torch.testing.assert_close(a, b)
    for k in eager:
        torch.testing.assert_close(graph[k], eager[k], atol=1e-5, rtol=1e-4, msg=k)
    assert lr_g == pytest.approx(lr_e, rel=1e-5)


def test_a_fresh_policy_adds_nothing_to_the_feedforward():
    """ResidualGaussian: a new actor's mean is 0 for any observation (SRL starts from the SLIP
    controller), its exploration is init_noise_std, and one update moves the mean off 0."""
    alg, env, tcfg = _cpu_ppo()
    obs = env.get_observations()
    obs["policy"] = obs["policy"] + torch.randn_like(obs["policy"])
    with torch.inference_mode():
        assert float(alg.get_policy()(obs).abs().max()) == 0.0
    assert alg.actor.distribution.std_param.detach() == pytest.approx(torch.full((env.num_actions,), tcfg.policy.init_noise_std))
    rollout(alg, env, tcfg.runner.num_steps_per_env)
    alg.update()
    with torch.inference_mode():
        assert float(alg.get_policy()(obs).abs().max()) > 1e-4
