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

from deploy.runtime import BundleError, SrlRuntime, load_metadata
from legged_srl import obs as obs_decl
from legged_srl.sim.model import model_facts
from legged_srl.utils.export import export_bundle
from legged_srl.utils.ppo import SrlRunner, rsl_rl_cfg
from legged_srl.utils.task_registry import task_registry

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def make(task, n=4, servo=None, force_feedforward=0.0):
    cfg, tcfg = task_registry.get_cfgs(task)
    cfg.env.num_envs = n
    cfg.control.force_feedforward = force_feedforward
    if servo:
        cfg.control.attitude_servo, cfg.control.attitude_servo_states = servo
    cfg.domain_rand.enabled = False
    cfg.init_state.joint_noise = 0.0
    env = task_registry.get_env_class(task)(cfg, sim_backend="mujoco", sim_device="cpu")
    runner = SrlRunner(env, rsl_rl_cfg(tcfg), log_dir=None, device="cpu")
    actor = runner.alg.get_policy()
    with torch.no_grad():   # a non-trivial normalizer, so the test sees it inside the ONNX file
        actor.obs_normalizer._mean.uniform_(-0.5, 0.5)
        actor.obs_normalizer._std.uniform_(0.5, 2.0)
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
    from legged_srl.utils.export import load_bundle_actor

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
    """Same state -> the runtime builds the env's (noise-free) observation, term by term."""
    task, env, _, out = bundle
    n = env.num_envs
    env.reset_idx(torch.arange(n))
    env._update_state()
    rt = SrlRuntime(out, joint_names=list(env.cfg.asset.joint_names), num_robots=n)
    rt.reset(None, com_x=env.sim.sensor("com_pos")[:, 0].double().numpy())
    for k in range(30):
        a = torch.zeros(n, env.num_actions)
        env.step(a)
        q, dq = env.q.double().numpy(), env.dq.double().numpy()
        rt.step(env.base_quat.double().numpy(), env.ang_vel_base.double().numpy(),
                env.lin_vel_base.double().numpy(), q, dq)
        ref = obs_decl.build(env._obs_values(), env.num_actions).numpy()
        for t in obs_decl.declaration(env.num_actions):
            sl = slice(t["start"], t["start"] + t["size"])
            np.testing.assert_allclose(rt.last_obs[:, sl], ref[:, sl], atol=2e-4, rtol=0, err_msg=f"{t['name']} at step {k}")


def test_attitude_servo_same_in_env_and_runtime(tmp_path):
    """control.attitude_servo: the runtime adds to a_ff what the env adds, from the same state."""
    from legged_srl.slip.feedforward import attitude_servo

    env, actor = make("x02_jump", servo=({"ankle_pitch": [2.0, 0.05], "hip_pitch": [-0.5, 0.0]}, [-1, 0, 1]))
    export_bundle(actor, env, "x02_jump", str(tmp_path))
    meta = load_metadata(os.path.join(tmp_path, "policy.onnx"))
    names = meta["joint_names"]
    assert meta["attitude_servo"]["states"] == [-1, 0, 1]
    assert [g for g, nm in zip(meta["attitude_servo"]["gains"], names) if "knee" in nm] == [[0.0, 0.0]] * 2
    assert [g for g, nm in zip(meta["attitude_servo"]["gains"], names) if "ankle_pitch" in nm] == [[2.0, 0.05]] * 2
    n = env.num_envs
    env.reset_idx(torch.arange(n))
    env._update_state()
    rt = SrlRuntime(str(tmp_path), joint_names=list(env.cfg.asset.joint_names), num_robots=n)
    rt.reset(None, com_x=env.sim.sensor("com_pos")[:, 0].double().numpy())
    biggest = 0.0
    for k in range(40):
        state = [x.double().numpy() for x in (env.base_quat, env.ang_vel_base, env.lin_vel_base, env.q, env.dq)]
        rt.step(*state)
        env.step(torch.zeros(n, env.num_actions))
        a_ff_rt = rt.last_obs[:, obs_decl.declaration(env.num_actions)[4]["start"]:][:, :env.num_actions] + state[3]
        np.testing.assert_allclose(a_ff_rt, env.a_ff.double().numpy(), atol=2e-4, rtol=0, err_msg=f"step {k}")
        off = attitude_servo(state[0], state[1], rt.ff.gen.state, *rt.servo)
        biggest = max(biggest, float(np.abs(off).max()))
    assert biggest > 1e-3   # the servo acted


