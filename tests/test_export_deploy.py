"""Export (ONNX + metadata), the torch-free deploy runtime, and sim2sim's refusals."""
import json
import os
import subprocess
import sys

import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch

from deploy import POLICIES_DIR
from deploy.runtime import BUNDLE_VERSION, BundleError, SrlRuntime, load_metadata
from legged_srl import observation as obs_decl
from legged_srl.envs import task_registry
from legged_srl.rl.export import export_bundle
from legged_srl.rl.runner import SrlRunner, output_layer, rsl_rl_cfg

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def make(task, n=4):
    cfg, tcfg = task_registry.get_cfgs(task)
    cfg.env.num_envs = n
    cfg.domain_rand.enabled = False
    cfg.init_state.joint_noise = 0.0
    env = task_registry.make_env(task, cfg, sim_backend="mujoco", sim_device="cpu")
    runner = SrlRunner(env, rsl_rl_cfg(tcfg), log_dir=None, device="cpu")
    actor = runner.alg.get_policy()
    with torch.no_grad():   # a non-trivial normalizer, so the test sees it inside the ONNX file
        actor.obs_normalizer._mean.uniform_(-0.5, 0.5)
        actor.obs_normalizer._std.uniform_(0.5, 2.0)
        last = output_layer(actor.mlp)
        last.weight.normal_(0.0, 0.1)   # a fresh actor outputs 0 (ResidualGaussian): let the network show
        last.bias.uniform_(-0.1, 0.1)
    return env, actor


@pytest.fixture(scope="module", params=["go2_jump", "x02_jump"])
def bundle(request, tmp_path_factory):
    env, actor = make(request.param)
    out = str(tmp_path_factory.mktemp(request.param))
    export_bundle(actor, env, request.param, out)
    return request.param, env, actor, out


def test_onnx_matches_torch(bundle):
    task, env, actor, out = bundle
    assert sorted(os.listdir(out)) == ["deploy.yaml", "policy.onnx"]   # one self-contained file
    sess = ort.InferenceSession(os.path.join(out, "policy.onnx"))
    for n in (1, 7):
        obs = torch.randn(n, env.n_obs)
        ref = deterministic(actor, obs)
        got = sess.run(None, {"obs": obs.numpy()})[0]
        np.testing.assert_allclose(got, ref, atol=1e-5, rtol=0)


def deterministic(actor, obs):
    with torch.no_grad():
        return actor.distribution.as_deterministic_output_module()(actor.mlp(actor.obs_normalizer(obs))).numpy()


def test_metadata_carries_the_facts(bundle):
    task, env, _, out = bundle
    meta = load_metadata(os.path.join(out, "policy.onnx"))
    props = {p.key for p in onnx.load(os.path.join(out, "policy.onnx")).metadata_props}
    assert {"legged_srl", "robot", "joint_names", "obs_dim"} <= props
    assert meta["task"] == task and meta["joint_names"] == list(env.cfg.asset.joint_names)
    assert [t["name"] for t in meta["observation"]] == [t.name for t in obs_decl.OBS_TERMS]
    for key in ("kp", "kd", "torque_limit", "k_b", "default_joint_pos", "slip", "ik", "control_dt"):
        assert key in meta
    assert meta["kp"] == pytest.approx(env.model.actuator_gainprm[:, 0].tolist())


def test_bundle_actor_loads_back_for_fine_tuning(bundle):
    from legged_srl.rl.export import load_bundle_actor

    task, env, actor, out = bundle
    _, fresh = make(task)   # another actor, another random normalizer
    obs = torch.randn(9, env.n_obs)
    assert np.abs(deterministic(fresh, obs) - deterministic(actor, obs)).max() > 1e-3
    load_bundle_actor(fresh, env, task, out)
    np.testing.assert_allclose(deterministic(fresh, obs), deterministic(actor, obs), atol=1e-5, rtol=0)
    np.testing.assert_allclose(fresh.obs_normalizer._var, actor.obs_normalizer._std ** 2, rtol=1e-5)
    # the exploration noise comes back too (the make()s' actors both start at init_noise_std: set one apart)
    assert load_metadata(os.path.join(out, "policy.onnx"))["action_std"] == actor.distribution.std_param.tolist()
    with torch.no_grad():
        fresh.distribution.std_param.fill_(0.7)
    load_bundle_actor(fresh, env, task, out)
    assert torch.equal(fresh.distribution.std_param, actor.distribution.std_param)


