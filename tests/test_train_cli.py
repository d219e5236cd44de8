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
    (["--task", "go2_jump", "--num_envs", "0"], "must be > 0"),
    (["--task", "go2_jump", "--device", "tpu"], "--device 'tpu'"),
    (["--task", "go2_jump", "--disable_reward", "speed"], "reward terms are live"),
    (["--task", "go2_jump", "--resume", "--experiment_name", "test_none_here"], "no runs to resume"),
    (["--task", "go2_jump", "--cfg", "rewards.nope=1"], "rewards has no key 'nope'"),
    (["--task", "go2_jump", "--cfg", "algorithm.learning_rate=fast"], "algorithm.learning_rate takes a number, not 'fast'"),
    (["--task", "go2_jump", "--num_envs", "4", "--device", "cpu", "--cfg", "rewards.weights.speed=[1,1]"],
     "rewards.weights names 'speed', but there is no such reward term; terms: ['body_pos', 'foot_pos', 'live'"),
    (["--task", "go2_jump", "--num_envs", "4", "--device", "cpu", "--cfg", "rewards.weights.body_pos=1"],
     "rewards.weights.body_pos is 1; expected [early, late] (two numbers)"),
    (["--task", "go2_jump", "--cfg", "rewards.weights.body_pos.x=1"], "'weights' is a mapping"),
    (["--task", "go2_jump", "--num_envs", "4", "--device", "cpu", "--cfg", "asset.scene=go2/nope.xml"],
     "asset.scene: no MJCF at"),
    (["--task", "go2_jump", "--num_envs", "4", "--device", "cpu", "--init_from", "deploy/policies/x02_jump"],
     "its robot (x02_lite) is not this run's (go2)"),
    (["--task", "go2_jump", "--num_envs", "4", "--device", "cpu", "--init_from", "no/such/bundle"],
     "no policy.onnx there"),
    (["--task", "go2_jump", "--resume", "--init_from", "deploy/policies/go2_jump"], "--resume and --init_from"),
    (["--task", "go2_jump", "--load_run", "some_run"], "--load_run/--checkpoint pick the checkpoint to continue: add --resume"),
    (["--task", "go2_jump", "--checkpoint", "50"], "--load_run/--checkpoint pick the checkpoint to continue: add --resume"),
])
def test_bad_input_one_line_exit_2(args, msg):
    r = run(*args, timeout=120)
    assert r.returncode == 2
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and msg in err[0], r.stderr


def test_cfg_reads_exponent_numbers():
    """YAML takes 1e-4 (no dot) for a string: --cfg makes it the number the key holds."""
    from legged_srl.utils.cli import override
    from legged_srl.utils.task_registry import task_registry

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


def test_paper_preset_uses_the_papers_tables():
    import yaml

    exp = "test_paper_preset"
    r = run("--task", "go2_jump", "--preset", "paper", "--max_iterations", "1", "--device", "cpu", "--experiment_name", exp)
    assert r.returncode == 0, r.stderr[-2000:]
    with open(os.path.join(runs(exp)[-1], "config.yaml")) as f:
        cfg = yaml.safe_load(f)
    assert cfg["env"]["env"]["num_envs"] == 32
    t = cfg["train"]
    assert t["num_steps_per_env"] * 32 == 20480 and t["algorithm"]["num_mini_batches"] == 10   # minibatch 2048
    assert t["actor"]["hidden_dims"] == [512, 512, 512] and t["actor"]["activation"] == "relu"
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


def test_critic_warmup_freezes_the_actor_then_lets_it_learn():
    """freeze_actor_for(1) (train.py --init_from's critic warm-up): the first PPO update moves the
    critic only, at the warm-up's fixed learning rate; the next one the actor too, under the run's
    own schedule (adaptive: from its floor)."""
    import torch
    from legged_srl.utils.ppo import ADAPTIVE_MIN_LR, CRITIC_WARMUP_LR, SrlRunner, rsl_rl_cfg
    from legged_srl.utils.task_registry import task_registry

    cfg, tcfg = task_registry.get_cfgs("go2_jump")
    cfg.env.num_envs = 4
    env = task_registry.get_env_class("go2_jump")(cfg, sim_backend="mujoco", sim_device="cpu")
    rcfg = rsl_rl_cfg(tcfg)
    rcfg["num_steps_per_env"] = env.num_steps_per_env = 8
    runner = SrlRunner(env, rcfg, log_dir=None, device="cpu")
    alg = runner.alg
    assert alg.schedule == "adaptive"
    runner.freeze_actor_for(1)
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


