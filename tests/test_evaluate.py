"""scripts/evaluate.py on the shipped bundle: both backends, JSON + Markdown + PNG."""
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_evaluate_writes_outputs(tmp_path):
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "evaluate.py"), "--task", "go2_jump", "--episodes", "5",
                        "--device", "cpu", "--out", str(tmp_path)], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    files = set(os.listdir(tmp_path))
    assert {"eval.json", "eval.md", "velocity.png", "body_position_error.png", "foot_error.png"} <= files
    data = json.loads((tmp_path / "eval.json").read_text())
    for side in ("training_backend", "sim2sim"):
        s = data[side]["summary"]
        assert 0.0 <= s["success"] <= 1.0 and s["jump_distance_commanded"] == s["jump_distance_commanded"]
        assert s["trials"] >= 5 * 5 and s["survival"] == 1.0   # ~6 commanded jumps per 10 s episode
    md = (tmp_path / "eval.md").read_text()
    assert "| success rate (trials: commanded jumps landed, no fall) |" in md and "| survival" in md
    assert (tmp_path / "velocity.png").stat().st_size > 10_000
    # the training backend runs at the physics step the bundle's policy trained at
    import yaml
    from deploy import POLICIES_DIR
    with open(os.path.join(POLICIES_DIR, "go2_jump", "deploy.yaml")) as f:
        assert data["training_backend"]["sim_dt"] == yaml.safe_load(f)["sim_dt"]


def test_training_backend_takes_the_bundles_feedforward_and_step():
    """A bundle runs on the training backend as it was trained: with its own feedforward (none /
    oscillator / slip), physics step and controller (a bundle trained on an older controller: no
    force feedforward, no attitude gain, the base as the SLIP mass, another push spring), not the task's."""
    from deploy import POLICIES_DIR
    from deploy.runtime import load_metadata
    from tests.conftest import script

    train_backend_cfg = script("evaluate").train_backend_cfg
    shipped = load_metadata(os.path.join(POLICIES_DIR, "go2_jump", "policy.onnx"))
    older = {**shipped, "force_feedforward": 0.0, "stance_attitude_gain": [0.0, 0.0], "slip_com_shift": None,
             "slip": {**shipped["slip"], "stiffness": [2500.0, 2800.0, 2900.0, 0.0, 2500.0, 2500.0], "placement_gain": 0.0,
                      "whole_body_com": False}}
    for ff in ("none", "oscillator", "slip"):
        cfg = train_backend_cfg("go2_box_jump", {**older, "feedforward": ff, "sim_dt": 0.002}, 3, True)
        assert cfg.control.feedforward == ff and cfg.sim.dt == 0.002 and cfg.env.num_envs == 3
        assert not cfg.terrain.box_curriculum and cfg.rewards.late_stage_iteration == 0
        assert cfg.control.force_feedforward == 0.0 and list(cfg.control.stance_attitude_gain) == [0.0, 0.0]
        assert not cfg.slip.whole_body_com and all(getattr(cfg.slip, k) == v for k, v in older["slip"].items())
    assert train_backend_cfg("go2_jump", shipped, 3, True).slip.whole_body_com == (shipped["slip_com_shift"] is not None)


def test_the_eval_env_runs_the_policys_pd():
    """play.py's and evaluate.py's env: the PD gains the policy trained with (a run's recorded model
    facts, a bundle's), written into the model and the randomizer's nominal values."""
    from legged_srl.envs import task_registry
    from legged_srl.eval.rollout import eval_env_cfg, make_eval_env
    from legged_srl.sim.model import model_facts

    cfg, _ = task_registry.get_cfgs("go2_jump")
    eval_env_cfg(cfg, 2, domain_rand=False)
    env = make_eval_env("go2_jump", cfg, model_facts(task_registry.make_env("go2_jump", cfg).model, cfg), "mujoco", "cpu")
    facts = model_facts(env.model, cfg)
    other = {**facts, "kp": [2 * k for k in facts["kp"]], "kd": [3.0] * len(facts["kd"])}
    env = make_eval_env("go2_jump", cfg, other, "mujoco", "cpu")
    assert env.model.actuator_gainprm[:, 0].tolist() == other["kp"]
    assert (-env.model.actuator_biasprm[:, 2]).tolist() == other["kd"]
    assert env.dr.nom["actuator_gainprm"][:, 0].tolist() == other["kp"]
    assert [m.actuator_gainprm[0, 0] for m in env.sim.models] == [other["kp"][0]] * 2
    # the force feedforward's tau / kp offset is for that PD too
    assert env.ff._kp.tolist() == other["kp"]


