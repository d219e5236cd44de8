"""One implementation for training (torch) and deploy (numpy).

The SLIP FSM and the IK are written against the small set of functions that numpy and torch
share by name (sqrt, arccos, arctan2, clip, where, ...), so the same code runs batched on the GPU
during training and on a robot computer with numpy alone. Only array creation differs.
"""
import numpy as np

_CONSTANTS = {}  # small constant tensors by (values, dtype, device): made once, no host->device copy per call


def namespace(x):
    """The array module of ``x``: numpy for numpy arrays, torch for tensors."""
    if isinstance(x, np.ndarray) or np.isscalar(x):
        return np
    import torch  # imported lazily: the deploy path never has torch

    if isinstance(x, torch.Tensor):
        return torch
    raise TypeError(f"expected a numpy array or torch tensor, got {type(x).__name__}")


class Arrays:
    """Creates arrays of one backend, dtype and device."""

    def __init__(self, backend="numpy", device=None, dtype=None):
        if backend == "numpy":
            self.xp = np
            self.dtype = np.dtype(dtype or np.float64)
            self.device = None
        elif backend == "torch":
            import torch

            self.xp = torch
            self.dtype = dtype or torch.float32
            self.device = torch.device(device or "cpu")
        else:
            raise ValueError(f"backend must be 'numpy' or 'torch', got {backend!r}")

    @classmethod
    def like(cls, x):
        xp = namespace(x)
        if xp is np:
            return cls("numpy", dtype=x.dtype)
        return cls("torch", device=x.device, dtype=x.dtype)

    def _kw(self, dtype=None):
        if self.xp is np:
            return {"dtype": dtype or self.dtype}
        return {"dtype": dtype or self.dtype, "device": self.device}

    def zeros(self, *shape, dtype=None):
        return self.xp.zeros(shape, **self._kw(dtype))

    def asarray(self, x, dtype=None):
        if self.xp is np:
            return np.asarray(x, dtype=dtype or self.dtype)
        import torch

        if isinstance(x, torch.Tensor):
            return torch.as_tensor(x, **self._kw(dtype))
        a = np.asarray(x)
        if a.size > 64:
            return torch.as_tensor(a, **self._kw(dtype))
        # a small constant (model parameters, offsets): cached, so the training step never copies it
        # from the host again (which would also break CUDA graph capture); treat it as read-only
        key = (a.tobytes(), a.dtype.str, a.shape, str(dtype or self.dtype), str(self.device))
        if key not in _CONSTANTS:
            _CONSTANTS[key] = torch.as_tensor(a, **self._kw(dtype))
        return _CONSTANTS[key]

    @staticmethod
    def is_cached(x):
        """Whether ``x`` is one of asarray's cached constants (shared by every caller: never write into it)."""
        return any(x is t for t in _CONSTANTS.values())

    def long(self, *shape):
        return self.zeros(*shape, dtype=np.int64 if self.xp is np else self.xp.long)

    def bool(self, *shape):
        return self.zeros(*shape, dtype=bool if self.xp is np else self.xp.bool)

    def mask(self, n, env_ids=None):
        """(n,) bool mask: all True for env_ids None, else True at env_ids (indices or a bool mask)."""
        if str(getattr(env_ids, "dtype", "")) in ("bool", "torch.bool") and tuple(env_ids.shape) == (n,):
            return env_ids   # already a mask: used as it is (no index conversion, no host sync)
        m = self.bool(n)
        if env_ids is None:
            m[:] = True
        else:
            m[env_ids] = True
        return m

    def generator(self, seed):
        if self.xp is np:
            return np.random.default_rng(seed)
        return self.xp.Generator(device=self.device).manual_seed(int(seed))

    def rand(self, n, generator=None):
        if self.xp is np:
            return (generator or np.random.default_rng()).random(n)
        return self.xp.rand(n, generator=generator, **self._kw())
