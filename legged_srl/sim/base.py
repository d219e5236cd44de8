"""The simulator interface the env talks to (both backends implement it).

State is read as torch tensors of shape (num_envs, ...): ``qpos``, ``qvel``, ``sensordata``
(MuJoCo layouts). Controls are the position-actuator targets (the joint PD's set points).
Domain randomization writes per-world model fields (``write_field``) that were allocated up front,
so randomizing never rebuilds or re-captures anything.
"""
import numpy as np
import torch

# Model fields the domain randomization writes per world (legged_srl/sim/domain_rand.py).
DR_FIELDS = ("body_mass", "body_subtreemass", "body_ipos", "geom_friction", "geom_solref", "actuator_gainprm",
             "actuator_biasprm", "actuator_forcerange", "dof_damping", "dof_frictionloss", "dof_armature")
GRAVITY_FIELD = "gravity"  # model.opt.gravity


class Sim:
    num_envs: int
    device: torch.device
    model = None          # the host mujoco.MjModel
    decimation: int
    unstable: torch.Tensor  # (N,) worlds the engine found unstable in the last step (NaN / blow-up)

    def __init__(self, model, num_envs, decimation):
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if decimation < 1:
            raise ValueError(f"decimation must be >= 1, got {decimation}")
        self.model = model
        self.num_envs = int(num_envs)
        self.decimation = int(decimation)
        self._sensor_slices = {}
        for i in range(model.nsensor):
            s = model.sensor(i)
            self._sensor_slices[s.name] = slice(int(model.sensor_adr[i]), int(model.sensor_adr[i] + model.sensor_dim[i]))

    # --- to implement: every write takes full (N, ...) values and an (N,) bool mask of the worlds it
    # applies to; on the GPU the mask is never read on the host (no sync, capturable) ---------------
    @property
    def qpos(self) -> torch.Tensor: raise NotImplementedError
    @property
    def qvel(self) -> torch.Tensor: raise NotImplementedError
    @property
    def sensordata(self) -> torch.Tensor: raise NotImplementedError
    def set_ctrl(self, ctrl: torch.Tensor): raise NotImplementedError
    def step(self): raise NotImplementedError
    def reset(self, mask: torch.Tensor, qpos: torch.Tensor, qvel: torch.Tensor): raise NotImplementedError
    def set_qvel(self, mask: torch.Tensor, qvel: torch.Tensor): raise NotImplementedError
    def write_field(self, name: str, mask: torch.Tensor, values: torch.Tensor): raise NotImplementedError

    def move_static_geom(self, geom, mask, pos):
        """Put world-body geom `geom` (id) at world position pos (N, 3) in the masked worlds, from
        the next step or reset on (the box-height curriculum lowers the box into the floor)."""
        raise NotImplementedError

    # --- shared --------------------------------------------------------------------------------
    def sensor(self, name):
        """(N, dim) view of one sensor's data."""
        if name not in self._sensor_slices:
            raise KeyError(f"no sensor {name!r} in the model; sensors: {sorted(self._sensor_slices)}")
        return self.sensordata[:, self._sensor_slices[name]]

    def nominal(self, name):
        """The model's own value of a field, as a torch tensor (float32)."""
        src = self.model.opt.gravity if name == GRAVITY_FIELD else getattr(self.model, name)
        return torch.as_tensor(np.array(src), dtype=torch.float32, device=self.device)

    def check_overflow(self):
        """Raise nothing, return a message if contacts or constraints overflowed since the last call."""
        return None



def all_worlds(n, device="cpu"):
    """The (n,) mask of every world."""
    return torch.ones(n, dtype=torch.bool, device=device)
