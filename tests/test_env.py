"""The jumping env: observation layout, reward signs, terminations, time-outs, NaN handling."""
import math
import sys

import numpy as np
import pytest
import torch
from torch.overrides import TorchFunctionMode

from legged_srl import observation
from legged_srl.envs import task_registry
from legged_srl.envs.base.graph_capture import tensor_slots
from legged_srl.math import arrays
from legged_srl.sim.base import all_worlds

TASKS = ["x02_jump", "go2_jump"]
ALL_DR_ROWS = {"joint_damping": [0.0, 1.0], "joint_frictionloss": [0.0, 0.3], "joint_armature": [0.005, 0.02],
               "action_latency_steps": [0, 2]}   # the rows off in the task configs


def make_env(task, n=4, dr=False, backend="mujoco", device="cpu", graph_step=True, terrain=None, dr_rows=None,
             **over):
    """A small env; terrain: {key: value} onto cfg.terrain, dr_rows onto cfg.domain_rand, over: onto
    cfg.control."""
    cfg, _ = task_registry.get_cfgs(task)
    cfg.env.num_envs = n
    cfg.domain_rand.enabled = dr
    cfg.init_state.joint_noise = 0.0
    cfg.sim.graph_step = graph_step
    for k, v in (terrain or {}).items():
        setattr(cfg.terrain, k, v)
    for k, v in (dr_rows or {}).items():
        setattr(cfg.domain_rand, k, v)
    for k, v in over.items():
        setattr(cfg.control, k, v)
    return task_registry.make_env(task, cfg, sim_backend=backend, sim_device=device)


def clean_obs(env):
    """The env's observation without noise, from its current state."""
    values = observation.term_values(env.base_quat, env.lin_vel_base, env.ang_vel_base, env.q, env.dq, env.a_ff)
    return observation.build(values, env.num_actions)


@pytest.mark.parametrize("task,size", [("x02_jump", 28), ("go2_jump", 32)])
def test_observation_size_and_order(task, size):
    env = make_env(task)
    obs = env.get_observations()
    assert obs["policy"].shape == (4, size)
    decl = observation.declaration(env.num_actions)
    assert [t["name"] for t in decl] == ["base_lin_vel", "base_ang_vel", "pitch", "roll", "delta_action", "joint_vel"]
    # tilt the base by 0.2 rad pitch: the pitch slot reads it, in its declared place
    q = env.default_qpos.repeat(4, 1)
    q[:, 3:7] = torch.tensor([math.cos(0.1), 0, math.sin(0.1), 0])
    env.sim.reset(all_worlds(4), q, torch.zeros(4, env.model.nv))
    env._update_state()
    clean = clean_obs(env)
    start = {t["name"]: t["start"] for t in decl}
    torch.testing.assert_close(clean[:, start["pitch"]], torch.full((4,), 0.2), atol=1e-5, rtol=0)
    n = env.num_actions
    torch.testing.assert_close(clean[:, start["delta_action"]:start["delta_action"] + n], env.a_ff - env.q)
    noise = observation.noise_vector(n)
    assert noise.shape == (size,) and noise[start["joint_vel"]] == pytest.approx(1.5 * 0.05)


def test_observation_noise_level_scales_the_policy_noise():
    """env.obs_noise_level: 0 hands the policy the clean observation (the critic's first part),
    1 the declaration's uniform noise, within its half-widths."""
    out = {}
    for level in (0.0, 1.0):
        cfg, _ = task_registry.get_cfgs("go2_jump")
        cfg.env.num_envs, cfg.env.obs_noise_level, cfg.domain_rand.enabled = 4, level, False
        env = task_registry.make_env("go2_jump", cfg, sim_backend="mujoco", sim_device="cpu")
        obs, _, _, _ = env.step(torch.zeros(4, env.num_actions))
        out[level] = (obs["policy"] - obs["privileged"][:, :env.n_obs]).abs()
    half = torch.as_tensor(observation.noise_vector(env.num_actions), dtype=torch.float32)
    assert out[0.0].max() == 0
    assert (out[1.0] <= half + 1e-6).all() and out[1.0].max() > 0.5 * half.max()