def test_force_feedforward_same_in_env_and_runtime(tmp_path):
    """control.force_feedforward: the bundle carries the gain and the runtime's a_ff is the env's, the
    push included (where the force term moves the targets)."""
    env, actor = make("go2_jump", force_feedforward=1.0)
    env.cfg.control.force_feedforward_states = [0, 1]
    env.ff.force_states = [0, 1]
    kp = env.model.actuator_gainprm[:, 0].copy()
    env.use_pd_gains({**model_facts(env.model, env.cfg), "kp": list(1.5 * kp)})   # as play.py's trained gains do
    np.testing.assert_allclose(env.ff._inv_kp.numpy(), 1 / (1.5 * kp[np.array(env.ff.index)]), rtol=1e-6)
    export_bundle(actor, env, "go2_jump", str(tmp_path))
    meta = load_metadata(os.path.join(tmp_path, "policy.onnx"))
    assert meta["force_feedforward"] == 1.0 and meta["force_feedforward_states"] == [0, 1]
    n = env.num_envs
    env.reset_idx(torch.arange(n))
    env._update_state()
    rt = SrlRuntime(str(tmp_path), joint_names=list(env.cfg.asset.joint_names), num_robots=n)
    rt.reset(None, com_x=env.sim.sensor("com_pos")[:, 0].double().numpy())
    start = obs_decl.declaration(env.num_actions)[4]["start"]
    biggest = 0.0
    for k in range(90):
        state = [x.double().numpy() for x in (env.base_quat, env.ang_vel_base, env.lin_vel_base, env.q, env.dq)]
        rt.step(*state)
        env.step(torch.zeros(n, env.num_actions))
        a_ff_rt = rt.last_obs[:, start:start + env.num_actions] + state[3]
        np.testing.assert_allclose(a_ff_rt, env.a_ff.double().numpy(), atol=2e-3, rtol=0, err_msg=f"step {k}")
        t = rt.ff.gen.targets()
        tau = rt.ff.leg_torques(t, rt.ff.ik.solve(rt.ff.foot_targets(t), clamp=True))
        biggest = max(biggest, float(np.abs(tau).max()))
    assert biggest > 5.0   # the push's torques (N m) moved the targets


def test_attitude_servo_gains_and_states():
    from legged_srl.slip.feedforward import attitude_servo, servo_gains

    names = ["l_hip_pitch", "l_knee", "l_ankle_pitch"]
    assert servo_gains(names, {}) is None
    assert servo_gains(names, {"pitch": [1, 0], "ankle_pitch": [2, 0.1]}) == [[1, 0], [0, 0], [2, 0.1]]
    gains = np.array(servo_gains(names, {"ankle_pitch": [2, 0.1]}))
    half = np.sin(0.1 / 2)   # 0.1 rad of pitch about +y
    quat = np.array([[np.cos(0.05), 0, half, 0]] * 3)
    gyro = np.array([[0, 0.5, 0]] * 3)
    state = np.array([1, 2, 0])
    off = attitude_servo(quat, gyro, state, gains, [1, 0])
    np.testing.assert_allclose(off[:, 2], [2 * 0.1 + 0.1 * 0.5, 0, 2 * 0.1 + 0.1 * 0.5], atol=1e-9)
    assert not off[:, :2].any()
    t = attitude_servo(*(torch.as_tensor(x) for x in (quat, gyro, state, gains)), [1, 0])
    np.testing.assert_allclose(t.numpy(), off, atol=1e-12)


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
    target = rt.step([1, 0, 0, 0], [float("nan"), 0, 0], [0, 0, 0], q, dq)
    assert rt.damping[0]
    tau = rt.torques(target, q, dq)
    np.testing.assert_allclose(tau, -rt.kd * dq)
    rt.reset()
    assert not rt.damping[0]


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
    r = subprocess.run([sys.executable, "-c", RUNTIME_WITHOUT_TORCH, os.path.join(ROOT, "deploy", "policies", task)],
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


SHIPPED = sorted(os.listdir(os.path.join(ROOT, "deploy", "policies")))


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
    assert "| success rate |" in r.stdout and "| velocity tracking error (%) |" in r.stdout
    m = json.loads(out.read_text())
    assert len(m["episodes"]["success"]) == 5
    assert 0.0 <= m["summary"]["success"] <= 1.0
    per_joint = m["summary"]["torque_per_joint"]
    assert len(per_joint) == len(task_registry.get_cfgs(task)[0].asset.joint_names)
    assert all(0.0 < j["mean_frac"] < 1.0 and 0.0 <= j["at_limit"] <= 1.0 for j in per_joint.values())
    assert max(j["at_limit"] for j in per_joint.values()) <= max(m["episodes"]["torque_at_limit"]) + 1e-12


def test_sim2sim_hold_attitude_shows_what_the_x02_policy_loses_to_pitch():
    """--hold_attitude W (a diagnosis): with its trunk held level from outside the shipped X02
    policy jumps further and tracks the SLIP's forward velocity closer than on its own, and the
    table says the trunk was held."""
    from legged_srl.utils.sim2sim import open_runtime, run_sim2sim, summarize

    cfg = task_registry.get_cfgs("x02_jump")[0]
    out = {}
    for w in (0.0, 10.0):
        rt = open_runtime(os.path.join(ROOT, "deploy", "policies", "x02_jump"), cfg, 4, 0)
        out[w] = summarize(run_sim2sim(rt, cfg, 4, seconds=4.0, hold_attitude=w)[0])
    assert out[10.0]["jump_distance_achieved"] > out[0.0]["jump_distance_achieved"] + 0.03, out
    assert abs(out[10.0]["vel_track_err_pct"]) < abs(out[0.0]["vel_track_err_pct"]) - 10, out
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "sim2sim.py"), "--task", "x02_jump", "--episodes", "1",
                        "--seconds", "1", "--hold_attitude", "10"], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0 and "trunk held level from outside (W 10 rad/s)" in r.stdout, r.stderr[-1500:]