def test_resume_finishes_an_interrupted_critic_warmup_and_takes_the_given_fixed_rate(tmp_path):
    """A checkpoint written during the warm-up carries the updates left; --resume finishes them
    (actor still frozen) and then runs the run's fixed rate, not the optimizer's stored 1e-3."""
    import torch
    from legged_srl.utils.ppo import CRITIC_WARMUP_LR, SrlRunner, rsl_rl_cfg
    from legged_srl.utils.task_registry import task_registry

    def runner(lr):
        cfg, tcfg = task_registry.get_cfgs("go2_jump")
        cfg.env.num_envs = 4
        tcfg.algorithm.schedule, tcfg.algorithm.learning_rate = "fixed", lr
        env = task_registry.get_env_class("go2_jump")(cfg, sim_backend="mujoco", sim_device="cpu")
        rcfg = rsl_rl_cfg(tcfg)
        rcfg["num_steps_per_env"] = env.num_steps_per_env = 8
        return SrlRunner(env, rcfg, log_dir=None, device="cpu")

    first = runner(1e-6)
    first.freeze_actor_for(3)
    first.learn(1)
    path = str(tmp_path / "model_0.pt")
    first.save(path)
    resumed = runner(2e-6)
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
    again = runner(5e-6)
    again.load_checkpoint(path)
    assert again.alg.optimizer.param_groups[0]["lr"] == 5e-6