def test_convergence_needs_the_length_above_950_and_a_stable_reward():
    from legged_srl.eval.curves import REWARD_WINDOW, converged_iteration, jumping_iteration

    flat = lambda n: [1.0] * n  # noqa: E731
    assert converged_iteration([0, 1, 2, 3, 4], [500, 960, 940, 970, 990], flat(5)) == 3
    assert converged_iteration([0, 1, 2], [960, 970, 900], flat(3)) is None
    assert converged_iteration([], [], []) is None
    # the length holds from iteration 0, the reward climbs 1 -> 2 until iteration 20, then stays:
    # converged once the 10-iteration mean is within 10 % of the final 2.0 (mean >= 1.8)
    it = list(range(40))
    reward = [1.0 + min(i, 20) / 20 for i in it]
    smooth = [sum(reward[max(0, i - REWARD_WINDOW + 1):i + 1]) / len(reward[max(0, i - REWARD_WINDOW + 1):i + 1]) for i in it]
    expected = next(i for i in it if smooth[i] >= 1.8)
    assert 15 < expected < 25 and converged_iteration(it, [990] * 40, reward) == expected
    # a policy that stands: long episodes, never 5 jumps per episode
    assert jumping_iteration([0, 1, 2, 3], [0.0, 4.9, 5.0, 6.0]) == 2
    assert jumping_iteration([0, 1], [0.0, 1.0]) is None


def test_success_counts_commanded_jumps_landed_without_a_fall():
    """Trials: one per reference take-off (entry into state 2). World 0 jumps each time and stays up
    (3 of 3); world 1 stands (0 of 3: the last trial, still open and undecided, is left out);
    world 2 lands twice, then falls in its third trial (2 of 3, and the jump commanded after the
    fall fails too: 2 of 4); world 3 lands its first jump but falls before the second is
    commanded (0 of 1, then 0 of 3)."""
    import math

    import numpy as np

    from legged_srl.eval.metrics import EpisodeRecorder, summarize

    n, steps = 4, 400
    rec = EpisodeRecorder(n, 0.01, np.zeros((n, 2)), 30.0, 30.0)
    level, fallen = [1.0, 0.0, 0.0, 0.0], [math.cos(0.4), math.sin(0.4), 0.0, 0.0]
    z2, z3, feet = np.zeros((n, 2)), np.zeros((n, 3)), np.zeros((n, 4, 3))
    for k in range(steps):
        phase = k % 100   # the reference takes off at steps 20, 120, 220, 320 (flight for 20 steps)
        ref = np.full(n, 2 if 20 <= phase < 40 else 1)
        air = np.array([25 <= phase < 45, False, 25 <= phase < 45, 25 <= phase < 45])   # robot flights: 20 steps
        quat = np.tile(level, (n, 1))
        if k >= 250:
            quat[2] = fallen
        if k >= 100:
            quat[3] = fallen
        rec.update(quat, z3, z3, z2, z2, feet, feet, np.tile(~air[:, None], (1, 4)), np.zeros(n), ref)
    m = rec.results()
    # world 0: 4 take-offs, the last one's landing at step 345 decides it; world 1: 3 decided, the 4th open
    assert m["trials"].tolist() == [4, 3, 4, 4] and m["trials_ok"].tolist() == [4, 0, 2, 0]
    assert m["survival"].tolist() == [1.0, 1.0, 0.0, 0.0]
    assert summarize(m)["success"] == 6 / 15 and summarize(m)["trials"] == 15


