"""Biped leg IK: hip pitch, knee, ankle pitch from a foot-site target (paper eqs. 2-4).

Hip yaw and roll are not set by the IK and stay at their default angle (0), so each leg moves in
the sagittal plane through its hip. The ankle keeps the sole parallel to the trunk
(dc3 = dc1 + dc2 in the paper; here ankle = -(hip + knee)), which makes the foot site a fixed
offset below the ankle axis in the base frame.
"""
from ..math import Arrays, namespace
from .planar import planar_fk, planar_ik


class BipedIK:
    """Batched over (..., legs): targets and results have shape (..., n_legs, 3)."""

    def __init__(self, thigh_length, shank_length, hip_pos, sole_offset_z, name="biped_ik"):
        """hip_pos: (n_legs, 3) hip pitch axis in the base frame at zero yaw/roll;
        sole_offset_z: foot site below the ankle axis (m, positive down)."""
        self.l1, self.l2 = float(thigh_length), float(shank_length)
        if self.l1 <= 0 or self.l2 <= 0:
            raise ValueError(f"{name}: thigh_length and shank_length must be > 0, got {self.l1}, {self.l2}")
        self.hip_pos = [[float(v) for v in row] for row in hip_pos]
        self.sole = float(sole_offset_z)
        self.name = name

    def _hip(self, like):
        return Arrays.like(like).asarray(self.hip_pos)

    def solve(self, foot, clamp=False, pitch=None):
        """foot: (..., n_legs, 3) foot-site targets in the base frame -> (..., n_legs, 3) [hip, knee, ankle].
        pitch: (...,) the trunk's pitch (rad): the sole level in the world instead of parallel to the trunk."""
        xp = namespace(foot)
        if foot.shape[-2:] != (len(self.hip_pos), 3):
            raise ValueError(f"{self.name}: foot targets must have shape (..., {len(self.hip_pos)}, 3), got {tuple(foot.shape)}")
        rel = foot - self._hip(foot)
        if pitch is None:
            hip, knee = planar_ik(rel[..., 0], rel[..., 2] + self.sole, self.l1, self.l2, +1.0, self.name, clamp)
            return xp.stack([hip, knee, -(hip + knee)], -1)
        th = pitch[..., None]   # the ankle axis sits the sole offset above the site along the world's vertical
        hip, knee = planar_ik(rel[..., 0] - self.sole * xp.sin(th), rel[..., 2] + self.sole * xp.cos(th),
                              self.l1, self.l2, +1.0, self.name, clamp)
        return xp.stack([hip, knee, -(hip + knee) - th], -1)

    def forward(self, q):
        """q: (..., n_legs, 3) [hip, knee, ankle] -> foot-site positions (..., n_legs, 3) in the base frame."""
        xp = namespace(q)
        x, z = planar_fk(q[..., 0], q[..., 1], self.l1, self.l2)
        # the sole offset rotates with the foot's absolute pitch hip + knee + ankle
        a = q[..., 0] + q[..., 1] + q[..., 2]
        x = x - self.sole * xp.sin(a)
        z = z - self.sole * xp.cos(a)
        return xp.stack([x, xp.zeros_like(x), z], -1) + self._hip(q)
