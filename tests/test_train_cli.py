"""scripts/train.py on the CPU: checkpoints, resume, interrupt, one-line errors."""
import glob
import os
import signal
import subprocess
import sys
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TRAIN = os.path.join(ROOT, "scripts", "train.py")


def run(*args, timeout=300):
    return subprocess.run([sys.executable, TRAIN, *args], capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def runs(experiment):
    return sorted(glob.glob(os.path.join(ROOT, "logs", experiment, "*")))


@pytest.mark.parametrize("task", ["go2_jump", "x02_jump"])
def test_train_two_iterations_then_resume(task):
    exp = f"test_{task}"
    r = run("--task", task, "--num_envs", "8", "--max_iterations", "2", "--device", "cpu", "--experiment_name", exp)
    assert r.returncode == 0, r.stderr[-2000:]
    run_dir = runs(exp)[-1]
    assert os.path.isfile(os.path.join(run_dir, "model_1.pt"))
    assert os.path.isfile(os.path.join(run_dir, "config.yaml"))
    assert glob.glob(os.path.join(run_dir, "events.out.tfevents.*"))
    r = run("--task", task, "--num_envs", "8", "--max_iterations", "1", "--device", "cpu", "--experiment_name", exp,
            "--resume", "--load_run", os.path.basename(run_dir))
    assert r.returncode == 0, r.stderr[-2000:]
    assert "at iteration 2" in r.stdout and "Learning iteration 2/3" in r.stdout
    assert os.path.isfile(os.path.join(runs(exp)[-1], "model_2.pt"))


def _ignore_sigint():
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.mark.parametrize("inherited", ["default", "ignored", "twice"])
def test_interrupt_writes_checkpoint(inherited):
    """SIGINT ends training with a checkpoint that loads, also in a process that started with SIGINT
    ignored (what a shell does to a job it starts in the background of a script), and also when a
    second SIGINT follows at once (Ctrl-C pressed twice, or relayed by a wrapper such as timeout)."""
    import torch

    exp = f"test_interrupt_{inherited}"
    p = subprocess.Popen([sys.executable, TRAIN, "--task", "go2_jump", "--num_envs", "8", "--max_iterations", "500",
                          "--device", "cpu", "--experiment_name", exp],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT,
                         preexec_fn=_ignore_sigint if inherited == "ignored" else None)
    t0 = time.time()
    for line in p.stdout:
        if "Learning iteration 3/" in line:
            break
        assert time.time() - t0 < 120
    p.send_signal(signal.SIGINT)
    if inherited == "twice":
        for line in p.stdout:
            if "writing a checkpoint" in line:
                break
        p.send_signal(signal.SIGINT)
    out = p.communicate(timeout=60)[0]
    assert p.returncode == 130, out[-2000:]
    assert "interrupted: checkpoint written" in out and "Traceback" not in out, out[-2000:]
    models = glob.glob(os.path.join(runs(exp)[-1], "model_*.pt"))
    assert models and not glob.glob(os.path.join(runs(exp)[-1], "*.tmp"))
    last = max(models, key=lambda f: int(f.rsplit("_", 1)[1][:-3]))
    assert "actor_state_dict" in torch.load(last, map_location="cpu", weights_only=False)


@pytest.mark.parametrize("args,msg", [
    (["--task", "nope"], "unknown task 'nope'; accepted: go2_box_jump, go2_jump"),
    (["--task", "go2_jump", "--num_envs", "0"], "must be a finite number > 0"),
    (["--task", "go2_jump", "--device", "tpu"], "--device 'tpu'"),
    (["--task", "go2_jump", "--disable_reward", "speed"], "reward terms are live"),
    (["--task", "go2_jump", "--resume", "--experiment_name", "test_none_here"], "no runs under"),
    (["--task", "go2_jump", "--cfg", "rewards.nope=1"], "rewards has no key 'nope'"),
    (["--task", "go2_jump", "--cfg", "algorithm.learning_rate=fast"], "takes a number, not 'fast'"),
    (["--task", "go2_jump", "--cfg", "commands.jump_distance=[0.3,"], "'[0.3,' is not a YAML value"),
    (["--task", "go2_jump", "--cfg", "sim.dt=[1,2]"], "'sim.dt=[1,2]': takes a number, not [1, 2]"),
    (["--task", "go2_jump", "--cfg", "commands.jump_distance=0.3"], "takes a list of 2, like [0.3, 0.3], not 0.3"),
    (["--task", "go2_jump", "--cfg", "commands.jump_distance=[a,b]"], "takes a list of 2 numbers"),
    (["--task", "go2_jump", "--cfg", "domain_rand.enabled=2"], "takes true or false"),
    (["--task", "go2_jump", "--num_envs", "4", "--device", "cpu", "--cfg", "rewards.weights.speed=[1,1]"],
     "rewards.weights names 'speed', but there is no such reward term; terms: ['box', 'foot_pos', 'live'"),
    (["--task", "x02_jump", "--cfg", "rewards.weights.velocity=1"], "takes a list of 2, like [2.0, 2.0], not 1"),
    (["--task", "go2_jump", "--cfg", "rewards.weights.velocity.x=1"], "'weights' is a mapping"),
    (["--task", "go2_jump", "--num_envs", "4", "--device", "cpu", "--cfg", "asset.scene=go2/nope.xml"],
     "asset.scene: no MJCF at"),
    (["--task", "go2_jump", "--num_envs", "4", "--device", "cpu", "--init_from", "deploy/policies/x02_jump"],
     "its robot (x02_lite) is not this run's (go2)"),
    (["--task", "go2_jump", "--num_envs", "4", "--device", "cpu", "--init_from", "no/such/bundle"],
     "no policy.onnx there"),
    (["--task", "go2_jump", "--resume", "--init_from", "deploy/policies/go2_jump"], "--resume and --init_from"),
    (["--task", "go2_jump", "--resume", "--preset", "paper"], "--preset sets up a new run"),
    (["--task", "go2_jump", "--load_run", "some_run"], "--load_run/--checkpoint pick the checkpoint to continue: add --resume"),
    (["--task", "go2_jump", "--checkpoint", "50"], "--load_run/--checkpoint pick the checkpoint to continue: add --resume"),
])
def test_bad_input_one_line_exit_2(args, msg):
    r = run(*args, timeout=120)
    assert r.returncode == 2
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and msg in err[0], r.stderr


@pytest.mark.parametrize("script", ["train.py", "evaluate.py"])
@pytest.mark.parametrize("logs", ["/proc/legged_srl_logs", "A_FILE/logs"])
def test_a_logs_folder_that_cannot_be_made_is_a_one_line_error(script, logs, tmp_path):
    """LEGGED_SRL_LOGS where no folder can be made (/proc, or a path through a regular file)."""
    if logs.startswith("A_FILE"):
        (tmp_path / "A_FILE").write_text("a file, not a folder")
        logs = str(tmp_path / logs)
    args = ["--task", "go2_jump", "--device", "cpu"] + (["--num_envs", "4", "--max_iterations", "1"]
                                                         if script == "train.py" else ["--episodes", "1"])
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", script), *args], capture_output=True, text=True,
                       timeout=300, cwd=ROOT, env={**os.environ, "LEGGED_SRL_LOGS": logs})
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(err) == 1 and "cannot create the" in err[0] and "LEGGED_SRL_LOGS" in err[0], r.stderr