@pytest.mark.parametrize("task", TASKS)
def test_reward_term_signs(task):
    env = make_env(task)
    env.step(torch.zeros(4, env.num_actions))
    assert torch.all(env._reward_live() == 1)
    for name in ("orientation", "velocity", "sync", "foot_pos"):
        assert torch.all(getattr(env, f"_reward_{name}")() <= 0), name
    # hand-made state: tilt and yaw the base, make the legs asymmetric, push the CoM sideways
    q = env.sim.qpos.clone()
    q[:, 3:7] = torch.tensor([math.cos(0.15), 0.05, 0.1, 0.08])
    q[:, 3:7] /= q[:, 3:7].norm(dim=-1, keepdim=True)
    r0 = {k: getattr(env, f"_reward_{k}")().clone() for k in ("orientation", "sync", "foot_pos", "velocity")}
    knee = env.cfg.asset.joint_names.index(env.cfg.ik.joints[0][1])   # a sagittal joint: moves the foot
    assert knee in env._sync_a.tolist()
    q[:, env.qadr[knee]] += 0.3
    v = env.sim.qvel.clone()
    v[:, 1] = 1.0
    env.sim.reset(all_worlds(4), q, v)
    env._update_state()
    for k in ("orientation", "sync", "foot_pos", "velocity"):
        r = getattr(env, f"_reward_{k}")()
        assert torch.all(r < r0[k] - 1e-3), f"{k}: {r} not below {r0[k]}"


@pytest.mark.parametrize("task", TASKS)
def test_termination_at_30_degrees(task):
    env = make_env(task, n=2)
    q = env.default_qpos.repeat(2, 1)
    for i, deg in enumerate((29.0, 31.0)):
        h = math.radians(deg) / 2
        q[i, 3:7] = torch.tensor([math.cos(h), 0, math.sin(h), 0])
    env.sim.reset(all_worlds(2), q, torch.zeros(2, env.model.nv))
    env._update_state()
    env._check_termination()
    assert env.reset_buf.tolist() == [False, True]
    assert not env.time_out_buf.any()


def test_time_out_flag_at_1000_steps():
    env = make_env("go2_jump", n=2)
    assert env.max_episode_length == 1000
    env.episode_length_buf[:] = torch.tensor([998, 10])
    _, _, dones, extras = env.step(torch.zeros(2, env.num_actions))
    assert not dones[0] and not extras["time_outs"][0]
    _, _, dones, extras = env.step(torch.zeros(2, env.num_actions))
    assert dones[0] and extras["time_outs"][0] and not extras["time_outs"][1]
    assert env.episode_length_buf[0] == 0


def test_nan_world_is_reset_and_counted():
    env = make_env("go2_jump", n=3)
    v = env.sim.qvel.clone()
    v[1, 0] = float("nan")
    env.sim.set_qvel(torch.tensor([False, True, False]), v)
    obs, rew, dones, extras = env.step(torch.zeros(3, env.num_actions))
    assert dones[1] and torch.isfinite(obs["policy"]).all() and torch.isfinite(rew).all()
    assert env.nan_resets == 1
    assert torch.isfinite(env.sim.qvel).all()


def test_feedforward_none_sends_default_pose():
    env = make_env("go2_jump", n=2, feedforward="none")
    env.step(torch.zeros(2, env.num_actions))
    torch.testing.assert_close(env.a_ff, env.default_joint_pos.expand(2, -1))


def test_a_reset_world_observes_the_stand_pose_as_its_feedforward():
    """After a reset the observation's a_ff is the stand pose (the runtime's after its reset), not the
    last step's of the ended episode; the other worlds keep theirs."""
    env = make_env("go2_jump", n=2)
    for _ in range(20):
        env.step(torch.zeros(2, env.num_actions))
    kept = env.a_ff[1].clone()
    assert not torch.allclose(env.a_ff[0], env.default_joint_pos)
    env.reset_idx(torch.tensor([0]))
    torch.testing.assert_close(env.a_ff[0], env.default_joint_pos)
    torch.testing.assert_close(env.a_ff[1], kept)


def test_a_reward_term_weighted_zero_is_off():
    """One way to switch a term off: weights (0, 0) (train.py --disable_reward sets them)."""
    cfg, _ = task_registry.get_cfgs("go2_jump")
    cfg.env.num_envs = 2
    cfg.rewards.weights = {**cfg.rewards.weights, "velocity": (0.0, 0.0)}
    env = task_registry.make_env("go2_jump", cfg, sim_backend="mujoco", sim_device="cpu")
    assert "velocity" not in env.episode_sums and "velocity" not in env.reward_weights
    assert set(env.episode_sums) == {"live", "orientation", "sync", "foot_pos"}
    cfg.rewards.weights = {**cfg.rewards.weights, "nope": (1.0, 1.0)}
    with pytest.raises(ValueError, match="nope"):
        task_registry.make_env("go2_jump", cfg, sim_backend="mujoco", sim_device="cpu")


