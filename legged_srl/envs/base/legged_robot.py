"""LeggedRobot: the SRL jumping environment, an rsl_rl ``VecEnv``.

One control step (100 Hz): the SLIP reference advances and the IK gives a_ff; the policy's
feedback a_fb in [-1, 1] adds ``k_b * a_fb`` (paper §3.4, "Action Space"); the sum, clipped to the
joint ranges, is the set point of the joint PD (MuJoCo position actuators with the model's torque
limits), stepped ``decimation`` times. Then: terminations, rewards (one ``_reward_<name>`` method
per term, weights from the config), resets of the finished worlds, observations.

The step runs on the device without reading anything back to the host: resets, domain
randomization and episode statistics are masked over all worlds. On a GPU with MuJoCo Warp the
whole step (torch and physics) is therefore captured once into one CUDA graph and replayed
(``sim.graph_step``); the host only reads the episode statistics once per rollout.
"""
import math
import warnings

import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from ... import obs as obs_decl
from ...sim import default_qpos, load_model
from ...sim.assist import attitude_hold_torque, hold_inertia
from ...sim.domain_rand import DomainRandomizer
from ...sim.factory import make_sim
from ...sim.model import foot_contact_heights, joint_qpos_adr, model_facts, set_pd_gains
from ...slip.box import level_heights, reference_levels
from ...slip.feedforward import attitude_servo, make_feedforward, servo_gains
from ...slip.fsm import STATES
from ...utils.config import by_joint_name
from ...utils.metrics import JumpTracker, feet_down, ground_height, on_box, touched_down
from ...utils.xp import Arrays