@pytest.mark.parametrize("script,args,msg", [
    ("play.py", ["--task", "go2_jump", "--steps", "-1"], "--steps: '-1' must be a finite number > 0"),
    ("play.py", ["--task", "go2_jump", "--num_envs", "0"], "--num_envs: '0' must be a finite number > 0"),
    ("sim2sim.py", ["--task", "go2_jump", "--seconds", "nan"], "--seconds: 'nan' must be a finite number > 0"),
    ("sim2sim.py", ["--task", "go2_jump", "--physics_dt", "0.3"], "--physics_dt 0.3 must divide the bundle's control step"),
    ("evaluate.py", ["--task", "go2_jump", "--device", "cuda"], "--device cuda: no CUDA GPU here; use --device cpu"),
])
def test_other_scripts_bad_input_one_line_exit_2(script, args, msg):
    import torch

    if "cuda" in args and torch.cuda.is_available():
        pytest.skip("this machine has a GPU")
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", script), *args], capture_output=True, text=True,
                       timeout=300, cwd=ROOT)
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(err) == 1 and msg in err[0], r.stderr


def test_train_help_lists_the_tasks():
    r = run("--help", timeout=120)
    assert r.returncode == 0
    assert all(t in r.stdout for t in ("x02_jump,", "x02_jump_random", "go2_jump,", "go2_jump_random", "go2_box_jump"))