def test_set_iteration_switches_the_reward_stage_and_episode_log_reads_the_ended_episodes():
    """The runner tells the env its PPO iteration: the early weights before
    rewards.late_stage_iteration, the late ones from it on. episode_log() gives the statistics of
    the episodes that ended since its last call, once."""
    env = make_env("go2_jump", n=2)
    late = env.cfg.rewards.late_stage_iteration
    early_w = {k: w[0] for k, w in env.cfg.rewards.weights.items() if any(w)}
    late_w = {k: w[1] for k, w in env.cfg.rewards.weights.items() if any(w)}
    assert env.reward_weights == early_w
    env.set_iteration(late - 1)
    assert env.reward_weights == early_w
    env.set_iteration(late)
    assert env.reward_weights == late_w and env.episode_log()["/reward/late_stage"] == 1.0
    env.episode_length_buf[:] = torch.tensor([998, 0])
    for _ in range(2):
        env.step(torch.zeros(2, env.num_actions))   # world 0 times out
    log = env.episode_log()
    assert log["/episode/fall_rate"] == 0.0 and log["/reward/live"] == pytest.approx(1.0)
    assert "/reward/live" not in env.episode_log()   # read once


def test_box_task_reference_lands_on_the_box():
    """go2_box_jump in the env: the SLIP reference stands on the floor, then touches down on the
    box top (its landing height is the terrain one command ahead), and the robot model has the box
    in its scene."""
    from legged_srl.slip.fsm import FLIGHT, LANDING

    env = make_env("go2_box_jump", n=2, terrain={"box_curriculum": False}, resync_touchdown=False)
    cfg = env.cfg
    # the reference on its own clock, the untrained robot (zero actions) kept on however it falls
    cfg.termination.max_pitch_deg = cfg.termination.max_roll_deg = 1e9
    assert env.model.geom("box").size[2] * 2 == pytest.approx(0.35)
    gen, before = env.ff.gen, []
    for _ in range(300):
        env.step(torch.zeros(2, env.num_actions))
        if int(gen.state[0]) == LANDING:
            break
        if int(gen.state[0]) != FLIGHT:   # in flight the reference foot swings with the mass
            before.append(float(gen.p_f[0, 1]))
    assert int(gen.state[0]) == LANDING
    assert before and max(abs(h) for h in before) < 1e-6
    assert float(gen.p_f[0, 1]) == pytest.approx(0.35, abs=1e-6)
    assert float(gen.p_f[0, 0]) > cfg.terrain.box_front_x


def test_box_reference_carries_all_four_feet_onto_the_box():
    """go2_box_jump's SLIP alone, landing at the box height: at touch-down the CoM is high enough
    for extended legs over a foot past the box's front face."""
    from legged_srl.slip.fsm import FLIGHT, LANDING, SlipFSM

    cfg, _ = task_registry.get_cfgs("go2_box_jump")
    t = cfg.terrain
    gen = SlipFSM(cfg.slip, 1, cfg.commands.jump_distance, backend="numpy")
    gen.reset(None, foot_x=0.0, ground_height=0.0)
    flew = False
    for _ in range(300):
        gen.landing_height[:] = t.box_height
        gen.step(cfg.control.control_dt)
        flew |= int(gen.state[0]) == FLIGHT
        if int(gen.state[0]) == LANDING:
            break
    assert flew and int(gen.state[0]) == LANDING
    # where the feet land: test_box_reference_clears_the_face_and_lands_on_the_box_at_every_level
    assert float(gen.p_f[0, 0]) > t.box_front_x
    assert float(gen.p_m[0, 1]) >= t.box_height + cfg.slip.stand_height - 0.02
    # and the jumps along its top for the rest of the episode stay on it (the terrain the env and
    # the reference assume is the box from its front face on)
    from legged_srl.sim.model import load_model
    from legged_srl.slip.terrain import landing_height

    m = load_model(cfg)
    box = m.geom("box")
    back = float(box.pos[0] + box.size[0])
    front_feet = max(h[0] for h in cfg.ik.hip_pos) + 0.05
    for _ in range(int(cfg.env.episode_length_s / cfg.control.control_dt)):
        gen.landing_height = landing_height(gen, t)
        gen.step(cfg.control.control_dt)
    assert float(box.pos[0] - box.size[0]) == pytest.approx(t.box_front_x)
    assert int(gen.jumps[0]) >= 5 and float(gen.p_m[0, 0]) + front_feet + float(gen.command[0]) < back


