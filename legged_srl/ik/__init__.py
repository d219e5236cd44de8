"""Analytical leg IK (paper §3.3) and the forward kinematics it is tested against."""
from .biped import BipedIK
from .quadruped import QuadrupedIK


def make_ik(ik_cfg):
    """The IK of a task's ``ik`` config section."""
    get = (lambda k: ik_cfg[k]) if isinstance(ik_cfg, dict) else (lambda k: getattr(ik_cfg, k))
    kind = get("kind")
    if kind == "biped":
        return BipedIK(get("thigh_length"), get("shank_length"), get("hip_pos"), get("sole_offset"))
    if kind == "quadruped":
        return QuadrupedIK(get("thigh_length"), get("shank_length"), get("hip_pos"), get("thigh_offset"))
    raise ValueError(f"ik.kind must be 'biped' or 'quadruped', got {kind!r}")


__all__ = ["BipedIK", "QuadrupedIK", "make_ik"]
