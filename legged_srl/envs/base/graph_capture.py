"""The whole env step (torch ops and the MuJoCo Warp launches, on one stream) in one CUDA graph.

The step is captured after two eager ones (every buffer exists then) and replayed after that. State
the step replaces (``x = f(x)``) is copied back into the tensors it read, so every replay reads and
writes the same memory. Random numbers come from torch's default CUDA generator (seeded by the run's
seed), which graphs advance on each replay. If capture fails the step stays eager, with a warning.
"""
import warnings

import torch

from ...math import Arrays


class CapturedStep:
    def __init__(self, env, owners):
        """env: runs ``env._step_device(actions)``; owners: the objects whose tensor attributes it reads."""
        self.env, self.owners = env, owners
        self.graph, self.failed, self.eager_steps = None, False, 0

    def step(self, actions):
        """One env step; True when its outputs live in the graph's buffers (the caller copies them)."""
        if self.graph is not None:
            self.actions.copy_(actions)
            self.graph.replay()
            return True
        if self.failed or self.eager_steps < 2:
            self.env._step_device(actions)
            self.eager_steps += 1
            return False
        return self._capture(actions)

    def _capture(self, actions):
        import warp as wp

        env, sim = self.env, self.env.sim
        env.gen = env.dr.gen = None   # custom generators cannot be captured
        if hasattr(env.ff.gen, "_rng"):
            env.ff.gen._rng = None
        slots = tensor_slots(self.owners)
        kept = {k: getattr(env, k) for k in ("obs", "targets")}
        self.actions = actions.clone()
        graph = torch.cuda.CUDAGraph()
        sim.in_capture = True
        try:
            with torch.cuda.graph(graph, stream=torch.cuda.current_stream(env.device)):
                wp.capture_begin(device=sim.wp_device, stream=sim.stream, force_module_load=False, external=True)
                try:
                    env._step_device(self.actions)
                    for o, k, t in slots:
                        new = getattr(o, k)
                        if new is not t:
                            if new.data_ptr() != t.data_ptr():   # not a view of the same memory
                                t.copy_(new)
                            setattr(o, k, t)
                finally:
                    wp.capture_end(device=sim.wp_device, stream=sim.stream)
        except Exception as e:  # noqa: BLE001 (any capture failure: keep training, eagerly)
            # torch's capture_end throws before it takes the generator out of capture mode, and an eager
            # draw would then refuse to run: a fresh copy of its state (seed, offset) is not capturing
            gen = torch.cuda.default_generators[torch.device(env.device).index or 0]
            gen.graphsafe_set_state(gen.clone_state())
            for o, k, t in slots:
                setattr(o, k, t)
            for k, v in kept.items():
                setattr(env, k, v)
            self.failed = True
            warnings.warn(f"CUDA graph capture of the env step failed ({type(e).__name__}: "
                          f"{str(e).splitlines()[0][:160]}); stepping eagerly (slower)", RuntimeWarning)
            env._step_device(actions)
            return False
        finally:
            sim.in_capture = False
        self.graph, self.obs = graph, env.obs   # the captured step's observation buffers
        graph.replay()   # capturing recorded the step without running it
        return True


def tensor_slots(owners):
    """(owner, name, tensor) for every tensor attribute of ``owners``, for the capture to copy replaced
    state back into. A cached constant (``Arrays.asarray``) is shared by every caller, so each is first
    replaced by a private copy (one per constant: attributes that alias stay aliased) that the
    copy-back may write into."""
    private, slots = {}, []
    for o in owners:
        for k, v in vars(o).items():
            if isinstance(v, torch.Tensor):
                if Arrays.is_cached(v):
                    v = private.setdefault(id(v), v.clone())
                    setattr(o, k, v)
                slots.append((o, k, v))
    return slots