class LeggedRobot(VecEnv):
    def __init__(self, cfg, sim_backend="auto", sim_device=None, seed=0):
        self.cfg = cfg
        control_dt = float(cfg.control.control_dt)
        self.decimation = int(round(control_dt / cfg.sim.dt))
        if abs(self.decimation * cfg.sim.dt - control_dt) > 1e-9:
            raise ValueError(f"control.control_dt {control_dt} must be a multiple of sim.dt {cfg.sim.dt}")
        self.dt = control_dt
        self.model = load_model(cfg)
        self.sim = make_sim(self.model, cfg.env.num_envs, self.decimation, sim_backend, sim_device,
                            nconmax=cfg.sim.nconmax, njmax=cfg.sim.njmax)
        self.device = self.sim.device
        self.num_envs = self.sim.num_envs
        self.num_actions = self.model.nu
        if cfg.env.num_actions not in (None, self.num_actions):
            raise ValueError(f"env.num_actions {cfg.env.num_actions} != the model's {self.num_actions} actuators")
        self.max_episode_length = int(round(cfg.env.episode_length_s / self.dt))
        self.num_steps_per_env = 24   # set by the runner config (train.py); used for the reward stage
        self.common_step_counter = 0
        n, dev = self.num_envs, self.device
        self.gen = torch.Generator(device=dev).manual_seed(int(seed))

        facts = model_facts(self.model, cfg)
        t = lambda x: torch.as_tensor(np.asarray(x), dtype=torch.float32, device=dev)  # noqa: E731
        self.default_joint_pos = t(facts["default_joint_pos"])
        self.joint_lower, self.joint_upper = t(facts["joint_lower"]), t(facts["joint_upper"])
        self.k_b = t([self._k_b_deg(name) for name in cfg.asset.joint_names]) * (math.pi / 180.0)
        self.default_qpos = t(default_qpos(self.model, cfg))
        qadr, dadr = joint_qpos_adr(self.model)
        self.qadr, self.dadr = torch.as_tensor(qadr, device=dev), torch.as_tensor(dadr, device=dev)
        self.foot_sensors = [f"{s}_pos" for s in cfg.asset.foot_sites]
        self.foot_radius = t(foot_contact_heights(self.model, cfg.asset.foot_sites))

        kind = cfg.control.feedforward
        self.use_feedforward = kind != "none"
        self.ff = make_feedforward(cfg, n, backend="torch", device=dev, seed=seed, kp=facts["kp"])
        gains = servo_gains(cfg.asset.joint_names, cfg.control.attitude_servo)
        self._servo = None if gains is None else (t(gains), [int(v) for v in cfg.control.attitude_servo_states])
        self.dr = DomainRandomizer(cfg.domain_rand, self.sim, self.model.body(cfg.asset.base_body).id, self.dt, seed)
        self.arr = Arrays("torch", dev)
        self.jump = JumpTracker(n, self.arr)

        self.n_obs = obs_decl.obs_dim(self.num_actions)
        # half-widths of the policy input's uniform noise (the declaration's, x env.obs_noise_level)
        self._obs_noise = t(obs_decl.noise_vector(self.num_actions) * float(cfg.env.obs_noise_level))
        self._episode_length_buf = torch.zeros(n, dtype=torch.long, device=dev)
        self.episode_steps = torch.zeros(n, device=dev)   # steps since reset (the runner may randomize episode_length_buf)
        self.reset_buf = torch.zeros(n, dtype=torch.bool, device=dev)
        self.time_out_buf = torch.zeros(n, dtype=torch.bool, device=dev)
        self.nan_buf = torch.zeros(n, dtype=torch.bool, device=dev)
        self.rew_buf = torch.zeros(n, device=dev)
        self.a_ff = self.default_joint_pos.repeat(n, 1)
        self.actions = torch.zeros(n, self.num_actions, device=dev)
        self.targets = self.ff.gen.targets()
        self.nan_resets = torch.zeros((), dtype=torch.long, device=dev)   # NaN / unstable worlds reset so far
        self.slip_offset = torch.zeros(n, 2, device=dev)   # robot CoM minus SLIP CoM at reset (x, z)
        self.cycle_yaw = torch.zeros(n, device=dev)        # heading at the start of the current jump cycle
        self._cycle_count = torch.zeros(n, dtype=torch.long, device=dev)

        self._reward_names = [k for k in cfg.rewards.weights if k not in cfg.rewards.disabled]
        for name in self._reward_names:
            if not hasattr(self, f"_reward_{name}"):
                terms = sorted(k[len("_reward_"):] for k in dir(type(self)) if k.startswith("_reward_"))
                raise ValueError(f"rewards.weights names {name!r}, but there is no such reward term; terms: {terms}")
            w = cfg.rewards.weights[name]
            if not (isinstance(w, (list, tuple)) and len(w) == 2 and all(isinstance(x, (int, float)) for x in w)):
                raise ValueError(f"rewards.weights.{name} is {w!r}; expected [early, late] (two numbers)")
        if cfg.rewards.tracking_kernel not in ("linear", "exp"):
            raise ValueError(f"rewards.tracking_kernel is {cfg.rewards.tracking_kernel!r}; accepted: linear, exp")
        for name in cfg.rewards.disabled:
            if name not in cfg.rewards.weights:
                raise ValueError(f"rewards.disabled names {name!r}; reward terms: {sorted(cfg.rewards.weights)}")
        self.episode_sums = {k: torch.zeros(n, device=dev) for k in self._reward_names}
        self._w = torch.zeros(len(self._reward_names), device=dev)   # the current stage's weights
        self._vel_err_scale = torch.tensor([float(k) for k in cfg.rewards.velocity_error_scale], device=dev)
        if self._vel_err_scale.shape != (3,):
            raise ValueError(f"rewards.velocity_error_scale is {cfg.rewards.velocity_error_scale!r}; expected 3 numbers (x, y, z)")
        self._assist_w0, self._assist_decay = float(cfg.assist.attitude_w), int(cfg.assist.decay_iterations)
        if self._assist_w0 < 0 or self._assist_decay < 0:
            raise ValueError(f"assist.attitude_w {self._assist_w0} and assist.decay_iterations {self._assist_decay} must be >= 0")
        if self._assist_w0 > 0:
            self._assist_body = self.model.body(cfg.asset.base_body).id
            self._assist_inertia = t(hold_inertia(self.model, cfg))
        self._assist_w = torch.zeros((), device=dev)   # the hold's natural frequency now (rad/s)
        self._assist_w_now = 0.0
        dr = cfg.domain_rand
        self._dr_ramp, self._dr_start = int(dr.ramp_iterations), float(dr.ramp_start)
        if self._dr_ramp < 0 or not 0.0 <= self._dr_start <= 1.0:
            raise ValueError(f"domain_rand.ramp_iterations {self._dr_ramp} must be >= 0 and "
                             f"domain_rand.ramp_start {self._dr_start} in [0, 1]")
        self._dr_strength_now = 1.0
        if self._dr_ramp > 0:
            self.dr.strength = torch.ones((), device=dev)
        self._late = None
        self._set_stage()
        # episode statistics summed on the device over the resets of a rollout, read once per rollout
        keys = [f"/reward/{k}" for k in self._reward_names] + \
            ["/jump/per_episode", "/jump/apex", "/jump/flight_time", "/jump/distance", "/episode/fall_rate",
             "episodes", "jumped"] + (["/terrain/box_height", "/terrain/on_box"] if cfg.terrain.box_front_x is not None else [])
        self._log_acc = {k: torch.zeros((), device=dev) for k in keys}
        self._state_ids = torch.as_tensor(STATES, device=dev)
        names = list(cfg.asset.joint_names)
        pairs = cfg.rewards.sync_pairs
        self._sync_a = torch.as_tensor([names.index(a) for a, _, _ in pairs], device=dev, dtype=torch.long)
        self._sync_b = torch.as_tensor([names.index(b) for _, b, _ in pairs], device=dev, dtype=torch.long)
        self._sync_s = t([s for _, _, s in pairs])
        self.extras = {"log": {}}

        self._sync_free = self.device.type == "cuda"   # masked resets every step instead of a host check
        self._graph = None
        self._graph_failed = False
        self._eager_steps = 0   # the step is captured after two eager ones (every buffer exists then)
        self.use_graph = bool(getattr(cfg.sim, "graph_step", True)) and self.device.type == "cuda" \
            and hasattr(self.sim, "in_capture")
        self._init_box(cfg.terrain)
        self.reset_idx(torch.arange(n, device=dev))
        self.obs = self._compute_observations()

    # ------------------------------------------------------------------ helpers
    def _k_b_deg(self, joint):
        """k_b of a joint: the longest matching key of control.k_b_deg ('' matches all)."""
        k_b = by_joint_name(self.cfg.control.k_b_deg, joint)
        if k_b is None:
            raise ValueError(f"control.k_b_deg has no entry matching joint {joint!r}")
        return float(k_b)

    def ground_height(self, x):
        """Terrain height under world x ((N,) or (N, k)): each world's own box height (curriculum)."""
        return ground_height(x, self.cfg.terrain, getattr(self, "box_height", None))

    def _init_box(self, terrain):
        """Box-jump scene: the box's height per world. With terrain.box_curriculum each world starts
        at level 0 (top flush with the floor) and moves one level up after an episode that ends
        with every foot on the box, one down otherwise (legged_gym's terrain curriculum), over
        terrain.box_levels heights from 0 to terrain.box_height."""
        if terrain.box_front_x is None:
            return
        n = self.num_envs
        self.box_geom = self.model.geom("box").id
        self._box_xpos = torch.as_tensor(self.model.geom_pos[self.box_geom], dtype=torch.float32, device=self.device)
        self._box_half = float(self.model.geom_size[self.box_geom, 2])
        self.box_levels = int(terrain.box_levels) if terrain.box_curriculum else 1
        self._box_heights = torch.as_tensor(level_heights(terrain, self.box_levels), dtype=torch.float32,
                                            device=self.device)   # refuses fewer than one level
        top = self.box_levels - 1
        self.box_level = torch.full((n,), 0 if terrain.box_curriculum else top, dtype=torch.long, device=self.device)
        self.box_height = torch.zeros(n, device=self.device)
        self._ref_levels = self._reference_levels(terrain) if self.box_levels > 1 and \
            terrain.start_push_stiffness is not None and hasattr(self.ff.gen, "k_env") else None
        self._set_box(torch.ones(n, dtype=torch.bool, device=self.device))

    def _reference_levels(self, terrain):
        """The SLIP of each curriculum level (``legged_srl.slip.box.reference_levels``) as tensors:
        (stiffness rows, leans, distances)."""
        levels = reference_levels(self.ff.gen, terrain, self.box_levels, self.dt)
        return tuple(torch.as_tensor(x, dtype=torch.float32, device=self.device) for x in levels)

    def _set_box(self, mask):
        self.box_height = torch.where(mask, self._box_heights[self.box_level], self.box_height)
        pos = self._box_xpos.repeat(self.num_envs, 1)
        pos[:, 2] = self.box_height - self._box_half
        self.sim.move_static_geom_masked(self.box_geom, mask, pos)
        if self._ref_levels is not None:   # each world's reference at its level, from its next reset on
            gen, (k_rows, leans, dists) = self.ff.gen, self._ref_levels
            lv = self.box_level
            if gen.k_env is None:
                gen.k_env, gen.fixed_lean = k_rows[lv], leans[lv]
                d = dists[lv]
                gen.distance_range = (d, d)   # one tensor (lo = hi), updated in place below
            else:
                gen.k_env = torch.where(mask[:, None], k_rows[lv], gen.k_env)
                gen.fixed_lean = torch.where(mask, leans[lv], gen.fixed_lean)
                d = gen.distance_range[0]   # in place: a captured step keeps reading this memory
                d.copy_(torch.where(mask, dists[lv], d))

    def curriculum_state(self):
        """What a checkpoint keeps of the training curriculum (each world's box level), so --resume
        continues it instead of starting every world at level 0 again; {} without one."""
        if getattr(self, "box_levels", 1) > 1:
            return {"box_level": self.box_level.cpu(), "box_levels": self.box_levels}
        return {}

    def load_curriculum_state(self, state):
        """Restore ``curriculum_state`` (a checkpoint's). With another number of envs the saved levels
        are dealt out in turn; a state of another curriculum (or none) leaves the env as it is."""
        saved = (state or {}).get("box_level")
        if saved is None or getattr(self, "box_levels", 1) <= 1 or state.get("box_levels") != self.box_levels:
            return
        saved = torch.as_tensor(saved, dtype=torch.long)
        idx = torch.arange(self.num_envs) % len(saved)
        self.box_level = saved[idx].clamp(0, self.box_levels - 1).to(self.device)
        self._set_box(torch.ones(self.num_envs, dtype=torch.bool, device=self.device))

    def _box_curriculum(self, mask, ended_on_box):
        """Move the finishing worlds' box one level up (every foot on it at a time-out) or down."""
        up = self.time_out_buf & ended_on_box
        step = torch.where(up, 1, -1)
        level = torch.clamp(self.box_level + step, 0, self.box_levels - 1)
        self.box_level = torch.where(mask, level, self.box_level)
        self._set_box(mask)

    @property
    def episode_length_buf(self):
        return self._episode_length_buf

    @episode_length_buf.setter
    def episode_length_buf(self, value):
        # written in place (the runner randomizes it at the start): the captured step keeps its buffer
        if value is not self._episode_length_buf:
            self._episode_length_buf.copy_(value)

    def _set_stage(self):
        """The early / late reward weights (paper Table key_parameters), switched at
        ``rewards.late_stage_iteration`` PPO iterations, and the attitude hold's fading strength
        (``assist``) and the domain randomization's strength (``domain_rand.ramp_iterations``):
        written into device tensors the step reads."""
        iteration = self.common_step_counter // max(1, self.num_steps_per_env)
        if self._dr_ramp > 0:
            strength = self._dr_start + (1.0 - self._dr_start) * min(1.0, iteration / self._dr_ramp)
            if self._dr_strength_now != strength:   # host copy: no device read per step
                self._dr_strength_now = strength
                self.dr.strength.fill_(strength)
        if self._assist_w0 > 0:
            fade = max(0.0, 1.0 - iteration / self._assist_decay) if self._assist_decay else 1.0
            if self._assist_w_now != self._assist_w0 * fade:   # host copy: no device read per step
                self._assist_w_now = self._assist_w0 * fade
                self._assist_w.fill_(self._assist_w_now)
        late = iteration >= self.cfg.rewards.late_stage_iteration
        if late != self._late:
            self._late = late
            self._w.copy_(torch.tensor([float(self.cfg.rewards.weights[k][1 if late else 0])
                                        for k in self._reward_names]))

    @property
    def reward_weights(self):
        return dict(zip(self._reward_names, self._w.tolist()))

    # ------------------------------------------------------------------ VecEnv
    def get_observations(self):
        return self.obs

    def step(self, actions):
        self._set_stage()
        if self._graph is not None:
            self._actions_in.copy_(actions)
            self._graph.replay()
        elif self.use_graph and not self._graph_failed and self._eager_steps >= 2:
            self._capture_step(actions)
        else:
            self._step_device(actions)
            self._eager_steps += 1
        rew, done, time_out = self.rew_buf, self.reset_buf, self.time_out_buf
        if self._graph is not None:
            # every replay writes the same output buffers; rsl_rl keeps the observation it acted on
            # (by reference) until after the step, so each step hands out its own copies
            self.obs = self._obs_out.clone()
            rew, done, time_out = rew.clone(), done.clone(), time_out.clone()
        self.common_step_counter += 1
        self.extras = {"time_outs": time_out}
        if self.common_step_counter % self.num_steps_per_env == 0:   # once per rollout: the host reads
            self.extras["log"] = self._flush_log()
            if self.sim.check_overflow():
                self.extras["log"]["/sim/overflow"] = 1.0
        return self.obs, rew, done, self.extras

    def _step_device(self, actions):
        """One control step, all on the device (no host reads): capturable into a CUDA graph."""
        a_fb = torch.clamp(actions, -1.0, 1.0)
        self.actions = a_fb
        if self.cfg.control.resync_touchdown and hasattr(self.ff.gen, "touchdown"):
            self.ff.gen.touchdown = touched_down(self.contact)  # seen at the end of the last step
        if self.cfg.terrain.box_front_x is not None and hasattr(self.ff.gen, "landing_height"):
            # the reference lands where the terrain is, one commanded distance ahead of its foot
            gen = self.ff.gen
            gen.landing_height = self.ground_height(gen.p_f[:, 0] + self.slip_offset[:, 0] + gen.command)
        self.targets, a_ff = self.ff.step(self.dt)
        self.a_ff = a_ff if self.use_feedforward else self.default_joint_pos.expand_as(a_ff)
        if self._servo is not None and self.use_feedforward:
            self.a_ff = self.a_ff + attitude_servo(self.base_quat, self.ang_vel_base, self.ff.gen.state, *self._servo)
        target = torch.clamp(self.a_ff + self.k_b * a_fb, self.joint_lower, self.joint_upper)
        self.sim.set_ctrl(target)
        if self._assist_w0 > 0:
            self.sim.set_body_torque(self._assist_body, attitude_hold_torque(
                self.base_quat, self.ang_vel_base, self._assist_inertia, self._assist_w))
        self.sim.step()
        self.episode_length_buf += 1
        self.episode_steps += 1
        self.dr.step(self.episode_length_buf)
        self._update_state()
        self._check_termination()
        self._compute_reward()
        self._reset(self.reset_buf)
        self.obs = self._compute_observations()

    def _captured_owners(self):
        """The objects whose tensor attributes the captured step reads and replaces."""
        return [self, self.ff, self.ff.gen, self.dr, self.jump]

    def _capture_step(self, actions):
        """Capture ``_step_device`` (torch ops and the MuJoCo Warp launches, on one stream) into a
        CUDA graph and run it; later steps replay it. State the step replaces (``x = f(x)``) is
        copied back into the tensors it read (private copies of shared constants: ``tensor_slots``), so
        every replay reads and writes the same memory.
        Random numbers come from torch's default CUDA generator (seeded by the run's seed), which
        graphs advance on each replay. If capture fails the step stays eager, with a warning."""
        import warp as wp

        sim = self.sim
        self.gen = self.dr.gen = None
        if hasattr(self.ff.gen, "_rng"):
            self.ff.gen._rng = None
        slots = tensor_slots(self._captured_owners())
        kept = {k: getattr(self, k) for k in ("obs", "targets")}
        self._actions_in = actions.clone()
        graph = torch.cuda.CUDAGraph()
        sim.in_capture = True
        try:
            with torch.cuda.graph(graph, stream=torch.cuda.current_stream(self.device)):
                wp.capture_begin(device=sim.wp_device, stream=sim.stream, force_module_load=False, external=True)
                try:
                    self._step_device(self._actions_in)
                    for o, k, t in slots:
                        new = getattr(o, k)
                        if new is not t:
                            if new.data_ptr() != t.data_ptr():   # not a view of the same memory
                                t.copy_(new)
                            setattr(o, k, t)
                finally:
                    wp.capture_end(device=sim.wp_device, stream=sim.stream)
        except Exception as e:  # noqa: BLE001 (any capture failure: keep training, eagerly)
            for o, k, t in slots:
                setattr(o, k, t)
            for k, v in kept.items():
                setattr(self, k, v)
            self._graph_failed = True
            warnings.warn(f"CUDA graph capture of the env step failed ({type(e).__name__}: "
                          f"{str(e).splitlines()[0][:160]}); stepping eagerly (slower)", RuntimeWarning)
            self._step_device(actions)
            return
        finally:
            sim.in_capture = False
        self._graph = graph
        self._obs_out = self.obs   # the captured step's observation buffers
        graph.replay()   # capturing recorded the step without running it

    # ------------------------------------------------------------------ state
    def _update_state(self, track=True):
        s = self.sim
        self.base_pos = s.qpos[:, 0:3]
        self.base_quat = s.qpos[:, 3:7]
        self.lin_vel_base = obs_decl.quat_rotate_inverse(self.base_quat, s.qvel[:, 0:3])
        self.ang_vel_base = s.qvel[:, 3:6]
        self.q = s.qpos[:, self.qadr]
        self.dq = s.qvel[:, self.dadr]
        self.roll, self.pitch, self.yaw = obs_decl.quat_to_rpy(self.base_quat)
        new_cycle = self.ff.gen.jumps != self._cycle_count
        self.cycle_yaw = torch.where(new_cycle, self.yaw, self.cycle_yaw)
        self._cycle_count = self.ff.gen.jumps.clone()
        self.com_pos = s.sensor("com_pos")
        self.com_vel = s.sensor("com_vel")
        feet = torch.stack([s.sensor(name) for name in self.foot_sensors], 1)       # (N, L, 3) world
        self.feet_world = feet
        self.feet_base = obs_decl.quat_rotate_inverse(self.base_quat[:, None, :].expand(-1, feet.shape[1], -1),
                                                      feet - self.base_pos[:, None, :])
        ground = self.ground_height(feet[..., 0])
        self.contact = feet_down(feet[..., 2], self.foot_radius, ground)
        if track:
            self.jump.update(~self.contact.any(-1), self.com_pos, self.com_vel, self.dt)

    def _check_termination(self):
        c = self.cfg.termination
        fell = (self.pitch.abs() > math.radians(c.max_pitch_deg)) | (self.roll.abs() > math.radians(c.max_roll_deg))
        bad = ~torch.isfinite(self.sim.qpos).all(-1) | ~torch.isfinite(self.sim.qvel).all(-1) | self.sim.unstable
        self.nan_buf = bad
        self.time_out_buf = self.episode_length_buf >= self.max_episode_length
        self.reset_buf = fell | bad | self.time_out_buf

    # ------------------------------------------------------------------ reset
    def reset_idx(self, env_ids):
        """Reset the worlds env_ids (indices or an (N,) bool mask)."""
        self._reset(self.arr.mask(self.num_envs, env_ids))

    def _reset(self, mask):
        """Reset the masked worlds: new DR parameters, the default pose with joint noise, the SLIP
        reference at rest under the new CoM, zeroed trackers. Masked over all worlds (no host read
        on the GPU); on the CPU a step without resets returns at once."""
        if not self._sync_free and not bool(mask.any()):
            return
        n = self.num_envs
        self.nan_resets += (self.nan_buf & mask).sum()
        ended_on_box = on_box(self.contact, self.feet_world[..., 0], self.cfg.terrain) \
            if hasattr(self, "base_pos") else None   # None also on flat ground
        self._log_episode(mask, ended_on_box)
        if ended_on_box is not None and self.box_levels > 1:
            self._box_curriculum(mask, ended_on_box)
        self.dr.sample(mask)
        qpos = self.default_qpos.repeat(n, 1)
        noise = (torch.rand(n, self.num_actions, generator=self.gen, device=self.device) * 2 - 1)
        qpos[:, self.qadr] += noise * float(self.cfg.init_state.joint_noise)
        self.sim.reset_masked(mask, qpos, torch.zeros(n, self.model.nv, device=self.device))
        com = self.sim.sensor("com_pos")
        self.ff.gen.reset(mask, foot_x=com[:, 0], ground_height=0.0)
        self.targets = self.ff.gen.targets()
        offset = torch.stack([com[:, 0] - self.targets.com_pos[:, 0], com[:, 2] - self.targets.com_pos[:, 1]], -1)
        self.slip_offset = torch.where(mask[:, None], offset, self.slip_offset)
        self.jump.reset(mask, com[:, 0])
        self.episode_length_buf.masked_fill_(mask, 0)
        self.episode_steps.masked_fill_(mask, 0)
        self.cycle_yaw.masked_fill_(mask, 0.0)
        self._cycle_count.masked_fill_(mask, 0)
        for v in self.episode_sums.values():
            v.masked_fill_(mask, 0.0)
        self._update_state(track=False)  # the reset worlds' new state; trackers already advanced

    def use_pd_gains(self, facts):
        """Run with other PD gains (a bundle's or a run's): the model, the randomizer's nominal
        values and every world, which is reset."""
        set_pd_gains(self.model, facts)
        self.ff.set_kp(facts["kp"])   # the force feedforward's tau / kp
        for name in ("actuator_gainprm", "actuator_biasprm", "actuator_forcerange"):
            self.dr.nom[name].copy_(self.sim.nominal(name))   # in place: a captured step reads these
        self.reset_idx(torch.arange(self.num_envs, device=self.device))

    def _log_episode(self, mask, ended_on_box=None):
        """Add the finishing episodes (mask) to the rollout's statistics, on the device."""
        if not hasattr(self, "base_pos"):
            return
        acc, m = self._log_acc, mask.float()
        length = self.episode_steps.clamp_min(1)
        for name, v in self.episode_sums.items():
            acc[f"/reward/{name}"] += (v / length * m).sum()
        summary = self.jump.summary(slice(None))
        jumped = m * (summary["jumps"] > 0)
        acc["/jump/per_episode"] += (summary["jumps"] * m).sum()
        for key in ("apex", "flight_time", "distance"):
            acc[f"/jump/{key}"] += (summary[key] * jumped).sum()
        acc["/episode/fall_rate"] += ((~self.time_out_buf).float() * m).sum()
        if "/terrain/box_height" in acc:   # the box height the episode ran on, and whether it ended on it
            acc["/terrain/box_height"] += (self.box_height * m).sum()
            acc["/terrain/on_box"] += (ended_on_box.float() * m).sum()
        acc["episodes"] += m.sum()
        acc["jumped"] += jumped.sum()

    def _flush_log(self):
        """The rollout's episode statistics as means (one host read), for rsl_rl's logger."""
        keys = list(self._log_acc)
        values = dict(zip(keys, torch.stack([self._log_acc[k] for k in keys]).tolist()))
        for v in self._log_acc.values():
            v.zero_()
        episodes, jumped = values.pop("episodes"), values.pop("jumped")
        log = {"/episode/nan_resets_total": float(self.nan_resets), "/reward/late_stage": float(self._late)}
        if self._assist_w0 > 0:
            log["/assist/attitude_w"] = self._assist_w_now
        if self._dr_ramp > 0:
            log["/domain_rand/strength"] = self._dr_strength_now
        for key, v in values.items():
            per_jump = key.startswith("/jump/") and key != "/jump/per_episode"
            if (jumped if per_jump else episodes) > 0:
                log[key] = v / (jumped if per_jump else episodes)
        return log

    # ------------------------------------------------------------------ reward terms (paper §3.4)
    def _compute_reward(self):
        terms = []
        for i, name in enumerate(self._reward_names):
            r = torch.nan_to_num(getattr(self, f"_reward_{name}")(), nan=0.0, posinf=0.0, neginf=0.0) * self._w[i]
            self.episode_sums[name] += r
            terms.append(r)
        self.reward_terms = torch.stack(terms, -1)   # (N, terms) weighted, before the clipping (play.py reads it)
        total = self.reward_terms.sum(-1)
        self.rew_buf = total.clamp_min(0.0) if self.cfg.rewards.only_positive_rewards else total

    def _reward_termination(self):
        """-1 on a fall (not a time-out). Not in the paper: weight 0 unless configured."""
        return -(self.reset_buf & ~self.time_out_buf).float()

    def _reward_live(self):
        return torch.ones(self.num_envs, device=self.device)

    def _reward_orientation(self):
        """Pitch and roll from level; yaw from the heading at the start of the current jump cycle
        (the paper's aim: "stability in mid-air and upon landing"). A slow turn across jumps is not
        charged here again and again; it shows in the velocity term, whose target points along x."""
        c = self.cfg.rewards
        yaw = torch.remainder(self.yaw - self.cycle_yaw + math.pi, 2 * math.pi) - math.pi
        return -(c.k_p * self.pitch.abs() + c.k_y * yaw.abs() + c.k_r * self.roll.abs())

    def _reward_velocity(self):
        v = self.targets.com_vel
        target = torch.stack([v[:, 0], torch.zeros_like(v[:, 0]), v[:, 1]], -1)
        err = (self.com_vel - target) * self._vel_err_scale
        return self._tracking(err.norm(dim=-1), self.cfg.rewards.sigma_velocity)

    def _reward_body_pos(self):
        """Not in the paper (off unless weighted, e.g. ``--cfg rewards.weights.body_pos=[1,1]``):
        exp(-e^2 / sigma_body_pos^2) of e, the CoM's (x, z) distance from the SLIP reference (the
        metrics' body-position error). The reference runs on over the episode, so a jump that falls
        short stays charged until it is made up, which the per-step velocity error under the
        randomization barely shows. Always the positive kernel: the paper's per-step total is already
        near 0 on the X02, and a penalty would push it under the clip at 0, where it tells nothing."""
        return torch.exp(-(self._slip_err().norm(dim=-1) / self.cfg.rewards.sigma_body_pos) ** 2)

    def _slip_err(self):
        return torch.stack([self.com_pos[:, 0], self.com_pos[:, 2]], -1) - self.targets.com_pos - self.slip_offset

    def _reward_sync(self):
        return -(self.q[:, self._sync_a] - self._sync_s * self.q[:, self._sync_b]).abs().sum(-1)

    def _reward_foot_pos(self):
        err = (self.feet_base - self.ff.foot_targets(self.targets)).norm(dim=-1)
        r = self._tracking(err, self.cfg.rewards.sigma_foot_pos)
        # the paper sums over the feet; the exp kernel is averaged so the term stays within [0, 1]
        return r.mean(-1) if self.cfg.rewards.tracking_kernel == "exp" else r.sum(-1)

    def _tracking(self, err, sigma):
        """The paper's linear penalty -err, or the positive kernel exp(-err^2/sigma^2)."""
        kernel = self.cfg.rewards.tracking_kernel
        if kernel == "linear":
            return -err
        if kernel == "exp":
            return torch.exp(-(err / sigma) ** 2)
        raise ValueError(f"rewards.tracking_kernel is {kernel!r}; accepted: linear, exp")

    # ------------------------------------------------------------------ observations
    def _obs_values(self):
        return obs_decl.term_values(self.base_quat, self.lin_vel_base, self.ang_vel_base, self.q, self.dq, self.a_ff)

    def _compute_observations(self):
        values = self._obs_values()
        clean = obs_decl.build(values, self.num_actions)
        noise = torch.rand(self.num_envs, self.n_obs, generator=self.gen, device=self.device) * 2 - 1
        policy = clean + noise * self._obs_noise
        slip_err = self._slip_err()
        state = (self.targets.state.long()[:, None] == self._state_ids).float()   # one-hot FSM state
        privileged = torch.cat([clean, self.base_pos[:, 2:3], slip_err, self.targets.com_vel, state,
                                self.contact.float(), self.dr.privileged()], -1)
        # finite by construction (non-finite worlds were reset above); the guard keeps one missed
        # world from reaching the policy, so the runner needs no per-step NaN check
        policy, privileged = torch.nan_to_num(policy), torch.nan_to_num(privileged)
        return TensorDict({"policy": policy, "privileged": privileged}, batch_size=[self.num_envs], device=self.device)


def tensor_slots(owners):
    """(owner, name, tensor) for every tensor attribute of ``owners``, for the CUDA graph capture to
    copy replaced state back into. A cached constant (``Arrays.asarray``) is shared by every caller, so
    each is first replaced by a private copy (one per constant: attributes that alias stay aliased)
    that the copy-back may write into."""
    private, slots = {}, []
    for o in owners:
        for k, v in vars(o).items():
            if isinstance(v, torch.Tensor):
                if Arrays.is_cached(v):
                    v = private.setdefault(id(v), v.clone())
                    setattr(o, k, v)
                slots.append((o, k, v))
    return slots
