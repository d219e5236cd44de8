"""LeggedRobot: the SRL jumping environment, an rsl_rl ``VecEnv``.

One control step (100 Hz): the SLIP reference advances and the IK gives a_ff; the policy's
feedback a_fb in [-1, 1] adds ``k_b * a_fb`` (paper §3.4, "Action Space"); the sum, clipped to the
joint ranges, is the set point of the joint PD (MuJoCo position actuators with the model's torque
limits), stepped ``decimation`` times. Then: terminations, rewards (one ``_reward_<name>`` method
per term, weights from the config), resets of the finished worlds, observations.

The step runs on the device without reading anything back to the host: resets, domain
randomization and episode statistics are masked over all worlds. On a GPU with MuJoCo Warp the
whole step is therefore captured once into one CUDA graph and replayed (``graph_capture.py``); the
host reads the episode statistics once per PPO iteration (``episode_log``).
"""
import math

import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from ... import observation
from ...config import by_joint_name
from ...contact import JumpTracker, feet_down, touched_down
from ...math import Arrays, quat_rotate_inverse, quat_to_rpy
from ...sim import default_qpos, load_model
from ...sim.domain_rand import DomainRandomizer
from ...sim.factory import make_sim
from ...sim.model import (foot_contact_heights, joint_qpos_adr, model_facts, model_feedforward, nominal_tracking_error,
                          set_pd_gains)
from ...slip.fsm import STATES
from ...slip.offsets import JointOffsets
from ...slip.terrain import ground_height, landing_height, on_box
from .box_curriculum import BoxCurriculum
from .episode_log import EpisodeLog
from .graph_capture import CapturedStep