def test_cfg_reads_exponent_numbers():
    """YAML takes 1e-4 (no dot) for a string: --cfg makes it the number the key holds."""
    from legged_srl.config import override
    from legged_srl.envs import task_registry

    _, tcfg = task_registry.get_cfgs("go2_jump")
    override(tcfg, "algorithm.learning_rate=1e-4")
    assert tcfg.algorithm.learning_rate == 1e-4 and isinstance(tcfg.algorithm.learning_rate, float)


def test_corrupt_checkpoint_one_line():
    d = os.path.join(ROOT, "logs", "test_corrupt", "run")
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, "model_3.pt"), "w") as f:
        f.write("not a checkpoint")
    r = run("--task", "go2_jump", "--num_envs", "4", "--device", "cpu", "--experiment_name", "test_corrupt",
            "--resume", timeout=120)
    assert r.returncode == 2
    assert "could not be loaded" in r.stderr.strip().splitlines()[-1]


def test_a_cpu_run_takes_longer_rollouts_and_the_user_flags_win():
    """On the CPU (no --num_envs) an iteration is 64 envs x 96 steps and the late stage starts at the
    same env steps as the task's 24-step iterations; --cfg and --max_iterations still have the last word."""
    import yaml

    exp = "test_cpu_defaults"
    r = run("--task", "go2_jump", "--max_iterations", "1", "--device", "cpu", "--experiment_name", exp)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "CPU run: 64 envs x 96 steps per iteration, 1 iterations" in r.stdout
    with open(os.path.join(runs(exp)[-1], "config.yaml")) as f:
        cfg = yaml.safe_load(f)
    assert cfg["env"]["env"]["num_envs"] == 64 and cfg["train"]["runner"]["num_steps_per_env"] == 96
    assert cfg["env"]["rewards"]["late_stage_iteration"] == 75   # 300 iterations x 24 steps = 75 x 96
    r = run("--task", "go2_jump", "--max_iterations", "1", "--device", "cpu", "--experiment_name", exp,
            "--cfg", "runner.num_steps_per_env=24", "--cfg", "rewards.late_stage_iteration=300")
    assert r.returncode == 0, r.stderr[-2000:]
    with open(os.path.join(runs(exp)[-1], "config.yaml")) as f:
        cfg = yaml.safe_load(f)
    assert cfg["train"]["runner"]["num_steps_per_env"] == 24 and cfg["env"]["rewards"]["late_stage_iteration"] == 300


def test_paper_preset_uses_the_papers_tables():
    import yaml

    exp = "test_paper_preset"
    r = run("--task", "go2_jump", "--preset", "paper", "--max_iterations", "1", "--device", "cpu", "--experiment_name", exp)
    assert r.returncode == 0, r.stderr[-2000:]
    with open(os.path.join(runs(exp)[-1], "config.yaml")) as f:
        cfg = yaml.safe_load(f)
    assert cfg["env"]["env"]["num_envs"] == 32
    t = cfg["train"]
    assert t["runner"]["num_steps_per_env"] * 32 == 20480 and t["algorithm"]["num_mini_batches"] == 10   # minibatch 2048
    assert t["policy"]["actor_hidden_dims"] == [512, 512, 512] and t["policy"]["activation"] == "relu"
    a = t["algorithm"]
    assert (a["gamma"], a["lam"], a["num_learning_epochs"], a["entropy_coef"], a["value_loss_coef"], a["clip_param"],
            a["learning_rate"]) == (0.995, 0.95, 3, 0.005, 1.0, 0.2, 3e-4)