def test_runtime_observation_equals_env(bundle):
    """Same state -> the runtime builds the env's (noise-free) observation, term by term, its a_ff
    that of the last step as the env's (built after its step), and the env's feedforward: fed the
    state the env steps from (what a robot measures at that tick), the runtime's a_ff is the one the
    env applies in that step (the FSM, the IK and the attitude gain read the same measurements)."""
    task, env, _, out = bundle
    n = env.num_envs
    env.reset_idx(torch.arange(n))
    env._update_state()
    rt = SrlRuntime(out, joint_names=list(env.cfg.asset.joint_names), num_robots=n)
    rt.reset(None, com_x=env.sim.sensor("com_pos")[:, 0].double().numpy())
    decl = obs_decl.declaration(env.num_actions)
    for k in range(30):
        q, dq = env.q.double().numpy(), env.dq.double().numpy()
        values = obs_decl.term_values(env.base_quat, env.lin_vel_base, env.ang_vel_base, env.q, env.dq, env.a_ff)
        ref = obs_decl.build(values, env.num_actions).numpy()
        rt.step(env.base_quat.double().numpy(), env.ang_vel_base.double().numpy(),
                env.lin_vel_base.double().numpy(), q, dq)
        for t in decl:
            sl = slice(t["start"], t["start"] + t["size"])
            np.testing.assert_allclose(rt.last_obs[:, sl], ref[:, sl], atol=2e-4, rtol=0, err_msg=f"{t['name']} at step {k}")
        env.step(torch.zeros(n, env.num_actions))
        np.testing.assert_allclose(rt.a_ff, env.a_ff.double().numpy(), atol=2e-4, rtol=0, err_msg=f"a_ff at step {k}")


def test_runtime_observation_noise_is_off_unless_asked(bundle):
    """obs_noise_level (sim2sim's --obs_noise): 0 by default; 1 adds the declaration's training
    noise, each element within its half-width."""
    task, env, _, out = bundle
    k = 16
    rt = SrlRuntime(out, num_robots=k)
    rt.reset()
    n = len(rt.default)
    state = [np.tile(x, (k, 1)) for x in ([1.0, 0, 0, 0], [0.1, 0, 0], [0.2, 0, 0], rt.default, np.zeros(n))]
    rt.step(*state)
    clean = rt.last_obs.copy()
    assert rt.obs_noise_level == 0
    rt.reset()
    rt.obs_noise_level = 1.0
    rt.step(*state)
    diff = np.abs(rt.last_obs - clean)
    half = obs_decl.noise_vector(n)
    assert (diff <= half + 1e-5).all() and diff.max() > 0.5 * half.max()


def test_runtime_refuses_mismatched_bundle(bundle):
    task, env, _, out = bundle
    names = list(env.cfg.asset.joint_names)
    with pytest.raises(BundleError, match="joints do not match"):
        SrlRuntime(out, joint_names=names[:-1] + ["elbow"])
    with pytest.raises(BundleError, match="for robot"):
        SrlRuntime(out, robot="cassie")
    # joint order is mapped by name, not position
    rt = SrlRuntime(out, joint_names=names[::-1])
    assert list(rt.to_bundle) == list(range(len(names)))[::-1]


def test_nan_sensor_input_goes_to_damping(bundle):
    task, env, _, out = bundle
    rt = SrlRuntime(out)
    rt.reset()
    n = len(rt.default)
    q, dq = rt.default.copy(), np.zeros(n)
    target = rt.step([1, 0, 0, 0], [0, 0, 0], [0, 0, 0], q, dq)
    assert not rt.damping[0] and np.all(target >= rt.lower) and np.all(target <= rt.upper)
    dq[0] = 1.0
    held = rt.step([1, 0, 0, 0], [float("nan"), 0, 0], [0, 0, 0], q, dq)
    assert rt.damping[0]
    np.testing.assert_array_equal(held, target)   # the last valid targets
    tau = rt.torques(held, q, dq)
    np.testing.assert_allclose(tau, -rt.kd * dq)
    rt.reset()
    assert not rt.damping[0]