class LeggedRobot(VecEnv):
    def __init__(self, cfg, sim_backend="auto", sim_device=None, seed=0):
        self.cfg = cfg
        control_dt = float(cfg.control.control_dt)
        self.decimation = int(round(control_dt / cfg.sim.dt))
        if self.decimation < 1 or abs(self.decimation * cfg.sim.dt - control_dt) > 1e-9:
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
        if self.max_episode_length < 1:
            raise ValueError(f"env.episode_length_s {cfg.env.episode_length_s} must be at least one control step ({self.dt} s)")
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

        self.use_feedforward = cfg.control.feedforward != "none"
        self.ff = model_feedforward(cfg, self.model, n, backend="torch", device=dev, seed=seed, kp=facts["kp"])
        self.dr = DomainRandomizer(cfg.domain_rand, self.sim, self.model.body(cfg.asset.base_body).id, self.dt, seed,
                                   rest_target=self.default_joint_pos)
        self.arr = Arrays("torch", dev)
        window = cfg.control.offset_window
        self.offsets = None if window is None else JointOffsets(
            self.arr, n, window, nominal_tracking_error(cfg, self.model, window, float(cfg.sim.dt)))
        self.jump = JumpTracker(n, self.arr)
        self.box = None if cfg.terrain.box_front_x is None else BoxCurriculum(cfg.terrain, self.model, self.sim,
                                                                              self.ff.gen, self.dt)

        self.n_obs = observation.obs_dim(self.num_actions)
        # half-widths of the policy input's uniform noise (the declaration's, x env.obs_noise_level)
        self._obs_noise = t(observation.noise_vector(self.num_actions) * float(cfg.env.obs_noise_level))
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

        self._reward_names = self._check_rewards(cfg.rewards)
        self.episode_sums = {k: torch.zeros(n, device=dev) for k in self._reward_names}
        self._w = torch.zeros(len(self._reward_names), device=dev)   # the current stage's weights
        self._late = None
        self.set_iteration(0)
        self.log = EpisodeLog(self._reward_names, self.box, dev)
        self._state_ids = torch.as_tensor(STATES, device=dev)
        names = list(cfg.asset.joint_names)
        pairs = cfg.rewards.sync_pairs
        self._sync_a = torch.as_tensor([names.index(a) for a, _, _ in pairs], device=dev, dtype=torch.long)
        self._sync_b = torch.as_tensor([names.index(b) for _, b, _ in pairs], device=dev, dtype=torch.long)
        self._sync_s = t([s for _, _, s in pairs])
        self.extras = {}

        use_graph = bool(cfg.sim.graph_step) and dev.type == "cuda" and hasattr(self.sim, "in_capture")
        self._captured = CapturedStep(self, self._captured_owners()) if use_graph else None
        self.reset_idx(torch.arange(n, device=dev))
        self.obs = self._compute_observations()

    def _captured_owners(self):
        """The objects whose tensor attributes the captured step reads and replaces."""
        return [o for o in (self, self.ff, self.ff.gen, self.dr, self.jump, self.box, self.offsets) if o is not None]

    # ------------------------------------------------------------------ config
    def _k_b_deg(self, joint):
        """k_b of a joint: the longest matching key of control.k_b_deg ('' matches all)."""
        k_b = by_joint_name(self.cfg.control.k_b_deg, joint)
        if k_b is None:
            raise ValueError(f"control.k_b_deg has no entry matching joint {joint!r}")
        return float(k_b)

    def _check_rewards(self, rewards):
        """The names of the terms that are on (a weight != 0 in either stage), each checked."""
        terms = sorted(k[len("_reward_"):] for k in dir(type(self)) if k.startswith("_reward_"))
        on = []
        for name, w in rewards.weights.items():
            if name not in terms:
                raise ValueError(f"rewards.weights names {name!r}, but there is no such reward term; terms: {terms}")
            if not (isinstance(w, (list, tuple)) and len(w) == 2 and all(isinstance(x, (int, float)) for x in w)):
                raise ValueError(f"rewards.weights.{name} is {w!r}; expected [early, late] (two numbers)")
            if any(w):
                on.append(name)
        return on

    def set_iteration(self, iteration):
        """The PPO iteration (the runner tells): the early / late reward weights (paper Table
        key_parameters) switch at ``rewards.late_stage_iteration``, written into a device tensor the step reads."""
        late = iteration >= self.cfg.rewards.late_stage_iteration
        if late != self._late:
            self._late = late
            self._w.copy_(torch.tensor([float(self.cfg.rewards.weights[k][1 if late else 0])
                                        for k in self._reward_names]))

    @property
    def reward_weights(self):
        return dict(zip(self._reward_names, self._w.tolist()))

    def ground_height(self, x):
        """Terrain height under world x ((N,) or (N, k)): each world's own box (curriculum)."""
        return ground_height(x, self.cfg.terrain) if self.box is None else self.box.ground_height(x)

    def curriculum_state(self):
        """What a checkpoint keeps of the training curriculum ({} without one)."""
        return {} if self.box is None else self.box.state()

    def load_curriculum_state(self, state):
        if self.box is not None:
            self.box.load_state(state)

    @property
    def episode_length_buf(self):
        return self._episode_length_buf

    @episode_length_buf.setter
    def episode_length_buf(self, value):
        # written in place (the runner randomizes it at the start): the captured step keeps its buffer
        if value is not self._episode_length_buf:
            self._episode_length_buf.copy_(value)

    # ------------------------------------------------------------------ VecEnv
    def get_observations(self):
        return self.obs

    def step(self, actions):
        replayed = self._captured.step(actions) if self._captured is not None else self._step_device(actions)
        rew, done, time_out = self.rew_buf, self.reset_buf, self.time_out_buf
        if replayed:
            # every replay writes the same output buffers; rsl_rl keeps the observation it acted on
            # (by reference) until after the step, so each step hands out its own copies
            self.obs = self._captured.obs.clone()
            rew, done, time_out = rew.clone(), done.clone(), time_out.clone()
        self.extras = {"time_outs": time_out}
        return self.obs, rew, done, self.extras

    def episode_log(self):
        """The statistics of the episodes ended since the last call (one host read), for the logger."""
        log = self.log.flush()
        log["/episode/nan_resets_total"] = float(self.nan_resets)
        log["/reward/late_stage"] = float(self._late)
        if self.sim.check_overflow():
            log["/sim/overflow"] = 1.0
        return log

    def _step_device(self, actions):
        """One control step, all on the device (no host reads): capturable into a CUDA graph."""
        a_fb = torch.clamp(actions, -1.0, 1.0)
        self.actions = a_fb
        gen = self.ff.gen
        if self.cfg.control.resync_touchdown and hasattr(gen, "touchdown"):
            gen.touchdown = touched_down(self.contact)  # seen at the end of the last step
        if self.box is not None and hasattr(gen, "landing_height"):
            gen.landing_height = landing_height(gen, self.cfg.terrain, self.slip_offset[:, 0], self.box.height)
        if hasattr(gen, "robot_vx"):
            gen.robot_vx = self.lin_vel_base[:, 0]   # for the flight's foot placement and the distance feedback
        self.ff.attitude = torch.stack([self.roll, self.pitch], -1)   # for the stance legs' attitude gain
        self.targets, a_ff = self.ff.step(self.dt)
        self.a_ff = a_ff if self.use_feedforward else self.default_joint_pos.expand_as(a_ff)
        target = torch.clamp(self.a_ff + self.k_b * a_fb, self.joint_lower, self.joint_upper)
        if self.offsets is not None:
            target = self.offsets.correct(self.episode_steps, self.q, target, self.joint_lower, self.joint_upper)
        self.sim.set_ctrl(self.dr.delayed(target))   # the action latency row of the DR
        self.sim.step()
        self.episode_length_buf += 1
        self.episode_steps += 1
        self.dr.step(self.episode_length_buf)
        self._update_state()
        self._check_termination()
        self._compute_reward()
        self._reset(self.reset_buf)
        self.obs = self._compute_observations()

    # ------------------------------------------------------------------ state
    def _update_state(self, track=True):
        s = self.sim
        self.base_pos = s.qpos[:, 0:3]
        self.base_quat = s.qpos[:, 3:7]
        self.lin_vel_base = quat_rotate_inverse(self.base_quat, s.qvel[:, 0:3])
        self.ang_vel_base = s.qvel[:, 3:6]
        self.q = s.qpos[:, self.qadr]
        self.dq = s.qvel[:, self.dadr]
        self.roll, self.pitch, self.yaw = quat_to_rpy(self.base_quat)
        new_cycle = self.ff.gen.jumps != self._cycle_count
        self.cycle_yaw = torch.where(new_cycle, self.yaw, self.cycle_yaw)
        self._cycle_count = self.ff.gen.jumps.clone()
        self.com_pos = s.sensor("com_pos")
        self.com_vel = s.sensor("com_vel")
        feet = torch.stack([s.sensor(name) for name in self.foot_sensors], 1)       # (N, L, 3) world
        self.feet_world = feet
        self.feet_base = quat_rotate_inverse(self.base_quat[:, None, :].expand(-1, feet.shape[1], -1),
                                             feet - self.base_pos[:, None, :])
        self.contact = feet_down(feet[..., 2], self.foot_radius, self.ground_height(feet[..., 0]))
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
        if not self.dr.sync_free and not bool(mask.any()):   # the GPU resets masked, as the DR draws
            return
        n = self.num_envs
        self.nan_resets += (self.nan_buf & mask).sum()
        if hasattr(self, "base_pos"):   # not before the first state
            ended_on_box = self.feet_on_box()
            self.log.add(mask, self.episode_sums, self.episode_steps, self.jump.summary(), self.time_out_buf,
                         ended_on_box)
            if self.box is not None:
                self.box.update(mask, self.time_out_buf, ended_on_box)
        self.dr.sample(mask)
        qpos = self.default_qpos.repeat(n, 1)
        noise = (torch.rand(n, self.num_actions, generator=self.gen, device=self.device) * 2 - 1)
        qpos[:, self.qadr] += noise * float(self.cfg.init_state.joint_noise)
        self.sim.reset(mask, qpos, torch.zeros(n, self.model.nv, device=self.device))
        com = self.sim.sensor("com_pos")
        self.ff.gen.reset(mask, foot_x=com[:, 0], ground_height=0.0)
        self.targets = self.ff.gen.targets()
        self.a_ff = torch.where(mask[:, None], self.default_joint_pos, self.a_ff)   # observed until the first step
        offset = torch.stack([com[:, 0] - self.targets.com_pos[:, 0], com[:, 2] - self.targets.com_pos[:, 1]], -1)
        self.slip_offset = torch.where(mask[:, None], offset, self.slip_offset)
        self.jump.reset(mask, com[:, 0])
        if self.offsets is not None:
            self.offsets.reset(mask)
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
        self.ff.use_kp(model_facts(self.model, self.cfg)["kp"])   # its tau / kp offset is for the PD that applies it
        if self.offsets is not None:   # the PD's own sag is another
            window = (self.offsets.start, self.offsets.end)
            self.offsets.set_nominal(nominal_tracking_error(self.cfg, self.model, window, float(self.cfg.sim.dt)))
        for name in ("actuator_gainprm", "actuator_biasprm", "actuator_forcerange"):
            self.dr.nom[name].copy_(self.sim.nominal(name))   # in place: a captured step reads these
        self.reset_idx(torch.arange(self.num_envs, device=self.device))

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

    def _reward_live(self):
        return torch.ones(self.num_envs, device=self.device)

    def _reward_orientation(self):
        """Pitch and roll from level; yaw from the heading at the start of the current jump cycle
        (the paper's aim: "stability in mid-air and upon landing"). A slow turn across jumps is not
        charged here again and again; it shows in the velocity term, whose target points along x."""
        c = self.cfg.rewards
        yaw = torch.remainder(self.yaw - self.cycle_yaw + math.pi, 2 * math.pi) - math.pi
        pitch = self.pitch - self.ff.planned_pitch(self.targets)   # a biped's centroidal plan pitches the trunk
        return -(c.k_p * pitch.abs() + c.k_y * yaw.abs() + c.k_r * self.roll.abs())

    def _reward_velocity(self):
        v = self.targets.com_vel
        target = torch.stack([v[:, 0], torch.zeros_like(v[:, 0]), v[:, 1]], -1)
        return -(self.com_vel - target).norm(dim=-1)

    def _reward_sync(self):
        return -(self.q[:, self._sync_a] - self._sync_s * self.q[:, self._sync_b]).abs().sum(-1)

    def feet_on_box(self):
        """(N,) every foot down on the box top (None on flat ground): the curriculum's, the reward's and
        evaluation's landing."""
        return on_box(self.contact, self.feet_world[..., 0], self.cfg.terrain, self.foot_radius)

    def _reward_box(self):
        """1 while every foot stands on the box top (box jump): the landing the curriculum asks for."""
        return self.feet_on_box().float()

    def _reward_foot_pos(self):
        return -(self.feet_base - self.ff.foot_targets(self.targets)).norm(dim=-1).sum(-1)

    # ------------------------------------------------------------------ observations
    def _slip_err(self):
        return torch.stack([self.com_pos[:, 0], self.com_pos[:, 2]], -1) - self.targets.com_pos - self.slip_offset

    def _compute_observations(self):
        values = observation.term_values(self.base_quat, self.lin_vel_base, self.ang_vel_base, self.q, self.dq, self.a_ff)
        clean = observation.build(values, self.num_actions)
        noise = torch.rand(self.num_envs, self.n_obs, generator=self.gen, device=self.device) * 2 - 1
        policy = clean + noise * self._obs_noise
        state = (self.targets.state.long()[:, None] == self._state_ids).float()   # one-hot FSM state
        privileged = torch.cat([clean, self.base_pos[:, 2:3], self._slip_err(), self.targets.com_vel, state,
                                self.contact.float(), self.dr.privileged()], -1)
        # finite by construction (non-finite worlds were reset above); the guard keeps one missed
        # world from reaching the policy, so the runner needs no per-step NaN check
        policy, privileged = torch.nan_to_num(policy), torch.nan_to_num(privileged)
        return TensorDict({"policy": policy, "privileged": privileged}, batch_size=[self.num_envs], device=self.device)