def test_torchrun_two_ranks_on_the_cpu():
    """The multi-GPU path (rsl_rl's torchrun support) with two ranks over gloo: both ranks train,
    gradients are averaged, rank 0 alone logs and saves, and the step count covers both ranks."""
    exp = "test_torchrun"
    r = subprocess.run([sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2", TRAIN,
                        "--task", "go2_jump", "--num_envs", "8", "--max_iterations", "2", "--device", "cpu",
                        "--experiment_name", exp], capture_output=True, text=True, timeout=600, cwd=ROOT)
    # each rank's own error comes before torchrun's summary of the failure: keep both
    assert r.returncode == 0, r.stderr[:3000] + "\n...\n" + r.stderr[-1500:]
    new = [d for d in runs(exp) if os.path.isfile(os.path.join(d, "model_1.pt"))]
    assert new, r.stdout[-2000:]
    assert "Total steps: 768" in r.stdout   # 2 iterations x 24 steps x 8 envs x 2 ranks


def small_runner(lr=None, schedule=None):
    from legged_srl.envs import task_registry
    from legged_srl.rl.runner import SrlRunner, rsl_rl_cfg

    cfg, tcfg = task_registry.get_cfgs("go2_jump")
    cfg.env.num_envs = 4
    tcfg.runner.num_steps_per_env = 8
    if schedule:
        tcfg.algorithm.schedule, tcfg.algorithm.learning_rate = schedule, lr
    env = task_registry.make_env("go2_jump", cfg, sim_backend="mujoco", sim_device="cpu")
    return SrlRunner(env, rsl_rl_cfg(tcfg), log_dir=None, device="cpu")


def test_critic_warmup_freezes_the_actor_then_lets_it_learn():
    """start_critic_warmup(1) (train.py --init_from's critic warm-up, a PPO subclass): the first PPO
    update moves the critic only, at the warm-up's fixed learning rate; the next one the actor too,
    under the run's own schedule (adaptive: from its floor)."""
    import torch

    from legged_srl.rl.runner import ADAPTIVE_MIN_LR, CRITIC_WARMUP_LR, SrlPPO

    runner = small_runner()
    alg = runner.alg
    assert type(alg) is SrlPPO and alg.schedule == "adaptive"
    alg.start_critic_warmup(1)
    assert (alg.schedule, alg.learning_rate, alg.optimizer.param_groups[0]["lr"]) == ("fixed", CRITIC_WARMUP_LR, CRITIC_WARMUP_LR)
    snap = lambda m: [q.detach().clone() for q in m.parameters()]  # noqa: E731
    moved = lambda a, b: any(not torch.equal(x, y) for x, y in zip(a, b))  # noqa: E731
    actor0, critic0 = snap(alg.actor), snap(alg.critic)
    runner.learn(1)
    actor1, critic1 = snap(alg.actor), snap(alg.critic)
    assert not moved(actor0, actor1) and moved(critic0, critic1)
    assert (alg.schedule, alg.learning_rate) == ("adaptive", ADAPTIVE_MIN_LR)
    runner.learn(1)
    assert moved(actor1, snap(alg.actor))


def test_the_runner_tells_the_env_its_iteration():
    """The env's reward stage follows the runner's iteration (env.set_iteration), resumes included."""
    runner = small_runner()
    env = runner.env
    env.cfg.rewards.late_stage_iteration = 2
    runner.learn(2)   # iterations 0, 1
    assert env._late is True   # told "2" after iteration 1
    fresh = small_runner()
    fresh.env.cfg.rewards.late_stage_iteration = 2
    fresh.current_learning_iteration = 5   # as after loading a checkpoint
    fresh.env.set_iteration(0)
    assert fresh.env._late is False
    fresh.learn(1)
    assert fresh.env._late is True