@pytest.mark.parametrize("bad", [float("inf"), -float("inf"), float("nan"), 1e6])
def test_a_bad_joint_reading_never_gives_an_absurd_target_or_torque(bundle, bad):
    """A non-finite or out-of-range encoder reading switches to damping: the targets are the last
    valid ones (or, with none yet, the measured angles where finite, the default pose where not),
    within the joint ranges; the torques are finite damping torques within the limits."""
    task, env, _, out = bundle
    n = len(SrlRuntime(out).default)
    for first in (True, False):
        rt = SrlRuntime(out)
        rt.reset()
        q, dq = rt.default.copy(), np.zeros(n)
        valid = None if first else rt.step([1, 0, 0, 0], [0, 0, 0], [0, 0, 0], q, dq)
        q[2], dq[3] = bad, bad
        target = rt.step([1, 0, 0, 0], [0, 0, 0], [0, 0, 0], q, dq)
        assert rt.damping[0] and np.isfinite(target).all()
        assert np.all(target >= rt.lower) and np.all(target <= rt.upper)
        if valid is not None:
            np.testing.assert_array_equal(target, valid)
        else:
            expect = np.clip(np.where(np.isfinite(q), q, rt.default), rt.lower, rt.upper)
            np.testing.assert_allclose(target, expect)
        tau = rt.torques(target, q, dq)
        assert np.isfinite(tau).all() and np.all(np.abs(tau) <= rt.tau_max + 1e-12)
        want = np.clip(-rt.kd[3] * bad, -rt.tau_max[3], rt.tau_max[3]) if np.isfinite(bad) else 0.0
        assert tau[3] == pytest.approx(want)   # damping: -kd dq, 0 for a non-finite dq
        np.testing.assert_allclose(np.delete(tau, 3), 0.0)   # every other joint at rest: no torque


def test_inputs_of_the_wrong_size_are_a_bundle_error_naming_the_sizes(bundle):
    task, env, _, out = bundle
    rt = SrlRuntime(out, num_robots=2)
    rt.reset()
    n = len(rt.default)
    good = [np.tile(x, (2, 1)) for x in ([1.0, 0, 0, 0], [0, 0, 0], [0, 0, 0], rt.default, np.zeros(n))]
    rt.step(*good)
    for i, (name, size) in enumerate((("imu_quat", 4), ("gyro", 3), ("lin_vel_base", 3), ("q", n), ("dq", n))):
        bad = list(good)
        bad[i] = good[i][:, :-1]
        with pytest.raises(BundleError, match=rf"{name} has shape \(2, {size - 1}\); this runtime takes \(2, {size}\)"):
            rt.step(*bad)
    with pytest.raises(BundleError, match=r"q has shape \(3, "):
        rt.step(*good[:3], np.tile(rt.default, (3, 1)), good[4])
    with pytest.raises(BundleError, match="target has shape"):
        rt.torques(np.zeros(n + 1), good[3][0], good[4][0])


def test_a_bundle_of_an_older_format_is_refused_in_one_line(bundle, tmp_path):
    task, env, _, out = bundle
    model = onnx.load(os.path.join(out, "policy.onnx"))
    for p in model.metadata_props:
        if p.key == "legged_srl":
            facts = json.loads(p.value)
            facts["bundle_version"] = 1
            p.value = json.dumps(facts)
    onnx.save_model(model, str(tmp_path / "policy.onnx"))
    with pytest.raises(BundleError, match=f"bundle format 1, this runtime reads {BUNDLE_VERSION}; re-export it"):
        SrlRuntime(str(tmp_path))


RUNTIME_WITHOUT_TORCH = """
import importlib.abc, sys
import numpy as np

class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] in ("torch", "warp", "mujoco_warp", "rsl_rl", "tensordict"):
            raise ImportError("this runtime must not import " + name)

sys.meta_path.insert(0, Block())
from deploy.runtime import SrlRuntime
rt = SrlRuntime(sys.argv[1])
rt.reset()
q, dq = rt.default.copy(), np.zeros(len(rt.default))
for _ in range(50):
    target = rt.step([1, 0, 0, 0], [0, 0, 0], [0, 0, 0], q, dq, touchdown=[True])
    tau = rt.torques(target, q, dq)
assert np.isfinite(tau).all() and not rt.damping[0]
print("steps ok")
"""


@pytest.mark.parametrize("task", ["go2_jump", "x02_jump"])
def test_runtime_runs_without_torch_warp_or_rsl_rl(task):
    """deploy/ needs numpy and onnxruntime only: the runtime on a shipped bundle with torch, warp and
    rsl_rl made unimportable builds, steps the feedforward and the policy, and gives finite torques."""
    r = subprocess.run([sys.executable, "-c", RUNTIME_WITHOUT_TORCH, os.path.join(POLICIES_DIR, task)],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "steps ok" in r.stdout, r.stderr[-2000:]


def test_sim2sim_refuses_other_robots_bundle(bundle):
    task, env, _, out = bundle
    other = "x02_jump" if task.startswith("go2") else "go2_jump"
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "sim2sim.py"), "--task", other, "--bundle", out,
                        "--episodes", "1"], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "bundle is for robot" in lines[0]


