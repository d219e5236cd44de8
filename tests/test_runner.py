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
    with torch.no_grad():
        for _ in range(steps):
            actions = alg.act(obs)
            obs, rew, done, extras = env.step(actions)
            alg.process_env_step(obs, rew, done, extras)
        alg.compute_returns(obs)


@pytest.mark.parametrize("schedule", ["adaptive", "fixed"])
def test_device_update_matches_rsl_rl(schedule):
    """One iteration from the same rollout and seed: the same parameters, rate and losses as
    rsl_rl's PPO.update with its plain Adam, to float tolerance."""
    cfg, tcfg = task_registry.get_cfgs("go2_jump")
    cfg.env.num_envs, cfg.domain_rand.enabled = 8, False
    tcfg.algorithm.schedule = schedule
    tcfg.algorithm.desired_kl = 1e-4   # small: the adaptive rate moves at every mini-batch
    env = task_registry.make_env("go2_jump", cfg, sim_backend="mujoco", sim_device="cpu")
    torch.manual_seed(0)
    alg = SrlRunner(env, rsl_rl_cfg(tcfg), log_dir=None, device="cpu").alg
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
    cfg, tcfg = task_registry.get_cfgs("go2_jump")
    cfg.env.num_envs, cfg.domain_rand.enabled = 8, False
    env = task_registry.make_env("go2_jump", cfg, sim_backend="mujoco", sim_device="cpu")
    torch.manual_seed(0)
    alg = SrlRunner(env, rsl_rl_cfg(tcfg), log_dir=None, device="cpu").alg
    norm = alg.actor.obs_normalizer
    std = norm._std
    before = std.clone()
    rollout(alg, env, tcfg.runner.num_steps_per_env)
    alg.update()
    assert norm._std is std and not torch.equal(std, before)
    torch.testing.assert_close(std, torch.sqrt(norm._var))


@pytest.mark.skipif(not torch.cuda.is_available(), reason="CUDA graph capture needs a GPU (run on the GPU machine)")
def test_captured_act_and_update_match_eager_on_the_gpu(monkeypatch):
    """Two PPO iterations with the policy step and the mini-batch step replayed from CUDA graphs end
    with the parameters, normalizer and rate of the same iterations run eagerly."""
    runs = []
    for captured in (False, True):
        with monkeypatch.context() as m:
            if not captured:
                m.setattr(CapturedCall, "__call__", lambda self: self.fn())
            cfg, tcfg = task_registry.get_cfgs("go2_jump")
            cfg.env.num_envs, cfg.domain_rand.enabled = 64, False
            env = task_registry.make_env("go2_jump", cfg, sim_backend="warp", sim_device="cuda:0")
            torch.manual_seed(0)
            runner = SrlRunner(env, rsl_rl_cfg(tcfg), log_dir=None, device="cuda:0")
            runner.learn(2)
            alg = runner.alg
            if captured:
                assert alg._act_call.graph is not None and alg._gradient_steps[True].graph is not None
            runs.append(({**alg.actor.state_dict(), **{"critic." + k: v for k, v in alg.critic.state_dict().items()}},
                         alg.learning_rate))
    (eager, lr_eager), (graph, lr_graph) = runs
    for k in eager:
        torch.testing.assert_close(graph[k], eager[k], atol=1e-5, rtol=1e-4, msg=k)
    assert lr_graph == pytest.approx(lr_eager, rel=1e-5)
