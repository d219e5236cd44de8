"""CUDA graphs for the PPO's per-step policy call and its mini-batch gradient step: on a GPU each is a
few hundred small kernels whose launch cost, not their arithmetic, sets the iteration's time.

A ``CapturedCall`` runs ``fn()`` eagerly for its first ``warmup`` calls (on a side stream, so that lazy
library state exists before the capture), then captures it once and replays it. ``fn`` must read and
write only tensors whose memory stays put: the caller copies its inputs into fixed tensors and reads
the outputs the capture returned, which every replay overwrites. Off the GPU it is a plain call.
"""
import contextlib
import warnings

import torch


class CapturedCall:
    def __init__(self, fn, device, name, warmup=1):
        self.fn, self.name, self.warmup = fn, name, warmup
        self.enabled = torch.device(device).type == "cuda"
        self.graph, self.out, self.calls = None, None, 0

    def __call__(self):
        if self.graph is not None:
            self.graph.replay()
            return self.out
        if not self.enabled:
            return self.fn()
        if self.calls < self.warmup:
            self.calls += 1
            side = torch.cuda.Stream()
            side.wait_stream(torch.cuda.current_stream())
            with torch.cuda.stream(side):
                out = self.fn()
            torch.cuda.current_stream().wait_stream(side)
            return out
        graph = torch.cuda.CUDAGraph()
        try:
            with torch.cuda.graph(graph):
                out = self.fn()
        except Exception as e:  # noqa: BLE001 (any capture failure: keep training, eagerly)
            while e.__context__ is not None:   # the op that broke the capture, not capture_end's report
                e = e.__context__
            self.enabled = False
            warnings.warn(f"CUDA graph capture of {self.name} failed "
                          f"({type(e).__name__}: {str(e).splitlines()[0][:160]}); running it eagerly (slower)",
                          RuntimeWarning)
            return self.fn()
        self.graph, self.out = graph, out
        graph.replay()   # capturing recorded the call without running it
        return out


@contextlib.contextmanager
def buffers_kept_in_place(modules):
    """Modules may replace their buffers inside (rsl_rl's normalizer assigns a new ``_std`` each
    update): on exit each replaced buffer is copied into the tensor it replaced and put back, so a
    captured graph that reads it sees the new values."""
    kept = [(m, k, b) for root in modules for m in root.modules() for k, b in m._buffers.items() if b is not None]
    yield
    with torch.no_grad():
        for m, k, b in kept:
            if m._buffers[k] is not b:
                b.copy_(m._buffers[k])
                m._buffers[k] = b