def test_yaml_has_same_facts(bundle):
    import yaml

    _, _, _, out = bundle
    meta = load_metadata(os.path.join(out, "policy.onnx"))
    with open(os.path.join(out, "deploy.yaml")) as f:
        y = yaml.safe_load(f)
    assert json.loads(json.dumps(y)) == json.loads(json.dumps(meta))


SHIPPED = sorted(os.listdir(POLICIES_DIR))


def test_the_two_main_tasks_have_shipped_bundles():
    assert {"go2_jump", "x02_jump"} <= set(SHIPPED)


def test_torque_demand_is_the_models_actuator_force(bundle):
    """rt.torques(..., clamp=False) is the PD's demand; clamped, it is the force MuJoCo's position
    actuators apply at that instant (the model carrying the bundle's gains), which sim2sim's torque
    rows compare with the limits."""
    import mujoco

    from legged_srl.sim import default_qpos, load_model
    from legged_srl.sim.model import joint_qpos_adr, set_pd_gains

    task, env, _, out = bundle
    cfg, _ = task_registry.get_cfgs(task)
    rt = SrlRuntime(out)
    model = load_model(cfg)
    set_pd_gains(model, rt.meta)
    d = mujoco.MjData(model)
    qadr, dadr = joint_qpos_adr(model)
    rng = np.random.default_rng(0)
    d.qpos[:] = default_qpos(model, cfg)
    d.qpos[qadr] += rng.uniform(-0.3, 0.3, len(qadr))
    d.qvel[dadr] = rng.uniform(-3.0, 3.0, len(dadr))
    q, dq = d.qpos[qadr].copy(), d.qvel[dadr].copy()
    target = np.clip(q + rng.uniform(-1.0, 1.0, len(q)), rt.lower[rt.to_robot], rt.upper[rt.to_robot])
    d.ctrl[:] = target
    mujoco.mj_forward(model, d)
    demand = rt.torques(target, q, dq, clamp=False)
    limit = rt.tau_max[rt.to_robot]
    assert (np.abs(demand) > limit).any() and (np.abs(demand) < limit).any()
    np.testing.assert_allclose(rt.torques(target, q, dq), np.clip(demand, -limit, limit))
    np.testing.assert_allclose(d.actuator_force, np.clip(demand, -limit, limit), rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("task", SHIPPED)
def test_sim2sim_runs_on_shipped_bundle(task, tmp_path):
    out = tmp_path / "m.json"
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "sim2sim.py"), "--task", task, "--episodes", "5",
                        "--json", str(out)], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-1500:]
    assert "| success rate (trials: commanded jumps landed, no fall) |" in r.stdout
    assert "| survival (episodes without a fall) |" in r.stdout and "| velocity tracking error (%) |" in r.stdout
    m = json.loads(out.read_text())
    trials = m["summary"]["trials"]   # about 6 commanded jumps per 10 s episode, each counted once
    assert len(m["episodes"]["success"]) == 5 and trials == sum(m["episodes"]["trials"]) >= 25
    assert f"({trials:.0f} trials)" in r.stdout
    assert 0.0 <= m["summary"]["success"] <= 1.0
    per_joint = m["summary"]["torque_per_joint"]
    assert len(per_joint) == len(task_registry.get_cfgs(task)[0].asset.joint_names)
    assert all(0.0 < j["mean_frac"] < 1.0 and 0.0 <= j["at_limit"] <= 1.0 for j in per_joint.values())
    assert max(j["at_limit"] for j in per_joint.values()) <= max(m["episodes"]["torque_at_limit"]) + 1e-12