def test_performance_table_trains_what_is_missing_then_reuses(tmp_path):
    logs, out = tmp_path / "logs", tmp_path / "out"
    cmd = [sys.executable, os.path.join(ROOT, "scripts", "evaluate.py"), "--table", "performance", "--robot", "go2",
           "--seeds", "1", "--max_iterations", "2", "--num_envs", "8", "--episodes", "2", "--device", "cpu", "--out", str(out)]
    env = {**os.environ, "LEGGED_SRL_LOGS": str(logs)}
    r = subprocess.run(cmd + ["--parallel", "2"], capture_output=True, text=True, timeout=900, cwd=ROOT, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    rows = json.loads((out / "performance.json").read_text())["rows"]
    assert [x["key"] for x in rows] == ["srl", "rlonly", "sliponly", "nofsm", "novel"]
    runs = sorted(os.listdir(logs / "go2_jump"))
    for key in ("srl", "rlonly", "nofsm", "novel"):
        assert any(d.endswith(f"_perf_{key}_s0") for d in runs), runs
    assert len(runs) == 4, runs   # only runs there: the SLIP-only bundle lives under logs/eval/
    assert (logs / "eval" / "go2_jump_sliponly_bundle" / "policy.onnx").is_file()
    for x in rows:
        assert all(0.0 <= s <= 1.0 for s in x["success"]) and len(x["success"]) == 1
        assert len(x["jumps_per_episode"]) == 1 and len(x["distance_per_jump"]) == 1
        assert x["training_steps"] == ([] if x["key"] == "sliponly" else [None])   # 2 iterations: not reached
        assert x["jumping_steps"] == x["training_steps"] and len(x["survival"]) == len(x["trials"]) == 1
    md = (out / "performance.md").read_text()
    for x, line in zip(rows, md.splitlines()[2:]):   # the table prints the JSON's numbers, row by row
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert cells[4] == f"{x['success'][0]:.3f}" and cells[7] == f"{x['jumps_per_episode'][0]:.1f}", (x, line)
        assert cells[6] == f"{x['survival'][0]:.3f}", (x, line)
    assert "| SRL |" in md and "| 0.998 |" in md and "no training" in md and "distance per jump" in md
    assert all(line.count("|") == 10 for line in md.splitlines())   # 9 columns in every row
    # a second call takes the existing runs instead of training again
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=ROOT, env=env)
    assert r.returncode == 0 and "training go2_jump" not in r.stdout and r.stdout.count("using ") == 4
    assert sorted(os.listdir(logs / "go2_jump")) == runs
    # --methods makes only those rows, in table order
    r = subprocess.run(cmd + ["--methods", "nofsm", "rlonly"], capture_output=True, text=True, timeout=900, cwd=ROOT, env=env)
    assert r.returncode == 0 and r.stdout.count("using ") == 2, r.stderr[-2000:]
    assert [x["key"] for x in json.loads((out / "performance.json").read_text())["rows"]] == ["rlonly", "nofsm"]
    # each run was exported (and run in sim2sim) with the feedforward it trained with
    import yaml
    for key, ff in (("srl", "slip"), ("rlonly", "none"), ("nofsm", "oscillator"), ("novel", "slip")):
        run_dir = logs / "go2_jump" / next(d for d in runs if d.endswith(f"_perf_{key}_s0"))
        assert yaml.safe_load((run_dir / "exported" / "deploy.yaml").read_text())["feedforward"] == ff, key
        # RL-only on legged_gym's clipped total, the others on the task's (the Go2's: unclipped)
        clipped = yaml.safe_load((run_dir / "config.yaml").read_text())["env"]["rewards"]["only_positive_rewards"]
        assert clipped == (key == "rlonly"), key
    # a run without the config.yaml train.py writes: a one-line error naming it
    os.remove(logs / "go2_jump" / next(d for d in runs if d.endswith("_perf_rlonly_s0")) / "config.yaml")
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=ROOT, env=env)
    assert r.returncode == 2 and "perf_rlonly_s0: no config.yaml from train.py" in r.stderr, r.stderr[-2000:]
    assert "Traceback" not in r.stderr


