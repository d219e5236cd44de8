"""The joints' offsets, measured in the robot's first stand and taken out of its targets.

A joint's PD holds it at its target plus its offset (between motor and joint: a calibration error on a
robot, the motor offset row of the DR) plus its sag under load. The encoders read the joint (the
X02's dual encoders), so the offset shows in q - target. Over control steps [start, end) after a
reset each joint's mean q - target, less ``nominal`` (the same mean of the model without offsets and
DR: the PD's own sag on this reference, ``nominal_tracking_error``), is its offset; from step ``end``
on it is subtracted from the joint's targets, until the next reset. Numpy and torch share this code:
the env, sim2sim and the deploy runtime run the same estimator.
"""
import numpy as np

from ..math import Arrays, namespace


class JointOffsets:
    def __init__(self, arr, num, window, nominal):
        """arr: the backend's ``Arrays``; window: (start, end) control steps after a reset; nominal:
        (n_joints,) the model's own mean q - target over the window."""
        self.start, self.end = (int(v) for v in window)
        if not 1 <= self.start < self.end:
            raise ValueError(f"control.offset_window must be (start, end) control steps with 1 <= start < end, got {window}")
        self.nominal = arr.asarray(np.asarray(nominal, dtype=np.float64)) + 0   # its own copy: set_nominal writes it
        shape = (int(num), len(nominal))
        self.sum, self.offset = arr.zeros(*shape), arr.zeros(*shape)
        self.count = arr.zeros(*shape)   # finite readings summed: a bad encoder sample is skipped
        self.last = arr.zeros(*shape)   # the targets applied at the last step

    def set_nominal(self, nominal):
        """Another PD's ``nominal`` (n_joints,), in place (a captured step reads this array)."""
        self.nominal[:] = Arrays.like(self.nominal).asarray(np.asarray(nominal, dtype=np.float64))

    def reset(self, mask):
        """Forget the estimate of the masked robots ((N,) bool): they measure again after their reset."""
        xp = namespace(self.sum)
        m = mask[:, None]
        self.sum = xp.where(m, xp.zeros_like(self.sum), self.sum)
        self.count = xp.where(m, xp.zeros_like(self.count), self.count)
        self.offset = xp.where(m, xp.zeros_like(self.offset), self.offset)

    def correct(self, step, q, target, lower, upper):
        """The targets to apply at control step ``step`` ((N,) steps since each robot's reset): ``target``
        less the offsets measured so far, within [lower, upper]; q: (N, n_joints) the joints now."""
        xp = namespace(target)
        valid = ((step >= self.start) & (step < self.end))[:, None] & xp.isfinite(q)
        self.sum = self.sum + xp.where(valid, q - self.last, xp.zeros_like(q))
        self.count = self.count + valid
        done = ((step == self.end)[:, None]) & (self.count > 0)
        mean = self.sum / xp.where(self.count > 0, self.count, xp.ones_like(self.count))
        self.offset = xp.where(done, mean - self.nominal[None], self.offset)
        self.last = xp.clip(target - self.offset, lower, upper)
        return self.last