def test_episode_logger_fills_the_buffers_rsl_rl_would():
    """EpisodeLogger keeps episode returns/lengths on the device and gathers them once per
    iteration; the 100-episode buffers must hold what rsl_rl's per-step Logger puts there."""
    import torch
    from rsl_rl.utils.logger import Logger
    from legged_srl.utils.ppo import EpisodeLogger

    cfg = {"algorithm": {}, "num_steps_per_env": 24}
    ref, ours = (cls(log_dir=None, cfg=cfg, env_cfg={}, num_envs=50, is_distributed=False, gpu_world_size=1,
                     gpu_global_rank=0, device="cpu") for cls in (Logger, EpisodeLogger))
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
    probe = ("import imageio_ffmpeg, mujoco; from legged_srl.utils.video import VideoRecorder; "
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
        assert r.returncode == 2 and "--video:" in r.stderr and "Traceback" not in r.stderr, r.stderr[-2000:]


def test_play_runs_the_env_the_run_trained_in(tmp_path):
    """A run trained with --cfg sim.dt=0.0025, --feedforward none and --disable_reward velocity (and no DR) is
    rolled out and exported in that env: the bundle's sim_dt is the step the policy learned and its
    feedforward "none" (an RL-only policy run with the task's SLIP feedforward added falls), not the
    task defaults; --resume keeps them (and DR off) as well, but those the command line sets."""
    import yaml

    exp = "test_play_dt"
    r = run("--task", "go2_jump", "--num_envs", "4", "--max_iterations", "1", "--device", "cpu", "--experiment_name", exp,
            "--cfg", "sim.dt=0.0025", "--feedforward", "none", "--disable_reward", "velocity", "--no_domain_rand",
            "--cfg", "control.attitude_servo={calf: [0.5, 0.0]}", "--cfg", "rewards.weights.body_pos=[0.5,0.5]")
    assert r.returncode == 0, r.stderr[-2000:]
    play = [sys.executable, os.path.join(ROOT, "scripts", "play.py"), "--task", "go2_jump", "--experiment_name", exp,
            "--num_envs", "2", "--steps", "5", "--device", "cpu", "--bundle", str(tmp_path / "bundle")]
    r = subprocess.run(play, capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "sim.dt = 0.0025 (task default 0.005)" in r.stdout
    assert "control.feedforward = none (task default slip)" in r.stdout
    assert "rewards.disabled = ['velocity'] (task default [])" in r.stdout
    facts = yaml.safe_load((tmp_path / "bundle" / "deploy.yaml").read_text())
    assert facts["sim_dt"] == 0.0025 and facts["control_dt"] == 0.01 and facts["feedforward"] == "none"
    assert "control.attitude_servo = {'calf': [0.5, 0.0]} (task default {})" in r.stdout
    assert [g for g, nm in zip(facts["attitude_servo"]["gains"], facts["joint_names"]) if "calf" in nm] == [[0.5, 0.0]] * 4
    # play.py --cfg: a value the run did not train with, over the run's own (the bundle carries it)
    r = subprocess.run(play + ["--cfg", "slip.flight_tuck=0.05", "--cfg", "sim.dt=0.002"], capture_output=True, text=True,
                       timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    facts = yaml.safe_load((tmp_path / "bundle" / "deploy.yaml").read_text())
    assert facts["slip"]["flight_tuck"] == 0.05 and facts["sim_dt"] == 0.002
    r = subprocess.run(play + ["--cfg", "slip.tuck=0.05"], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 2 and "has no key 'tuck'" in r.stderr and "Traceback" not in r.stderr
    # --resume continues that env too, but for what the command line sets (here the physics step)
    r = run("--task", "go2_jump", "--num_envs", "4", "--max_iterations", "1", "--device", "cpu", "--experiment_name", exp,
            "--resume", "--cfg", "sim.dt=0.005", "--cfg", "rewards.weights.termination=[1,1]")
    assert r.returncode == 0, r.stderr[-2000:]
    assert "control.feedforward = none (task default slip); resuming with it" in r.stdout
    assert "rewards.disabled = ['velocity'] (task default []); resuming with it" in r.stdout
    resumed = yaml.safe_load(open(os.path.join(runs(exp)[-1], "config.yaml")))["env"]
    assert resumed["control"]["feedforward"] == "none" and resumed["rewards"]["disabled"] == ["velocity"]
    assert resumed["sim"]["dt"] == 0.005 and resumed["domain_rand"]["enabled"] is False
    assert "domain_rand.enabled = False (task default True); resuming with it" in r.stdout
    # its reward weights too, with the one weight the command line adds
    assert resumed["rewards"]["weights"]["body_pos"] == [0.5, 0.5] and resumed["rewards"]["weights"]["termination"] == [1, 1]


def test_a_run_older_than_a_slip_parameter_rolls_out_and_resumes_without_it(capsys):
    """slip.flight_tuck is a trained setting: a run's own value is kept, a run whose config predates the
    parameter ran without it (0), a value given on the command line wins, no config changes nothing."""
    from legged_srl.utils.config import trained_settings
    from legged_srl.utils.task_registry import task_registry

    def tuck(run_cfg, keep=()):
        env_cfg, _ = task_registry.get_cfgs("go2_box_jump", None)
        trained_settings(env_cfg, run_cfg, "rolling out", keep=keep)
        return env_cfg.slip.flight_tuck

    default = tuck({})
    assert default == 0.12
    assert tuck({"env": {"slip": {"mass": 15.0}}}) == 0.0
    assert "slip.flight_tuck = 0.0 (task default 0.12)" in capsys.readouterr().out
    assert tuck({"env": {"slip": {"flight_tuck": 0.15}}}) == 0.15
    assert tuck({"env": {"slip": {"mass": 15.0}}}, keep=("slip.flight_tuck",)) == default
    env_cfg, _ = task_registry.get_cfgs("go2_box_jump", None)
    assert env_cfg.slip.flight_tuck == default   # the task's config untouched by the calls above


def test_every_control_and_slip_value_is_kept_by_rollouts_exports_and_resumes(capsys):
    """The feedforward and control a policy trained against are made of the control and slip
    sections: each key of both is a trained setting (a key added to either is one too), and a
    run's own value, e.g. the touch-down re-sync switched off, replaces the task's."""
    from legged_srl.envs.base.legged_robot_config import LeggedRobotCfg
    from legged_srl.utils.config import trained_keys, trained_settings
    from legged_srl.utils.task_registry import task_registry

    env_cfg, _ = task_registry.get_cfgs("x02_jump", None)
    for section in ("control", "slip"):
        keys = {k for k in vars(getattr(LeggedRobotCfg, section)) if not k.startswith("_")}
        assert keys == {k for s, k in trained_keys(env_cfg) if s == section}, section
    assert env_cfg.control.resync_touchdown is True
    trained_settings(env_cfg, {"env": {"control": {"resync_touchdown": False}, "slip": {"stiffness": [1, 2, 3, 0, 4, 5]},
                                       "commands": {"jump_distance": [0.1, 0.3]}}}, "rolling out")
    assert env_cfg.control.resync_touchdown is False and env_cfg.slip.stiffness == [1, 2, 3, 0, 4, 5]
    assert list(env_cfg.commands.jump_distance) == [0.1, 0.3]
    assert "control.resync_touchdown = False (task default True); rolling out with it" in capsys.readouterr().out


def test_a_run_older_than_the_force_feedforward_rolls_out_without_it(capsys):
    """control.force_feedforward: a run whose config predates the option ran without it (0), whatever
    the task's default now; a run's own gain is kept."""
    from legged_srl.utils.config import trained_settings
    from legged_srl.utils.task_registry import task_registry

    env_cfg, _ = task_registry.get_cfgs("go2_jump", None)
    env_cfg.control.force_feedforward = 1.0   # a task that turns it on
    trained_settings(env_cfg, {"env": {"control": {"resync_touchdown": True}}}, "rolling out")
    assert env_cfg.control.force_feedforward == 0.0 and env_cfg.control.force_feedforward_states == [1]
    assert "control.force_feedforward = 0.0 (task default 1.0)" in capsys.readouterr().out
    trained_settings(env_cfg, {"env": {"control": {"force_feedforward": 0.5}}}, "rolling out")
    assert env_cfg.control.force_feedforward == 0.5