def test_a_training_env_world_reset_on_its_fall_counts_as_fallen():
    """The env resets a fallen world within its step, so the state the recorder sees is already the
    next episode's, upright: the fall still counts (evaluate.py's training backend, play.py)."""
    import math

    import torch

    from legged_srl.envs import task_registry
    from legged_srl.eval.metrics import env_recorder, record_env_step

    cfg, _ = task_registry.get_cfgs("go2_jump")
    cfg.env.num_envs, cfg.domain_rand.enabled, cfg.init_state.joint_noise = 2, False, 0.0
    env = task_registry.make_env("go2_jump", cfg, sim_backend="mujoco", sim_device="cpu")
    rec = env_recorder(env)
    for _ in range(5):
        env.step(torch.zeros(2, env.num_actions))
        record_env_step(rec, env)
    qpos, qvel = env.sim.qpos.clone(), env.sim.qvel.clone()
    qpos[1, 3:7] = torch.tensor([math.cos(0.4), math.sin(0.4), 0.0, 0.0])   # 46 deg of roll
    env.sim.reset(torch.tensor([False, True]), qpos, qvel)
    env.step(torch.zeros(2, env.num_actions))
    assert bool(env.reset_buf[1]) and float(env.roll[1].abs()) < 0.3   # reset within the step: upright again
    record_env_step(rec, env)
    assert rec.alive.tolist() == [True, False]
    assert rec.results()["survival"].tolist() == [1.0, 0.0]


def test_box_landing_counts_only_robots_that_reach_the_top_and_stay_up():
    import math

    import numpy as np

    from legged_srl.eval.metrics import EpisodeRecorder

    n = 3
    rec = EpisodeRecorder(n, 0.01, np.zeros((n, 2)), 30.0, 30.0)
    level = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    tilted = level.copy()
    tilted[1] = [math.cos(0.4), math.sin(0.4), 0.0, 0.0]   # robot 1 rolls 46 deg: a fall
    z2, z3 = np.zeros((n, 2)), np.zeros((n, 3))
    feet = np.zeros((n, 4, 3))
    for quat, on_box in ((level, [True, True, False]), (tilted, [True, False, False])):
        rec.update(quat, z3, z3, z2, z2, feet, feet, np.ones((n, 4), dtype=bool), np.zeros(n), np.zeros(n),
                   on_box=np.array(on_box))
    assert rec.results()["box_landed"].tolist() == [1.0, 0.0, 0.0]


def test_reward_by_state_shares_means_and_clipped_steps():
    """play.py's reward table: per SLIP state the share of steps, each term's mean, the total
    before clipping and how often it was negative, on hand-made steps."""
    import numpy as np

    from legged_srl.eval.metrics import RewardByState

    rs = RewardByState(["live", "velocity"])
    rs.update(np.array([1, 1, 2, 2]), np.array([[1.0, -1.5], [1.0, -0.5], [1.0, -0.2], [1.0, -0.4]]))
    rs.update(np.array([1, 2, 2, 2]), np.array([[1.0, -2.0], [1.0, 0.0], [1.0, -0.1], [1.0, -0.3]]))
    rows = {line.split(" | ")[0].lstrip("| "): line for line in rs.table().splitlines()[2:]}
    assert rows["1"] == "| 1 | 0.38 | +1.00 | -1.33 | -0.33 | 0.67 |"     # 3 of 8 steps, 2 of them < 0
    assert rows["2"] == "| 2 | 0.62 | +1.00 | -0.20 | +0.80 | 0.00 |"
    assert rows["all"] == "| all | 1.00 | +1.00 | -0.62 | +0.38 | 0.25 |"