def test_resume_finishes_an_interrupted_critic_warmup_and_takes_the_given_fixed_rate(tmp_path):
    """A checkpoint written during the warm-up carries the updates left; --resume finishes them
    (actor still frozen) and then runs the run's fixed rate, not the optimizer's stored 1e-3."""
    import torch

    from legged_srl.rl.runner import CRITIC_WARMUP_LR

    first = small_runner(1e-6, "fixed")
    first.alg.start_critic_warmup(3)
    first.learn(1)
    path = str(tmp_path / "model_0.pt")
    first.save(path)
    resumed = small_runner(2e-6, "fixed")
    resumed.load_checkpoint(path)
    alg = resumed.alg
    assert (alg.schedule, alg.optimizer.param_groups[0]["lr"]) == ("fixed", CRITIC_WARMUP_LR)
    actor0 = [q.detach().clone() for q in alg.actor.parameters()]
    resumed.learn(2)
    assert all(torch.equal(x, y) for x, y in zip(actor0, alg.actor.parameters()))
    assert alg.optimizer.param_groups[0]["lr"] == 2e-6
    resumed.learn(1)
    assert any(not torch.equal(x, y) for x, y in zip(actor0, alg.actor.parameters()))
    # and a plain resume with a fixed schedule takes the rate it is given
    path = str(tmp_path / "model_1.pt")
    resumed.save(path)
    again = small_runner(5e-6, "fixed")
    again.load_checkpoint(path)
    assert again.alg.optimizer.param_groups[0]["lr"] == 5e-6


def test_episode_logger_fills_the_buffers_rsl_rl_would():
    """EpisodeLogger keeps episode returns/lengths on the device and gathers them once per
    iteration; the 100-episode buffers must hold what rsl_rl's per-step Logger puts there."""
    import torch
    from rsl_rl.utils.logger import Logger
    from legged_srl.rl.runner import EpisodeLogger

    cfg = {"algorithm": {}, "num_steps_per_env": 24}
    kw = dict(log_dir=None, cfg=cfg, env_cfg={}, num_envs=50, is_distributed=False, gpu_world_size=1, gpu_global_rank=0,
              device="cpu")
    ref, ours = Logger(**kw), EpisodeLogger(None, **kw)
    ref.writer = ours.writer = object()   # both count episodes only while a writer exists
    gen = torch.Generator().manual_seed(0)
    for _ in range(5):
        for _ in range(24):
            rew, done = torch.rand(50, generator=gen), (torch.rand(50, generator=gen) < 0.05).long()
            ref.process_env_step(rew, done, {})
            ours.process_env_step(rew, done, {})
        assert len(ours.lenbuffer) <= len(ref.lenbuffer)
        ours.gather_finished()
        assert list(ours.lenbuffer) == list(ref.lenbuffer) and len(ref.lenbuffer) > 0
        assert torch.allclose(torch.tensor(list(ours.rewbuffer)), torch.tensor(list(ref.rewbuffer)))
    assert len(ref.lenbuffer) == 100


def test_play_exports_and_writes_figures_and_video(tmp_path):
    """play.py on a fresh checkpoint: the bundle, the figures of world 0, and with --video an MP4 of
    moving frames where offscreen OpenGL (OSMesa/EGL) and imageio exist, else a one-line error."""
    exp = "test_play"
    r = run("--task", "go2_jump", "--num_envs", "8", "--max_iterations", "1", "--device", "cpu", "--experiment_name", exp)
    assert r.returncode == 0, r.stderr[-2000:]
    run_dir = runs(exp)[-1]
    play = [sys.executable, os.path.join(ROOT, "scripts", "play.py"), "--task", "go2_jump", "--experiment_name", exp,
            "--num_envs", "2", "--steps", "60", "--device", "cpu", "--bundle", str(tmp_path / "bundle")]
    r = subprocess.run(play, capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    assert os.path.isfile(tmp_path / "bundle" / "policy.onnx") and os.path.isfile(tmp_path / "bundle" / "deploy.yaml")
    for name in ("velocity", "body_position_error", "foot_error", "body_height"):
        assert os.path.getsize(os.path.join(run_dir, "play", f"{name}.png")) > 1000
    table = r.stdout[r.stdout.index("reward per step by SLIP state"):].splitlines()
    assert table[1].startswith("| SLIP state | share of steps | live | orientation | velocity | sync | foot_pos |")
    assert any(line.startswith("| all | 1.00 | +1.00 |") for line in table)   # the live reward, weight 1
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "osmesa")}
    r = subprocess.run(play + ["--video"], capture_output=True, text=True, timeout=300, cwd=ROOT, env=env)
    probe = ("import imageio_ffmpeg, mujoco; from legged_srl.eval.video import VideoRecorder; "
             "VideoRecorder(mujoco.MjModel.from_xml_string('<mujoco><worldbody><body name=\"b\"/></worldbody></mujoco>'), 'b', 30)")
    can_render = subprocess.run([sys.executable, "-c", probe], capture_output=True, cwd=ROOT, env=env).returncode == 0
    if can_render:
        assert r.returncode == 0, r.stderr[-2000:]
        import imageio.v2 as imageio

        reader = imageio.get_reader(os.path.join(run_dir, "play", "play.mp4"))
        n = reader.count_frames()
        first, last = reader.get_data(0).astype(float), reader.get_data(n - 1).astype(float)
        assert n == 20 and first.shape == (360, 640, 3)
        assert abs(first - last).mean() > 0.5   # the robot moved
    else:
        err = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(err) == 1 and "--video:" in err[0], r.stderr[-2000:]