def test_box_reference_clears_the_face_and_lands_on_the_box_at_every_level():
    """The reference of every raised curriculum level passes its front feet over the box's face with
    3 cm to spare (the SLIP is a pronk: the front feet leave the ground 0.18 m ahead of the CoM) and
    lands its rear feet past the face by the foot radius + 3 cm: one jump carries the robot onto the
    box, the reference never asks for a foot in the face. The previous scene (face 0.25 m ahead, no
    flight tuck) fails this from 0.15 m up, and its rear feet landed before the face below that."""
    from legged_srl.slip.box import curriculum_crossings

    cfg, _ = task_registry.get_cfgs("go2_box_jump")
    c = curriculum_crossings(cfg)
    clear, land, feet_x = c.clearance, c.touchdown_x, c.feet_x
    face = cfg.terrain.box_front_x
    assert (feet_x > 0).sum() == 2 and (feet_x < 0).sum() == 2
    raised = slice(1, None)   # level 0 is flush with the floor
    assert np.all(clear[raised] > 0.03), clear
    assert np.all(land[raised] > face + 0.022 + 0.03), land - face
    cfg.terrain.box_front_x, cfg.slip.flight_tuck = 0.25, 0.0
    cfg.terrain.start_push_stiffness, cfg.terrain.start_distance = 2900.0, 0.3
    cfg.slip.stiffness, cfg.commands.jump_distance = [2500.0, 2800.0, 5500.0, 0.0, 2500.0, 2500.0], (0.8, 0.8)
    cfg.slip.push_extension = 0.10
    old = curriculum_crossings(cfg)
    old_clear, old_land = old.clearance, old.touchdown_x
    front = feet_x > 0
    assert np.all(old_clear[3:, front] < 0), old_clear   # into the face from 0.15 m up
    assert np.all(old_land[1:4, ~front] < 0.25), old_land   # the rear feet short of the face up to 0.15 m


@pytest.mark.parametrize("backend", ["mujoco", "warp"])
def test_box_curriculum_moves_the_box_and_what_stands_on_it(backend):
    """go2_box_jump trains on a box that starts flush with the floor: a world whose episode ends
    with every foot on the box goes one level up, any other one down (not below 0); the box the
    physics sees moves with it, and the reference lands at the new height."""
    env = make_env("go2_box_jump", n=3, backend=backend)
    assert env.box.levels == 8 and torch.equal(env.box.level, torch.zeros(3, dtype=torch.long))
    assert torch.allclose(env.box.height, torch.zeros(3))
    front = env.cfg.terrain.box_front_x
    env.box.level[:] = torch.tensor([3, 3, 0])
    env.time_out_buf = torch.tensor([True, True, False])
    env.contact = torch.ones(3, 4, dtype=torch.bool)
    env.feet_world = torch.zeros(3, 4, 3)
    env.feet_world[:, :, 0] = torch.tensor([front + 0.1, front - 0.5, front + 0.1])[:, None]
    env._reset(torch.ones(3, dtype=torch.bool))
    assert env.box.level.tolist() == [4, 2, 0]
    h = 0.35 * torch.tensor([4, 2, 0]) / 7
    assert torch.allclose(env.box.height, h)
    assert torch.allclose(env.ground_height(torch.full((3, 4), front + 0.2)), h[:, None].expand(3, 4))
    assert torch.allclose(env.ground_height(torch.full((3,), front - 0.1)), torch.zeros(3))
    # drop the robot onto the box top in every world: it comes to rest at each world's own height
    qpos = env.default_qpos.repeat(3, 1)
    qpos[:, 0] = front + 0.6
    qpos[:, 2] = h + 0.4
    env.sim.reset(all_worlds(3), qpos, torch.zeros(3, env.model.nv))
    for _ in range(100):
        env.sim.set_ctrl(env.default_joint_pos.expand(3, -1))
        env.sim.step()
    z = env.sim.qpos[:, 2] - h
    assert torch.allclose(z, z[2].expand(3), atol=0.02), z
    assert float(env.sim.qpos[0, 2] - env.sim.qpos[2, 2]) == pytest.approx(0.2, abs=0.02)


