"""WarpSim: MuJoCo Warp, one model with nworld = num_envs.

- The ``decimation`` physics substeps are captured once in a CUDA graph and replayed each step.
- State is read through zero-copy torch views (``wp.to_torch``). Torch is switched to Warp's
  stream, so torch writes and graph replays are ordered without host syncs.
- The fields the domain randomization writes are allocated per world up front
  (``put_model(..., batch_sizes=...)``) and written in place: randomizing never re-captures.
- Contact / constraint overflow is checked on the device every step and reported by
  ``check_overflow`` (a warning naming the sizes to raise), never dropped silently.
- On Warp's CPU device the same code runs with plain launches (no graph), for tests.
"""
import warnings

import mujoco
import numpy as np
import torch
import warp as wp

import mujoco_warp as mjw

from .base import DR_FIELDS, GRAVITY_FIELD, Sim


class WarpSim(Sim):
    def __init__(self, model, num_envs, decimation, device="cuda:0", nconmax=None, njmax=None,
                 batch_fields=DR_FIELDS, use_graph=None):
        super().__init__(model, num_envs, decimation)
        wp.init()
        self.wp_device = wp.get_device(str(device))
        self.device = torch.device("cuda", self.wp_device.ordinal) if self.wp_device.is_cuda else torch.device("cpu")
        n = self.num_envs
        # contacts per world: the feet (and a few more) touching the ground at once
        self.nconmax = int(nconmax or 4 * max(4, len([g for g in range(model.ngeom) if model.geom_conaffinity[g]])))
        self.njmax = int(njmax or 4 * self.nconmax + 2 * model.nv)
        with wp.ScopedDevice(self.wp_device):
            self.m = mjw.put_model(model, batch_sizes={f: n for f in batch_fields})
            self.m.opt.warn_overflow = 0  # we check and report ourselves (check_overflow)
            self.d = mjw.make_data(model, nworld=n, nconmax=self.nconmax, njmax=self.njmax)
            # gravity per world too (kernels index opt.gravity[worldid % len])
            self._gravity = wp.array(np.tile(model.opt.gravity, (n, 1)).astype(np.float32), dtype=wp.vec3)
            self.m.opt.gravity = self._gravity
            self.stream = wp.get_stream() if self.wp_device.is_cuda else None
        if self.stream is not None:
            torch.cuda.set_stream(wp.stream_to_torch(self.stream))
        self._qpos = wp.to_torch(self.d.qpos)
        self._qvel = wp.to_torch(self.d.qvel)
        self._ctrl = wp.to_torch(self.d.ctrl)
        self._sens = wp.to_torch(self.d.sensordata)
        self._geom_xpos = wp.to_torch(self.d.geom_xpos)
        self._nacon = wp.to_torch(self.d.nacon)
        self._ncollision = wp.to_torch(self.d.ncollision)
        self._nefc = wp.to_torch(self.d.nefc)
        self._overflow = torch.zeros(3, dtype=torch.int32, device=self.device)  # max nacon, ncollision, nefc seen
        self._reset_mask = torch.zeros(n, dtype=torch.bool, device=self.device)
        self._wp_reset_mask = wp.from_torch(self._reset_mask)
        self.use_graph = self.wp_device.is_cuda if use_graph is None else use_graph
        self._graph = None
        self._sens_graph = None
        self._acc_sensors = bool((model.sensor_needstage == mujoco.mjtStage.mjSTAGE_ACC).any())
        self.in_capture = False   # set while an outer (torch) CUDA graph captures the env step

    # --- state --------------------------------------------------------------------------------
    @property
    def qpos(self):
        return self._qpos

    @property
    def qvel(self):
        return self._qvel

    @property
    def sensordata(self):
        return self._sens

    def set_ctrl(self, ctrl):
        self._ctrl.copy_(ctrl)

    # --- stepping -----------------------------------------------------------------------------
    def _physics(self):
        for _ in range(self.decimation):
            mjw.step(self.m, self.d)

    def _sensors(self):
        if self._acc_sensors:
            mjw.forward(self.m, self.d)
            return
        # the position and velocity stages the sensors read, not the collision and constraint solve of a
        # whole forward: the next step's forward computes those again from the same state
        mjw.fwd_kinematics(self.m, self.d)
        mjw.sensor_pos(self.m, self.d)
        mjw.com_vel(self.m, self.d)
        mjw.sensor_vel(self.m, self.d)

    def _capture(self, fn):
        with wp.ScopedDevice(self.wp_device):
            fn()  # compile kernels / warm up outside the capture
            with wp.ScopedCapture() as cap:
                fn()
        return cap.graph

    def _replay(self, fn, name):
        """Run fn: captured into a CUDA graph (stored as ``name``) on the first call, replayed after."""
        with wp.ScopedDevice(self.wp_device):
            if not self.use_graph or self.in_capture:
                fn()
            elif getattr(self, name) is None:
                setattr(self, name, self._capture(fn))
            else:
                wp.capture_launch(getattr(self, name))

    def step(self):
        self._replay(self._physics, "_graph")
        self._track_overflow()

    def update_sensors(self):
        """The sensors of the current state."""
        self._replay(self._sensors, "_sens_graph")

    @property
    def unstable(self):
        return ~torch.isfinite(self._qpos).all(-1) | ~torch.isfinite(self._qvel).all(-1)

    def _track_overflow(self):
        seen = torch.stack([self._nacon[0], self._ncollision[0], self._nefc.max()]).to(torch.int32)
        torch.maximum(self._overflow, seen, out=self._overflow)

    def check_overflow(self):
        """One host read: a message if any world ran out of contact or constraint slots."""
        nacon, ncol, nefc = (int(v) for v in self._overflow.tolist())
        naconmax = self.d.naconmax
        msgs = []
        if nacon > naconmax or ncol > naconmax:
            msgs.append(f"contacts: {max(nacon, ncol)} detected > naconmax {naconmax} "
                        f"(raise nconmax above {self.nconmax} per world)")
        if nefc > self.njmax:
            msgs.append(f"constraints: {nefc} in a world > njmax {self.njmax} (raise njmax)")
        self._overflow.zero_()
        if msgs:
            msg = "MuJoCo Warp overflow, contacts were dropped: " + "; ".join(msgs)
            warnings.warn(msg, RuntimeWarning, stacklevel=2)
            return msg
        return None

    # --- resets and writes --------------------------------------------------------------------
    def reset(self, mask, qpos, qvel):
        """Reset the masked worlds to (qpos, qvel) rows without reading the mask on the host. The
        sensors are computed for every world; the others keep their values, so they go on as if untouched."""
        self._reset_mask.copy_(mask)
        with wp.ScopedDevice(self.wp_device):
            mjw.reset_data(self.m, self.d, reset=self._wp_reset_mask)
        m = mask[:, None]
        self._qpos.copy_(torch.where(m, qpos.to(self._qpos.dtype), self._qpos))
        self._qvel.copy_(torch.where(m, qvel.to(self._qvel.dtype), self._qvel))
        sens = self._sens.clone()
        self.update_sensors()
        self._sens.copy_(torch.where(m, self._sens, sens))

    def set_qvel(self, mask, qvel):
        self._qvel.copy_(torch.where(mask[:, None], qvel.to(self._qvel.dtype), self._qvel))

    def write_field(self, name, mask, values):
        t = self._field(name)
        if t.shape[0] != self.num_envs:
            raise ValueError(f"model field {name} is not allocated per world; add it to batch_fields")
        values = values.to(t.dtype).reshape(t.shape)
        t.copy_(torch.where(mask.view((-1,) + (1,) * (t.dim() - 1)), values, t))

    def move_static_geom(self, geom, mask, pos):
        # MuJoCo Warp computes a world-body geom's pose once (make_data) and never again, so the
        # per-world position is written into the data itself; a device-side select, capturable
        xpos = self._geom_xpos[:, geom]
        xpos.copy_(torch.where(mask[:, None], pos.to(xpos.dtype), xpos))

    def _field(self, name):
        if name == GRAVITY_FIELD:
            return wp.to_torch(self._gravity)
        return wp.to_torch(getattr(self.m, name))