@pytest.mark.parametrize("feedforward", ["none", "oscillator"])
def test_sim2sim_runs_baseline_bundles_with_their_own_feedforward(feedforward, tmp_path):
    """An RL-only (feedforward none) or w/o-FSM (cosine oscillator) bundle runs in sim2sim with the
    feedforward it was trained with, which the bundle names."""
    from legged_srl.slip.oscillator import CosineOscillator
    from legged_srl.eval.sim2sim import open_runtime, run_sim2sim

    cfg, tcfg = task_registry.get_cfgs("go2_jump")
    cfg.env.num_envs = 2
    cfg.control.feedforward = feedforward
    env = task_registry.make_env("go2_jump", cfg, sim_backend="mujoco", sim_device="cpu")
    actor = SrlRunner(env, rsl_rl_cfg(tcfg), log_dir=None, device="cpu").alg.get_policy()
    out = str(tmp_path)
    export_bundle(actor, env, "go2_jump", out)
    runtime = open_runtime(out, task_registry.get_cfgs("go2_jump")[0], 2, 0)
    assert runtime.meta["feedforward"] == feedforward
    assert runtime.use_ff == (feedforward != "none")
    assert isinstance(runtime.ff.gen, CosineOscillator) == (feedforward == "oscillator")
    metrics, _ = run_sim2sim(runtime, cfg, 2, 0.5, False, 0)
    assert len(metrics["success"]) == 2 and np.isfinite(metrics["body_pos_err_mean"]).all()


def test_sim2sim_conditions_set_the_dr_rows_and_the_model():
    """sim2sim's conditions outside training: an absolute joint value becomes that DR row fixed, xS
    scales the model's own (the row off), latency in ms becomes control steps (a multiple, or
    refused), and the rest set their DR rows."""
    import copy

    from legged_srl.eval.sim2sim import Conditions
    from legged_srl.sim import load_model
    from legged_srl.sim.model import joint_qpos_adr

    cfg = task_registry.get_cfgs("go2_jump")[0]
    model = load_model(cfg)
    _, dofs = joint_qpos_adr(model)
    base = model.body(cfg.asset.base_body).id
    dr = copy.copy(cfg.domain_rand)
    Conditions(joint_damping=2.0, joint_armature="x3", latency_ms=20, push_vel=0.8, push_interval_s=2.0,
               ground_friction=0.4, mass_scale=1.2).apply(dr, model, base, dofs, 0.01)
    assert dr.joint_damping == (2.0, 2.0) and dr.joint_armature is None and dr.action_latency_steps == (2, 2)
    np.testing.assert_allclose(model.dof_armature[dofs], 3 * load_model(cfg).dof_armature[dofs])
    assert (dr.push_vel_xy, dr.push_interval_s, dr.friction) == (0.8, 2.0, (0.4, 0.4))
    assert dr.base_mass_delta_kg[0] == dr.base_mass_delta_kg[1] == pytest.approx(0.2 * model.body_mass[base])
    assert cfg.domain_rand.joint_damping == (0.0, 2.5)   # the task's own config untouched
    with pytest.raises(ValueError, match="must be a multiple of the bundle's control step"):
        Conditions(latency_ms=15).apply(copy.copy(cfg.domain_rand), model, base, dofs, 0.01)


@pytest.mark.parametrize("task", ["go2_jump", "x02_jump"])
def test_sim2sim_gives_the_runtime_the_bases_velocity_not_the_imus(task):
    """The policy observed the base origin's velocity (base frame) in training; the Go2's IMU sits off
    the origin, so its velocimeter's reading less gyro x lever arm is what sim2sim passes on."""
    import mujoco

    from legged_srl.eval.sim2sim import base_velocity, imu_lever_arm
    from legged_srl.math import quat_rotate_inverse
    from legged_srl.sim import load_model

    cfg = task_registry.get_cfgs(task)[0]
    model = load_model(cfg)
    data = mujoco.MjData(model)
    data.qpos[2] = 1.0
    data.qvel[:6] = [0.4, -0.2, 0.3, 1.5, -2.0, 0.8]
    mujoco.mj_forward(model, data)
    sens = lambda name: data.sensor(name).data.copy()  # noqa: E731
    lever = imu_lever_arm(model, model.body(cfg.asset.base_body).id)
    truth = quat_rotate_inverse(torch.tensor(data.qpos[None, 3:7]), torch.tensor(data.qvel[None, 0:3]))[0].numpy()
    np.testing.assert_allclose(base_velocity(sens("imu_linvel"), sens("imu_gyro"), lever), truth, atol=1e-9)
    if task == "go2_jump":   # an IMU off the origin: its raw reading is not the base's
        assert np.abs(sens("imu_linvel") - truth).max() > 0.05