def test_box_scene_geometry_matches_the_task_terrain():
    """The box the physics collides with is the one the terrain code reasons about: its front face
    at terrain.box_front_x, its top at terrain.box_height, wide and deep enough for an episode."""
    env = make_env("go2_box_jump", n=1, terrain={"box_curriculum": False})
    box, t = env.model.geom("box"), env.cfg.terrain
    assert box.pos[0] - box.size[0] == pytest.approx(t.box_front_x)
    assert box.pos[2] + box.size[2] == pytest.approx(t.box_height)
    assert box.size[1] >= 0.5 and box.size[0] * 2 >= 5.0
    x = torch.tensor([t.box_front_x - 0.01, t.box_front_x + 0.01])
    assert env.ground_height(x).tolist() == pytest.approx([0.0, t.box_height])


def test_landing_on_the_box_counts_the_top_not_the_front_or_the_edge():
    """on_box (the curriculum's, the box reward's and sim2sim's landing): every foot down on the
    top counts; a foot on the floor in front of the face, one whose centre is within its radius of
    the edge, or one in the air does not. The box reward pays 1 exactly there."""
    from legged_srl.slip.terrain import on_box

    env = make_env("go2_box_jump", n=5, terrain={"box_curriculum": False})
    front, r = env.cfg.terrain.box_front_x, env.foot_radius
    assert "box" in env.reward_weights and "box" not in make_env("go2_jump", n=1).reward_weights
    x = torch.full((5, 4), front + 0.15)
    x[1, 3] = front - 0.05          # a rear foot still on the floor in front of the face
    x[2, 0] = front + 0.5 * r[0]    # a front foot resting on the edge
    down = torch.ones(5, 4, dtype=torch.bool)
    down[3, 2] = False              # a foot in the air
    x[4] += 1.0                     # further along the top
    assert on_box(down, x, env.cfg.terrain, r).tolist() == [True, False, False, False, True]
    env.contact, env.feet_world = down, torch.zeros(5, 4, 3)
    env.feet_world[..., 0] = x
    assert env._reward_box().tolist() == [1.0, 0.0, 0.0, 0.0, 1.0]


def test_box_curriculum_raises_the_reference_with_the_box():
    """go2_box_jump's levels also step the reference from a long flat jump (push 3000 N/m, 0.65 m) to
    the box SLIP; a world takes its level's SLIP at its reset, the others keep theirs."""
    env = make_env("go2_box_jump", n=2)
    k_rows, leans, dists = env.box._references
    cfg = env.cfg
    assert float(k_rows[0, 2]) == pytest.approx(cfg.terrain.start_push_stiffness)
    assert k_rows[-1].tolist() == pytest.approx(list(cfg.slip.stiffness))
    assert float(dists[0]) == pytest.approx(cfg.terrain.start_distance, abs=0.01)
    assert float(dists[-1]) == pytest.approx(cfg.commands.jump_distance[1], abs=0.01)
    assert (torch.diff(dists) > 0).all() and (torch.diff(k_rows[:, 2]) > 0).all()
    gen = env.ff.gen
    assert torch.equal(gen.k_env, k_rows[[0, 0]]) and torch.allclose(gen.command, dists[[0, 0]])
    env.box.level[:] = torch.tensor([5, 0])
    env.time_out_buf = torch.tensor([True, True])
    env.contact = torch.ones(2, 4, dtype=torch.bool)
    env.feet_world = torch.zeros(2, 4, 3)
    env.feet_world[:, :, 0] = cfg.terrain.box_front_x + 0.1
    env._reset(torch.tensor([True, False]))
    assert env.box.level.tolist() == [6, 0]
    assert torch.equal(gen.k_env, k_rows[[6, 0]])
    assert torch.allclose(gen.fixed_lean, leans[[6, 0]]) and float(gen.command[0]) == pytest.approx(float(dists[6]))


def test_box_curriculum_levels_survive_a_checkpoint(tmp_path):
    """--resume continues the box curriculum: the checkpoint keeps each world's level, and a run
    resumed with more envs deals the saved levels out; a checkpoint without them (the go2_jump
    warm start) leaves every world at level 0."""
    from legged_srl.rl.runner import SrlRunner, rsl_rl_cfg

    _, train_cfg = task_registry.get_cfgs("go2_box_jump")
    env = make_env("go2_box_jump", n=3)
    env.box.level[:] = torch.tensor([5, 2, 7])
    runner = SrlRunner(env, rsl_rl_cfg(train_cfg), log_dir=None, device="cpu")
    path = str(tmp_path / "model_0.pt")
    runner.save(path)
    env2 = make_env("go2_box_jump", n=4)
    SrlRunner(env2, rsl_rl_cfg(train_cfg), log_dir=None, device="cpu").load_checkpoint(path)
    assert env2.box.level.tolist() == [5, 2, 7, 5]
    assert torch.allclose(env2.box.height, 0.35 * torch.tensor([5.0, 2, 7, 5]) / 7)
    k_rows = env2.box._references[0]
    assert torch.equal(env2.ff.gen.k_env, k_rows[[5, 2, 7, 5]])   # the reference of each level too
    flat = make_env("go2_jump", n=2)
    flat_path = str(tmp_path / "model_flat.pt")
    SrlRunner(flat, rsl_rl_cfg(task_registry.get_cfgs("go2_jump")[1]), log_dir=None, device="cpu").save(flat_path)
    env3 = make_env("go2_box_jump", n=2)
    SrlRunner(env3, rsl_rl_cfg(train_cfg), log_dir=None, device="cpu").load_checkpoint(flat_path)
    assert env3.box.level.tolist() == [0, 0]


