"""Choosing a backend: MuJoCo Warp on a GPU, native MuJoCo on the CPU."""
import torch

BACKENDS = ("auto", "warp", "mujoco")


def resolve_backend(backend, device):
    """(backend, device) after 'auto': warp with CUDA, else mujoco on the CPU."""
    if backend not in BACKENDS:
        raise ValueError(f"sim backend must be one of {BACKENDS}, got {backend!r}")
    device = str(device or ("cuda:0" if torch.cuda.is_available() else "cpu"))
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"device {device!r} asked for, but no CUDA GPU is available; use --device cpu")
    if backend == "auto":
        backend = "warp" if device.startswith("cuda") else "mujoco"
    if backend == "mujoco" and device != "cpu":
        raise ValueError("the mujoco backend runs on the CPU only; use --device cpu or --sim warp")
    return backend, device


def make_sim(model, num_envs, decimation, backend="auto", device=None, nconmax=None, njmax=None, **kw):
    """nconmax / njmax: MuJoCo Warp's contact and constraint buffers per world (None: sized from the
    model); native MuJoCo sizes its own and ignores them."""
    backend, device = resolve_backend(backend, device)
    if backend == "warp":
        from .warp_sim import WarpSim

        return WarpSim(model, num_envs, decimation, device=device, nconmax=nconmax, njmax=njmax, **kw)
    from .mujoco_sim import MujocoSim

    return MujocoSim(model, num_envs, decimation, **kw)