def test_training_steps_follow_a_run_through_its_resumes(tmp_path):
    """A perf run trained in two --resume sittings: "training steps" come from the joined curve
    (config.yaml's resumed_from, a path from another machine), not from the last sitting alone; the
    first episode's worth of iterations of a resumed sitting (its episodes start at random lengths and
    log as short ones) does not count, a dip after it does."""
    import yaml
    from torch.utils.tensorboard import SummaryWriter

    from legged_srl.eval.curves import resume_chain
    from legged_srl.eval.table import run_steps

    # 10 envs x 2 steps per iteration; an episode is 0.04 s / 0.01 s = 4 steps = 2 iterations
    cfg = {"env": {"env": {"num_envs": 10, "episode_length_s": 0.04}, "control": {"control_dt": 0.01}},
           "train": {"runner": {"num_steps_per_env": 2}}}
    for case, resumed, expected in (("dip", [10, 20, 970, 940, 960, 990], 7), ("warmup", [10, 20, 970, 990], 2)):
        first, second = tmp_path / case / "2026-01-01_00-00-00_perf_srl_s0", tmp_path / case / "2026-01-01_01-00-00_perf_srl_s0"
        for d, lengths, src in ((first, [100, 600, 960], None),
                                (second, resumed, f"/elsewhere/logs/go2_jump/{first.name}/model_2.pt")):
            w = SummaryWriter(str(d))
            start = 0 if src is None else 3
            for i, v in enumerate(lengths):
                w.add_scalar("Train/mean_episode_length", v, start + i)
                w.add_scalar("Train/mean_reward", 1.0, start + i)
                w.add_scalar("/jump/per_episode", 5.0 if v > 900 else 1.0, start + i)
            w.close()
            (d / "config.yaml").write_text(yaml.safe_dump({**cfg, "resumed_from": src}))
        assert resume_chain(str(second)) == [str(first), str(second)]
        assert resume_chain(str(first)) == [str(first)]
        # "dip": 940 at iteration 6, after the warm-up (3, 4), counts; "warmup": > 950 from 2 on
        reached, jumping, trained = run_steps(str(second))
        assert reached == (expected + 1) * 20, case
        assert jumping == (2 + 1) * 20, case   # 5 jumps first at iteration 2, in the first sitting
        assert trained == (3 + len(resumed)) * 20, case   # iterations 0 .. 2 + len(resumed)
        assert run_steps(str(first))[0] == (2 + 1) * 20


def test_parallel_cpu_runs_split_the_cores(monkeypatch):
    """train_many's CPU runs side by side each get a share of the cores (OMP_NUM_THREADS), which
    torch and MujocoSim follow; one run alone, or a thread count given, is left as it is."""
    from legged_srl.sim import load_model
    from legged_srl.sim.mujoco_sim import MujocoSim
    from legged_srl.envs import task_registry
    from legged_srl.eval.table import run_env

    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: 8)
    assert run_env("cpu", 2)["OMP_NUM_THREADS"] == "4" and run_env(None, 16)["OMP_NUM_THREADS"] == "1"
    assert "OMP_NUM_THREADS" not in run_env("cpu", 1)
    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    assert run_env("cpu", 2)["OMP_NUM_THREADS"] == "3"
    model = load_model(task_registry.get_cfgs("go2_jump")[0])
    assert MujocoSim(model, 16, 4).nthread == 3
    monkeypatch.delenv("OMP_NUM_THREADS")
    assert MujocoSim(model, 16, 4).nthread == 8 and MujocoSim(model, 16, 4, nthread=2).nthread == 2


def test_video_without_offscreen_opengl_is_one_line():
    """No OSMesa (MUJOCO_GL=osmesa without the library, as on this project's CI machine): one line
    naming what to install, and no stray traceback from the half-made GL context after it."""
    probe = ("import mujoco, sys\n"
             "from legged_srl.eval.video import VideoError, VideoRecorder\n"
             "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body name=\"b\"/></worldbody></mujoco>')\n"
             "try:\n    VideoRecorder(m, 'b', 30)\nexcept VideoError as e:\n    sys.exit(str(e))\n")
    import ctypes.util

    if ctypes.util.find_library("OSMesa"):
        import pytest

        pytest.skip("OSMesa is installed here: the offscreen renderer starts")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, cwd=ROOT,
                       env={**os.environ, "MUJOCO_GL": "osmesa", "PYOPENGL_PLATFORM": "osmesa"})
    err = r.stderr.strip().splitlines()
    assert r.returncode == 1 and len(err) == 1 and "no offscreen OpenGL with MUJOCO_GL=osmesa" in err[0], r.stderr