def test_box_curriculum_off_puts_every_world_on_the_full_box():
    """What play.py and evaluate.py run (they switch the curriculum off): the 0.35 m box."""
    env = make_env("go2_box_jump", n=2, terrain={"box_curriculum": False})
    assert torch.allclose(env.box.height, torch.full((2,), 0.35))
    assert env.box._references is None and env.ff.gen.k_env is None and env.ff.gen.fixed_lean is None


@pytest.mark.parametrize("backend", ["warp", "mujoco"])
def test_sim_buffer_sizes_from_the_config(backend):
    """sim.nconmax / sim.njmax size MuJoCo Warp's per-world buffers; native MuJoCo sizes its own."""
    cfg, _ = task_registry.get_cfgs("go2_jump")
    cfg.env.num_envs, cfg.sim.nconmax, cfg.sim.njmax = 2, 12, 60
    env = task_registry.make_env("go2_jump", cfg, sim_backend=backend, sim_device="cpu")
    if backend == "warp":
        assert (env.sim.nconmax, env.sim.njmax) == (12, 60)
    env.step(torch.zeros(2, env.num_actions))
    assert torch.isfinite(env.sim.qpos).all()


def test_env_runs_on_warp_backend():
    """The GPU code path (WarpSim) through the whole env, on Warp's CPU device."""
    cfg, _ = task_registry.get_cfgs("go2_jump")
    cfg.env.num_envs = 3
    env = task_registry.make_env("go2_jump", cfg, sim_backend="warp", sim_device="cpu")
    for _ in range(5):
        obs, rew, dones, extras = env.step(torch.zeros(3, env.num_actions))
    assert torch.isfinite(obs["policy"]).all() and torch.isfinite(rew).all()
    assert type(env.sim).__name__ == "WarpSim"


@pytest.mark.parametrize("task", TASKS)
def test_masked_step_matches_indexed_step(task):
    """The GPU step (masked resets and DR over all worlds, no host reads, as captured in a CUDA
    graph) computes what the CPU step (index resets) does: same backend, same actions, time-outs
    and falls in the run. DR off and no joint noise, so the comparison does not depend on how
    many random numbers either path draws; the privileged observation is noise-free."""
    envs = [make_env(task, 4, backend="warp") for _ in range(2)]
    envs[1].dr.sync_free = True
    for env in envs:
        env.episode_length_buf = torch.tensor([0, 990, 995, 0])   # two time-outs within the run
    gen = torch.Generator().manual_seed(0)
    resets = 0
    for i in range(40):
        a = torch.rand(4, envs[0].num_actions, generator=gen) * 2 - 1
        a[3] = 1.0 if i < 20 else -1.0   # world 3 is driven to its joint limits
        (o0, r0, d0, e0), (o1, r1, d1, e1) = [env.step(a) for env in envs]
        torch.testing.assert_close(o1["privileged"], o0["privileged"], atol=1e-4, rtol=1e-4)
        torch.testing.assert_close(r1, r0, atol=1e-4, rtol=1e-4)
        assert torch.equal(d0, d1) and torch.equal(e0["time_outs"], e1["time_outs"])
        resets += int(d0.sum())
    assert resets >= 2
    torch.testing.assert_close(envs[1].sim.qpos, envs[0].sim.qpos, atol=1e-4, rtol=1e-4)


