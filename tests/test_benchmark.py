"""scripts/benchmark.py at tiny sizes on the CPU: a smoke test of every measurement, not a timing."""
import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_benchmark_measures_both_cpu_backends_and_the_ppo_breakdown(tmp_path):
    out = tmp_path / "bench.json"
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "benchmark.py"), "--task", "go2_jump",
                        "--num_envs", "4", "--sim", "mujoco", "warp", "--device", "cpu", "--seconds", "0.05",
                        "--ppo_iterations", "1", "--breakdown", "--feedforward", "--json", str(out), "--cfg", "sim.nconmax=16"],
                       capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    data = json.loads(out.read_text())
    from legged_srl.envs import task_registry

    steps = task_registry.get_cfgs("go2_jump")[1].runner.num_steps_per_env
    assert data["info"]["device"].startswith("CPU") and data["info"]["mujoco"]
    rows = {row["sim"]: row for row in data["results"]}
    assert set(rows) == {"mujoco", "warp"}
    for row in rows.values():
        assert row["num_envs"] == 4
        assert row["physics_steps_per_s"] > 0 and row["env_steps_per_s"] > 0 and row["ppo_env_steps_per_s"] > 0
        assert row["step_mode"] == row["ppo_mode"] == "eager"   # no CUDA graph on the CPU
        parts = row["ppo_iteration_ms"]
        assert set(parts) == {"act", "env_step", "store", "returns", "update", "log"}
        assert all(v >= 0 for v in parts.values()) and parts["env_step"] > 0 and parts["update"] > 0
        # the parts are the learn loop's own calls, so they add up to about one learn() iteration.
        # Not a timing: the two are single iterations timed apart on a shared machine, so the bounds
        # only catch a wrong unit (s for ms: 1000x) or a wrong count of steps per iteration (24x).
        learn_ms = 1e3 * steps * row["num_envs"] / row["ppo_env_steps_per_s"]
        assert 0.1 * learn_ms < sum(parts.values()) < 10 * learn_ms
    assert "ms per PPO iteration" in r.stdout
    # the SLIP FSM + IK alone, once per (task, envs): on torch and on numpy
    ff = rows["mujoco"]["feedforward_ms"]
    assert set(ff) == {"torch", "numpy"} and all(v > 0 for v in ff.values())
    assert "feedforward_ms" not in rows["warp"] and "SLIP FSM + IK alone" in r.stdout
    (ratio,) = data["mujoco_over_warp"]
    assert ratio["task"] == "go2_jump" and ratio["num_envs"] == 4
    assert ratio["physics"] == rows["mujoco"]["physics_steps_per_s"] / rows["warp"]["physics_steps_per_s"]
    assert ratio["env_step"] == rows["mujoco"]["env_steps_per_s"] / rows["warp"]["env_steps_per_s"]
    assert "MujocoSim / WarpSim" in r.stdout


def test_benchmark_times_our_ppo_update_against_rsl_rls(tmp_path):
    """--ppo_update rsl_rl ours: one PPO row per update on the same env (before / after in one call)."""
    out = tmp_path / "bench.json"
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "benchmark.py"), "--task", "go2_jump",
                        "--num_envs", "4", "--sim", "mujoco", "--device", "cpu", "--seconds", "0.05",
                        "--ppo_iterations", "1", "--ppo_update", "rsl_rl", "ours", "--json", str(out)],
                       capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    rows = json.loads(out.read_text())["results"]
    assert [row["ppo_update"] for row in rows] == ["rsl_rl", "ours"]
    assert all(row["ppo_env_steps_per_s"] > 0 for row in rows)
    assert rows[0]["env_steps_per_s"] == rows[1]["env_steps_per_s"]   # one env, measured once


def test_benchmark_bad_cfg_is_a_one_line_error():
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "benchmark.py"), "--task", "go2_jump",
                        "--num_envs", "4", "--sim", "mujoco", "--device", "cpu", "--cfg", "sim.no_such_key=1"],
                       capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 2
    assert "sim has no key 'no_such_key'" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("flags, message", [
    (["--num_envs", "0"], "argument --num_envs: '0' must be a finite number > 0"),
    (["--seconds", "-1"], "argument --seconds: '-1' must be a finite number > 0"),
    (["--ppo_iterations", "-2"], "argument --ppo_iterations: '-2' must be a finite number >= 0"),
    (["--device", "tpu"], "--device 'tpu': accepted are cpu, cuda, cuda:N"),
])
def test_benchmark_bad_flag_values_are_one_line_errors(flags, message):
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "benchmark.py"), "--task", "go2_jump", *flags],
                       capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 2
    assert message in r.stderr and "Traceback" not in r.stderr