def test_sim2sim_attitude_servo_lengthens_the_x02_jump():
    """--attitude_servo ankle_pitch=2,0.05: the shipped X02 policy with an ankle servo on the trunk pitch in
    the push jumps further than without (docs/experiments.md: -2.3 % against -28.7 % over 200 episodes);
    a malformed or unmatched value is refused in one line."""
    from legged_srl.utils.sim2sim import open_runtime, run_sim2sim, summarize

    cfg = task_registry.get_cfgs("x02_jump")[0]
    out = {}
    for servo in (False, True):
        rt = open_runtime(os.path.join(ROOT, "deploy", "policies", "x02_jump"), cfg, 8, 0)
        assert rt.servo is None   # the shipped bundle predates the option
        if servo:
            rt.servo = (np.array([[2.0, 0.05] if "ankle_pitch" in n else [0.0, 0.0] for n in rt.meta["joint_names"]]), [1])
        out[servo] = summarize(run_sim2sim(rt, cfg, 8, seconds=4.0)[0])
    assert out[True]["jump_distance_achieved"] > out[False]["jump_distance_achieved"] + 0.02, out
    for bad, says in (("ankle_pitch=2", "expected JOINT=KP,KD"), ("toe=1,0", "match no joint")):
        r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "sim2sim.py"), "--task", "x02_jump", "--episodes", "1",
                            "--attitude_servo", bad], capture_output=True, text=True, timeout=300, cwd=ROOT)
        assert r.returncode == 2 and says in r.stderr and "Traceback" not in r.stderr, r.stderr[-1500:]


@pytest.mark.parametrize("feedforward", ["none", "oscillator"])
def test_sim2sim_runs_baseline_bundles_with_their_own_feedforward(feedforward, tmp_path):
    """An RL-only (feedforward none) or w/o-FSM (cosine oscillator) bundle runs in sim2sim with the
    feedforward it was trained with, which the bundle names."""
    from legged_srl.slip.oscillator import CosineOscillator
    from legged_srl.utils.sim2sim import open_runtime, run_sim2sim

    cfg, tcfg = task_registry.get_cfgs("go2_jump")
    cfg.env.num_envs = 2
    cfg.control.feedforward = feedforward
    env = task_registry.get_env_class("go2_jump")(cfg, sim_backend="mujoco", sim_device="cpu")
    actor = SrlRunner(env, rsl_rl_cfg(tcfg), log_dir=None, device="cpu").alg.get_policy()
    out = str(tmp_path)
    export_bundle(actor, env, "go2_jump", out)
    runtime = open_runtime(out, task_registry.get_cfgs("go2_jump")[0], 2, 0)
    assert runtime.meta["feedforward"] == feedforward
    assert runtime.use_ff == (feedforward != "none")
    assert isinstance(runtime.ff.gen, CosineOscillator) == (feedforward == "oscillator")
    metrics, _ = run_sim2sim(runtime, cfg, 2, 0.5, False, 0)
    assert len(metrics["success"]) == 2 and np.isfinite(metrics["body_pos_err_mean"]).all()