class HostWork(TorchFunctionMode):
    """Torch calls made by legged_srl that read the device from the host or hand it host data (a list
    or numpy index, a tensor made from Python values): on a GPU each is a sync or a host-to-device
    copy, and either makes the CUDA graph capture of the env step fail."""
    READS = {"__bool__", "item", "tolist", "cpu", "numpy", "__float__", "__int__", "__index__"}
    MAKES = {"tensor", "as_tensor", "asarray", "from_numpy", "new_tensor"}

    def __init__(self):
        super().__init__()
        self.found = set()

    def __torch_function__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        caller = sys._getframe(1)
        if "legged_srl" in caller.f_code.co_filename:
            name = getattr(func, "__name__", str(func))
            index = args[1] if name in ("__getitem__", "__setitem__") and len(args) > 1 else ()
            index = index if isinstance(index, tuple) else (index,)
            if name in self.READS or name in self.MAKES or any(isinstance(i, (list, np.ndarray)) for i in index) \
                    or any(isinstance(a, np.ndarray) for a in list(args) + list(kwargs.values())):
                self.found.add(f"{name} at {caller.f_code.co_filename.split('legged_srl/')[-1]}:{caller.f_lineno}")
        return func(*args, **kwargs)


@pytest.mark.parametrize("task", TASKS + ["go2_box_jump"])
def test_graph_step_path_does_no_host_work(task):
    """The step as the GPU runs it (masked resets and DR draws every step), every DR row on: no torch
    call in it syncs with the host or copies host data to the device, so it can be captured."""
    env = make_env(task, 4, dr=True, backend="warp", dr_rows=ALL_DR_ROWS)
    env.dr.sync_free = True
    env.episode_length_buf = torch.tensor([0, 990, 995, 0])   # time-outs within the run
    for _ in range(2):   # the capture, too, comes after two eager steps
        env.step(torch.zeros(4, env.num_actions))
    with HostWork() as mode:
        for _ in range(20):
            env.step(torch.rand(4, env.num_actions) * 2 - 1)
    assert not mode.found, sorted(mode.found)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="CUDA graph capture needs a GPU (run on the GPU machine)")
@pytest.mark.parametrize("task", TASKS)
def test_captured_step_matches_eager_step_on_the_gpu(task):
    """The env step replayed as one CUDA graph (torch + MuJoCo Warp) computes what the eager step
    does, resets included; and its random numbers (observation noise) change from step to step.

    MuJoCo Warp is not bitwise reproducible from run to run: in one world of 64 any of three envs fed
    the same actions can part from the others by up to 0.65 for a few dozen steps and agree again after
    its reset, the captured one as often as an eager one (two such worlds in one step seen on an H100).
    So each step at most an eighth of the worlds may match neither eager env, and partings (any two
    of the three) stay rare over the run; a capture that replays stale or wrong buffers parts in most
    worlds."""
    envs = [make_env(task, 64, backend="warp", device="cuda:0", graph_step=graph) for graph in (False, False, True)]
    for env in envs:
        env.episode_length_buf = torch.arange(64, device="cuda:0") * 15   # time-outs all along the run
    gen = torch.Generator(device="cuda:0").manual_seed(0)

    def close(x, y):   # per world
        x, y = x.reshape(64, -1), y.reshape(64, -1)
        return ((x - y).abs() <= 1e-3 + 1e-3 * y.abs()).all(-1)

    resets, noise, kept, parted = 0, [], None, 0
    for _ in range(120):
        a = torch.rand(64, envs[0].num_actions, device="cuda:0", generator=gen) * 2 - 1
        (oa, ra, da, _), (ob, rb, db, _), (og, rg, dg, _) = [env.step(a) for env in envs]
        eager_agree = close(ob["privileged"], oa["privileged"]) & close(rb, ra) & (db == da)
        match = [close(og["privileged"], o["privileged"]) & close(rg, r) & (dg == d) for o, r, d in
                 ((oa, ra, da), (ob, rb, db))]
        neither = ~(match[0] | match[1])
        assert neither.sum() <= 64 // 8, f"worlds {neither.nonzero().flatten().tolist()} of the captured step match neither eager env"
        # worlds where the eager envs part, or the captured one parts from either
        parted += int((~eager_agree).sum() + (eager_agree & ~(match[0] & match[1])).sum())
        resets += int(dg.sum())
        clean = clean_obs(envs[2])
        noise.append(og["policy"] - clean)
        if kept:   # rsl_rl keeps the observation it acted on across the next step: not overwritten
            assert torch.equal(kept[0], kept[1])
        kept = (og["policy"], og["policy"].clone())
    assert envs[2]._captured.graph is not None and not envs[2]._captured.failed
    assert resets >= 5 and parted <= 64 * 120 // 50   # the eager envs themselves part rarely
    assert not torch.allclose(noise[-1], noise[-2])