def test_sim2sim_runs_under_conditions_and_says_which(tmp_path):
    out = tmp_path / "m.json"
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "sim2sim.py"), "--task", "go2_jump", "--episodes", "2",
                        "--seconds", "0.5", "--joint_damping", "2", "--latency_ms", "20", "--joint_noise", "0.01",
                        "--json", str(out)], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-1500:]
    assert "joint damping 2 N m s/rad, action latency 20 ms, encoder noise 0.01 rad" in r.stdout.splitlines()[0]
    m = json.loads(out.read_text())
    assert m["conditions"]["joint_damping"] == 2.0 and m["conditions"]["latency_ms"] == 20.0
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "sim2sim.py"), "--task", "go2_jump",
                        "--joint_damping", "x5", "--no_domain_rand"], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 2 and "drop --no_domain_rand" in r.stderr and "Traceback" not in r.stderr


def test_sim2sim_robustness_runs_each_condition_and_latency_shows(tmp_path):
    """--robustness: one row per condition, each changing the run (the same seed's episodes differ
    from as trained); the shipped Go2 bundle, trained with those DR rows, stays up in every one."""
    out = tmp_path / "r.json"
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "sim2sim.py"), "--task", "go2_jump", "--robustness",
                        "--episodes", "2", "--seconds", "1.5", "--json", str(out)],
                       capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-1500:]
    rows = json.loads(out.read_text())["robustness"]
    assert list(rows) == ["as trained", "joint damping 2.0 N m s/rad", "joint friction loss 0.3 N m",
                          "action latency 10 ms", "action latency 20 ms"]
    assert all(f"| {name} |" in r.stdout for name in rows)
    for name, m in rows.items():
        assert m["survival"] == 1.0, (name, m)
        if name != "as trained":
            assert any(m[k] != rows["as trained"][k] for k in ("jump_height", "torque_at_limit", "body_pos_err_mean")), name
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "sim2sim.py"), "--task", "go2_jump", "--robustness",
                        "--latency_ms", "10"], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 2 and "--robustness runs its own conditions" in r.stderr and "Traceback" not in r.stderr


def test_sim2sim_on_another_mjcf_of_the_robot_gives_our_models_metrics(tmp_path):
    """--model: a copy of our Go2 whose actuators are torque motors under other names, with no
    sensors and no foot sites, and whose joints carry the J_joint names: sim2sim rebuilds it (position
    actuators with the bundle's PD, foot sites at the foot spheres, the task's sensors) and measures
    what it measures on our model. A model missing a joint is a one-line error naming it."""
    import re

    from legged_srl import ROBOTS_DIR

    src = open(os.path.join(ROBOTS_DIR, "go2", "go2.xml")).read()
    robot = re.sub(r"<sensor>.*?</sensor>", "", src, flags=re.S)
    robot = re.sub(r'\s*<site name="(FL|FR|RL|RR)_foot"[^>]*/>', "", robot)
    robot = re.sub(r'<position name="(\w+)" joint="(\w+)" class="\w+"/>', r'<motor name="\1_motor" joint="\2"/>', robot)
    assert robot.count("<motor ") == 12 and '<site name="FL_foot"' not in robot and "<sensor>" not in robot
    (tmp_path / "go2.xml").write_text(robot)
    (tmp_path / "scene.xml").write_text(open(os.path.join(ROBOTS_DIR, "go2", "scene_flat.xml")).read())
    out = {}
    for name, extra in (("ours", []), ("theirs", ["--model", str(tmp_path / "scene.xml")])):
        r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "sim2sim.py"), "--task", "go2_jump", "--episodes", "3",
                            "--seconds", "2", "--json", str(tmp_path / f"{name}.json"), *extra],
                           capture_output=True, text=True, timeout=300, cwd=ROOT)
        assert r.returncode == 0, r.stderr[-1500:]
        out[name] = json.loads((tmp_path / f"{name}.json").read_text())["summary"]
    assert out["ours"]["jumps"] > 0
    for k, v in out["ours"].items():
        if not isinstance(v, dict):
            assert out["theirs"][k] == pytest.approx(v, abs=1e-9, nan_ok=True), k
    (tmp_path / "go2.xml").write_text(robot.replace('name="RR_calf_joint"', 'name="RR_knee"').replace(
        'joint="RR_calf_joint"', 'joint="RR_knee"'))
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "sim2sim.py"), "--task", "go2_jump", "--episodes", "1",
                        "--model", str(tmp_path / "scene.xml")], capture_output=True, text=True, timeout=300, cwd=ROOT)
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(err) == 1 and "no joint named J or J_joint for ['RR_calf']" in err[0], r.stderr
