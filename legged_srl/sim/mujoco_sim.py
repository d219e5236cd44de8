"""MujocoSim: native MuJoCo on the CPU, N worlds stepped by ``mujoco.rollout`` on a thread pool.

The default when no GPU is present, and the engine under sim2sim. Each world has its own MjModel
copy, so the per-world domain randomization is a plain write into that copy."""
import copy
import os

import mujoco
import numpy as np
import torch
from mujoco import rollout

from .base import GRAVITY_FIELD, Sim

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS
CONTROL_SPEC = int(mujoco.mjtState.mjSTATE_CTRL)


class MujocoSim(Sim):
    def __init__(self, model, num_envs, decimation, nthread=None):
        super().__init__(model, num_envs, decimation)
        self.device = torch.device("cpu")
        n = self.num_envs
        self.models = [copy.deepcopy(model) for _ in range(n)]
        # threads stepping the worlds: all cores, or OMP_NUM_THREADS where set (several runs sharing a machine)
        self.nthread = max(1, min(n, nthread or int(os.environ.get("OMP_NUM_THREADS") or 0) or os.cpu_count() or 1))
        self.datas = [mujoco.MjData(model) for _ in range(self.nthread)]
        self._rollout = rollout.Rollout(nthread=self.nthread if self.nthread > 1 else 0)
        self.nstate = mujoco.mj_stateSize(model, STATE_SPEC)
        self._state = np.zeros((n, self.nstate))
        self._ctrl = np.zeros((n, self.decimation, model.nu))
        self._out_state = np.zeros((n, self.decimation, self.nstate))
        self._out_sens = np.zeros((n, self.decimation, model.nsensordata))
        # state layout: time, qpos, qvel, act, ... (mjSTATE_FULLPHYSICS)
        self._qpos_sl = slice(1, 1 + model.nq)
        self._qvel_sl = slice(1 + model.nq, 1 + model.nq + model.nv)
        d = mujoco.MjData(model)
        mujoco.mj_forward(model, d)
        mujoco.mj_getState(model, d, self._state[0], STATE_SPEC)
        self._state[:] = self._state[0]
        self._sens = np.tile(d.sensordata, (n, 1))
        self._t_qpos = torch.zeros(n, model.nq)
        self._t_qvel = torch.zeros(n, model.nv)
        self._t_sens = torch.zeros(n, model.nsensordata)
        self.unstable = torch.zeros(n, dtype=torch.bool)
        self._sync()

    def _sync(self):
        self._t_qpos.copy_(torch.from_numpy(self._state[:, self._qpos_sl]))
        self._t_qvel.copy_(torch.from_numpy(self._state[:, self._qvel_sl]))
        self._t_sens.copy_(torch.from_numpy(self._sens))

    @property
    def qpos(self):
        return self._t_qpos

    @property
    def qvel(self):
        return self._t_qvel

    @property
    def sensordata(self):
        return self._t_sens

    def set_ctrl(self, ctrl):
        self._ctrl[:, :, :self.model.nu] = ctrl.detach().cpu().double().numpy()[:, None, :]

    def step(self):
        self._rollout.rollout(self.models, self.datas, self._state, self._ctrl, control_spec=CONTROL_SPEC,
                              nstep=self.decimation, state=self._out_state, sensordata=self._out_sens, skip_checks=True)
        # MuJoCo resets a world whose accelerations blow up (NaN / huge): its clock restarts at 0.
        expected = self._state[:, 0] + self.decimation * self.model.opt.timestep
        self._state[:] = self._out_state[:, -1]
        self._sens[:] = self._out_sens[:, -1]
        self.unstable = torch.from_numpy(self._state[:, 0] < expected - 1e-9)
        self._sync()

    def _forward_rows(self, idx):
        """Recompute the sensors of worlds whose state was written."""
        d = self.datas[0]
        for i in idx:
            mujoco.mj_setState(self.models[i], d, self._state[i], STATE_SPEC)
            mujoco.mj_forward(self.models[i], d)
            self._sens[i] = d.sensordata

    def reset(self, mask, qpos, qvel):
        idx = _index(mask)
        self._state[idx] = 0.0
        self._state[idx, self._qpos_sl] = qpos[idx].detach().cpu().double().numpy()
        self._state[idx, self._qvel_sl] = qvel[idx].detach().cpu().double().numpy()
        self._ctrl[idx] = 0.0
        self._forward_rows(idx)
        self._sync()

    def set_qvel(self, mask, qvel):
        idx = _index(mask)
        self._state[idx, self._qvel_sl] = qvel[idx].detach().cpu().double().numpy()
        self._sync()

    def move_static_geom(self, geom, mask, pos):
        # MuJoCo recomputes every geom's pose from geom_pos in each step's kinematics
        p = pos.detach().cpu().double().numpy()
        for i in _index(mask):
            self.models[i].geom_pos[geom] = p[i]

    def write_field(self, name, mask, values):
        vals = values.detach().cpu().double().numpy()
        for i in _index(mask):
            target = self.models[i].opt.gravity if name == GRAVITY_FIELD else getattr(self.models[i], name)
            target[...] = vals[i].reshape(target.shape)


def _index(mask):
    """The world indices of an (N,) bool mask (a host array: the CPU backend may look)."""
    return np.flatnonzero(np.asarray(mask.detach().cpu(), dtype=bool))
