"""Quadruped leg IK: hip abduction, thigh, knee (calf) from a foot target (paper eqs. 2-3).

The quadruped has no ankle (paper §3.4). The abduction angle follows from the target's lateral
offset: the thigh joint sits ``thigh_offset`` to the side of the abduction axis, so in the y-z
plane the leg's sagittal length is sqrt(y^2 + z^2 - offset^2). The knee bends backward
(calf angle negative), as on the Go2.
"""
from ..math import Arrays, namespace
from .planar import planar_fk, planar_ik


class QuadrupedIK:
    def __init__(self, thigh_length, calf_length, hip_pos, thigh_offset, name="quadruped_ik"):
        """hip_pos: (n_legs, 3) abduction axes in the base frame; thigh_offset: (n_legs,) signed lateral
        offset of each thigh joint from its abduction axis (+ left)."""
        self.l1, self.l2 = float(thigh_length), float(calf_length)
        if self.l1 <= 0 or self.l2 <= 0:
            raise ValueError(f"{name}: thigh_length and calf_length must be > 0, got {self.l1}, {self.l2}")
        self.hip_pos = [[float(v) for v in row] for row in hip_pos]
        self.offset = [float(v) for v in thigh_offset]
        if len(self.offset) != len(self.hip_pos):
            raise ValueError(f"{name}: thigh_offset needs one value per leg ({len(self.hip_pos)}), got {len(self.offset)}")
        self.name = name

    def solve(self, foot, clamp=False):
        """foot: (..., n_legs, 3) foot centres in the base frame -> (..., n_legs, 3) [hip, thigh, calf]."""
        xp = namespace(foot)
        arr = Arrays.like(foot)
        if foot.shape[-2:] != (len(self.hip_pos), 3):
            raise ValueError(f"{self.name}: foot targets must have shape (..., {len(self.hip_pos)}, 3), got {tuple(foot.shape)}")
        rel = foot - arr.asarray(self.hip_pos)
        off = arr.asarray(self.offset)
        x, y, z = rel[..., 0], rel[..., 1], rel[..., 2]
        r2 = y * y + z * z - off * off
        if not clamp and bool((r2 <= 0).any()):
            raise ValueError(f"{self.name}: IK target closer to the abduction axis than the thigh offset {self.offset}")
        zs = -xp.sqrt(xp.clip(r2, 1e-9, None))  # the leg points down in the abduction-rotated frame
        abd = xp.arctan2(z, y) - xp.arctan2(zs, off)
        abd = xp.arctan2(xp.sin(abd), xp.cos(abd))
        thigh, calf = planar_ik(x, zs, self.l1, self.l2, -1.0, self.name, clamp)
        return xp.stack([abd, thigh, calf], -1)

    def forward(self, q):
        """q: (..., n_legs, 3) [hip, thigh, calf] -> foot centres (..., n_legs, 3) in the base frame."""
        xp = namespace(q)
        arr = Arrays.like(q)
        x, zs = planar_fk(q[..., 1], q[..., 2], self.l1, self.l2)
        off = arr.asarray(self.offset)
        ca, sa = xp.cos(q[..., 0]), xp.sin(q[..., 0])
        y = off * ca - zs * sa
        z = off * sa + zs * ca
        return xp.stack([x, y, z], -1) + arr.asarray(self.hip_pos)