@pytest.mark.skipif(not torch.cuda.is_available(), reason="CUDA graph capture needs a GPU (run on the GPU machine)")
@pytest.mark.parametrize("task", TASKS + ["go2_box_jump"])
def test_step_with_every_dr_row_is_captured_on_the_gpu(task):
    """Training's step (DR on, every row) replays as one CUDA graph: a capture that fails falls back to
    the eager step, which runs several times slower."""
    env = make_env(task, 64, dr=True, backend="warp", device="cuda:0", dr_rows=ALL_DR_ROWS)
    for _ in range(6):
        obs, rew, _, _ = env.step(torch.rand(64, env.num_actions, device="cuda:0") * 2 - 1)
    assert env._captured.graph is not None and not env._captured.failed
    assert torch.isfinite(obs["policy"]).all() and torch.isfinite(rew).all()


@pytest.mark.skipif(not torch.cuda.is_available(), reason="CUDA graph capture needs a GPU (run on the GPU machine)")
def test_a_failed_capture_leaves_an_env_that_steps_eagerly_on_the_gpu():
    """A capture that fails (here: a host sync inside it) warns and falls back to the eager step, which
    still draws random numbers (observation noise, DR, commands) on torch's CUDA generator."""
    env = make_env("go2_jump", 16, dr=True, backend="warp", device="cuda:0")
    step = env._step_device

    def syncing_step(actions):
        if torch.cuda.is_current_stream_capturing():
            torch.cuda.synchronize()   # not allowed while capturing: the capture fails
        return step(actions)

    env._step_device = syncing_step
    env.episode_length_buf = torch.arange(16, device="cuda:0") * 60   # resets (fresh commands) in the run
    with pytest.warns(RuntimeWarning, match="stepping eagerly"):
        for _ in range(3):
            env.step(torch.zeros(16, env.num_actions, device="cuda:0"))
    assert env._captured.failed and env._captured.graph is None
    noise = []
    for _ in range(20):
        obs, rew, _, _ = env.step(torch.rand(16, env.num_actions, device="cuda:0") * 2 - 1)
        noise.append(obs["policy"] - clean_obs(env))
    assert torch.isfinite(obs["policy"]).all() and torch.isfinite(rew).all()
    assert not torch.allclose(noise[-1], noise[-2])


def cached_constants_changed():
    """asarray's cached constants whose values are no longer those they were made from."""
    changed = []
    for (raw, dtype, shape, _, _), t in arrays._CONSTANTS.items():
        made = torch.as_tensor(np.frombuffer(raw, dtype=np.dtype(dtype)).reshape(shape).copy()).to(t)
        if not torch.equal(made, t):
            changed.append((shape, made.ravel()[:4].tolist(), t.ravel()[:4].tolist()))
    return changed


@pytest.mark.parametrize("task,over", [("go2_jump", {}), ("x02_jump", {}), ("go2_box_jump", {}),
                                       ("go2_jump", {"feedforward": "oscillator"})])
def test_env_never_writes_into_a_shared_constant(task, over):
    """asarray caches small constants and hands every caller the same tensor: an in-place write into
    one would change every other env and feedforward of the process. 64 worlds (as many elements as a cached per-world array may have), DR on, resets, the box
    curriculum; and the CUDA graph capture's copy-back only ever writes into private copies."""
    env = make_env(task, 64, dr=True, **over)
    env.episode_length_buf = torch.arange(64) * 16   # time-outs all along the run
    gen = torch.Generator().manual_seed(0)
    for _ in range(120):
        env.step(torch.rand(64, env.num_actions, generator=gen) * 2 - 1)
    assert not cached_constants_changed()
    owners = env._captured_owners()
    shared = [(o, k) for o in owners for k, v in vars(o).items() if isinstance(v, torch.Tensor) and arrays.Arrays.is_cached(v)]
    assert shared   # the FSM's parameters, the IK's nominal pose, ...
    before = {(id(o), k): getattr(o, k).clone() for o, k in shared}
    env.ff.aliased = env.ff.nominal   # two attributes, one constant: one private copy for both
    slots = tensor_slots(owners)
    assert not any(arrays.Arrays.is_cached(t) for _, _, t in slots)
    assert all(torch.equal(getattr(o, k), before[(id(o), k)]) for o, k in shared)
    assert env.ff.aliased is env.ff.nominal
    for _, _, t in slots:   # what the copy-back does to state the step replaced
        if t.is_floating_point():
            t.add_(1.0)
    assert not cached_constants_changed()
    env.step(torch.zeros(64, env.num_actions))