def test_play_runs_the_env_the_run_trained_in(tmp_path):
    """A run is its config.yaml: a run trained with --cfg sim.dt=0.0025, --feedforward none,
    --disable_reward velocity, no DR and a softer push is rolled out and exported in that env (the
    bundle carries the step the policy learned, feedforward "none" and the run's SLIP), play.py's
    --cfg goes on top; --resume continues it whole, but for what its command line sets."""
    import yaml

    exp = "test_play_dt"
    r = run("--task", "go2_jump", "--num_envs", "4", "--max_iterations", "1", "--device", "cpu", "--experiment_name", exp,
            "--cfg", "sim.dt=0.0025", "--feedforward", "none", "--disable_reward", "velocity", "--no_domain_rand",
            "--cfg", "slip.stiffness=[2500,2800,2700,0,2500,2500]", "--cfg", "control.resync_touchdown=false")
    assert r.returncode == 0, r.stderr[-2000:]
    play = [sys.executable, os.path.join(ROOT, "scripts", "play.py"), "--task", "go2_jump", "--experiment_name", exp,
            "--num_envs", "2", "--steps", "5", "--device", "cpu", "--bundle", str(tmp_path / "bundle")]
    r = subprocess.run(play, capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    facts = yaml.safe_load((tmp_path / "bundle" / "deploy.yaml").read_text())
    assert facts["sim_dt"] == 0.0025 and facts["control_dt"] == 0.01 and facts["feedforward"] == "none"
    assert facts["slip"]["stiffness"][2] == 2700 and facts["resync_touchdown"] is False
    assert "| live | orientation | sync | foot_pos |" in r.stdout   # velocity off, as trained
    # play.py --cfg: a value the run did not train with, over the run's own (the bundle carries it)
    r = subprocess.run(play + ["--cfg", "slip.flight_tuck=0.05", "--cfg", "sim.dt=0.002"], capture_output=True, text=True,
                       timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    facts = yaml.safe_load((tmp_path / "bundle" / "deploy.yaml").read_text())
    assert facts["slip"]["flight_tuck"] == 0.05 and facts["sim_dt"] == 0.002
    r = subprocess.run(play + ["--cfg", "slip.tuck=0.05"], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 2 and "has no key 'tuck'" in r.stderr and "Traceback" not in r.stderr
    # --resume continues that env too, but for what the command line sets (here the physics step)
    r = run("--task", "go2_jump", "--max_iterations", "1", "--device", "cpu", "--experiment_name", exp,
            "--resume", "--cfg", "sim.dt=0.005", "--cfg", "rewards.weights.sync=[0.5,0.5]")
    assert r.returncode == 0, r.stderr[-2000:]
    resumed = yaml.safe_load(open(os.path.join(runs(exp)[-1], "config.yaml")))
    env = resumed["env"]
    assert env["env"]["num_envs"] == 4 and env["control"]["feedforward"] == "none" and env["sim"]["dt"] == 0.005
    assert env["domain_rand"]["enabled"] is False and env["slip"]["stiffness"][2] == 2700
    assert env["rewards"]["weights"]["velocity"] == [0.0, 0.0] and env["rewards"]["weights"]["sync"] == [0.5, 0.5]
    assert resumed["train"]["runner"]["max_iterations"] == 1 and resumed["resumed_from"].endswith("model_0.pt")


def test_a_run_config_restores_every_key_and_an_older_one_is_refused(tmp_path):
    """load_run sets the task config to the run's whole (every key of every section); a config with a
    key this version lacks (a run of an older version) or another task's is refused in one line."""
    import yaml

    from legged_srl.config import class_to_dict
    from legged_srl.envs import task_registry
    from legged_srl.rl.checkpoints import load_run, write_run_config

    env_cfg, train_cfg = task_registry.get_cfgs("go2_box_jump")
    env_cfg.slip.flight_tuck, env_cfg.terrain.box_levels, env_cfg.rewards.k_y = 0.07, 5, 3.0
    train_cfg.algorithm.gamma, train_cfg.policy.actor_hidden_dims = 0.9, [64, 64]
    write_run_config(str(tmp_path), "go2_box_jump", env_cfg, train_cfg, model_facts={"kp": [1.0]})
    fresh_env, fresh_train = task_registry.get_cfgs("go2_box_jump")
    load_run(str(tmp_path), "go2_box_jump", fresh_env, fresh_train)
    assert yaml.safe_load(yaml.safe_dump(class_to_dict(fresh_env))) == yaml.safe_load(yaml.safe_dump(class_to_dict(env_cfg)))
    assert fresh_train.algorithm.gamma == 0.9 and fresh_train.policy.actor_hidden_dims == [64, 64]
    with pytest.raises(ValueError, match="the run is of task 'go2_box_jump', not 'go2_jump'"):
        load_run(str(tmp_path), "go2_jump", *task_registry.get_cfgs("go2_jump"))
    saved = yaml.safe_load((tmp_path / "config.yaml").read_text())
    # an X02 run from before slip.centroidal trained with the trunk level: it plays back so
    x02 = tmp_path / "x02"
    write_run_config(str(x02), "x02_jump", *task_registry.get_cfgs("x02_jump"), model_facts={"kp": [1.0]})
    old = yaml.safe_load((x02 / "config.yaml").read_text())
    del old["env"]["slip"]["centroidal"]
    (x02 / "config.yaml").write_text(yaml.safe_dump(old))
    x02_env, x02_train = task_registry.get_cfgs("x02_jump")
    assert x02_env.slip.centroidal
    load_run(str(x02), "x02_jump", x02_env, x02_train)
    assert x02_env.slip.centroidal is False
    saved["env"]["assist"] = {"attitude_w": 0.0}
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(saved))
    with pytest.raises(ValueError, match="has assist, which this version's config does not: a run of an older legged_srl"):
        load_run(str(tmp_path), "go2_box_jump", *task_registry.get_cfgs("go2_box_jump"))


@pytest.mark.parametrize("script,args,msg", [
    ("train.py", ["--cfg", "policy.activation=foo"], "Invalid activation function 'foo'"),
    ("train.py", ["--cfg", "algorithm.num_mini_batches=0"], "algorithm.num_mini_batches must be a whole number >= 1"),
    ("train.py", ["--cfg", "env.episode_length_s=0"], "must be at least one control step"),
    ("train.py", ["--cfg", "asset.foot_sites=[a,b,c,d]"], "asset.foot_sites ['a', 'b', 'c', 'd'] are not sites"),
    ("benchmark.py", ["--sim", "mujoco", "--json", "/proc/no/x.json"], "--json /proc/no/x.json: cannot write a file there"),
    ("benchmark.py", ["--sim", "mujoco", "--cfg", "policy.activation=foo", "--seconds", "0.01"], "Invalid activation"),
    ("sim2sim.py", ["--seed", "-1"], "--seed: '-1' must be a finite number >= 0"),
    ("sim2sim.py", ["--json", "/proc/no/x.json"], "cannot write a file there"),
])
def test_bad_values_found_by_a_sweep_are_one_line_errors(script, args, msg):
    """Values that reached rsl_rl, MuJoCo or the file system before being checked."""
    base = {"train.py": ["--device", "cpu", "--num_envs", "2", "--max_iterations", "1"],
            "benchmark.py": ["--device", "cpu", "--num_envs", "2", "--ppo_iterations", "1"],
            "sim2sim.py": ["--episodes", "1", "--seconds", "0.05"]}[script]
    base = ["--task", "go2_jump", *base]
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", script), *base, *args], capture_output=True,
                       text=True, timeout=300, cwd=ROOT)
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(err) == 1 and msg in err[0], r.stderr
