"""The policy observation, declared once (paper §3.4, "State Space"): the contract of env and deploy.

An ordered list of named terms (name, size, scale, noise). The env, the noise vector, the ONNX
metadata, the deploy runtime and sim2sim all derive from this one declaration; the term functions
use only functions numpy and torch share, so the deploy runtime computes the very same numbers.

    base_lin_vel  3  base linear velocity in the base frame (m/s)
    base_ang_vel  3  base angular velocity in the base frame (rad/s)
    pitch, roll   1  trunk attitude (rad)
    delta_action  n  a_ff - q, the last step's feedforward target minus the joint angle now (rad)
    joint_vel     n  joint velocities (rad/s)

28 values for the X02-lite (n = 10), 32 for the Go2 (n = 12). ``noise`` is the half-width of the
uniform noise added in training, in the term's own unit (before scaling).
"""
from dataclasses import asdict, dataclass

import numpy as np

from .math import Arrays, namespace, quat_to_rpy

JOINTS = "joints"  # size placeholder: the robot's number of actuated joints


@dataclass(frozen=True)
class ObsTerm:
    name: str
    size: object       # int, or JOINTS
    scale: float
    noise: float

    def dim(self, n_joints):
        return n_joints if self.size == JOINTS else int(self.size)


OBS_TERMS = (
    ObsTerm("base_lin_vel", 3, 1.0, 0.1),
    ObsTerm("base_ang_vel", 3, 0.25, 0.2),
    ObsTerm("pitch", 1, 1.0, 0.02),
    ObsTerm("roll", 1, 1.0, 0.02),
    ObsTerm("delta_action", JOINTS, 1.0, 0.01),
    ObsTerm("joint_vel", JOINTS, 0.05, 1.5),
)


def term_values(quat, lin_vel_base, ang_vel_base, q, dq, a_ff):
    """Each declared term (unscaled) from the robot state, as {name: (N, size)}."""
    roll, pitch, _ = quat_to_rpy(quat)
    return {
        "base_lin_vel": lin_vel_base,
        "base_ang_vel": ang_vel_base,
        "pitch": pitch[..., None],
        "roll": roll[..., None],
        "delta_action": a_ff - q,
        "joint_vel": dq,
    }


def build(values, n_joints, noise=None, terms=OBS_TERMS):
    """Concatenate the scaled terms in declared order; ``noise`` (N, dim) in [-1, 1] is scaled per term."""
    xp = namespace(values[terms[0].name])
    parts = [values[t.name] * t.scale for t in terms]
    out = xp.concatenate(parts, -1) if xp is np else xp.cat(parts, -1)
    if noise is not None:
        out = out + noise * noise_vector(n_joints, terms, like=out)
    return out


def obs_dim(n_joints, terms=OBS_TERMS):
    return sum(t.dim(n_joints) for t in terms)


def noise_vector(n_joints, terms=OBS_TERMS, like=None):
    """Per-element noise half-widths in observation units (noise x scale), in declared order."""
    vec = np.concatenate([np.full(t.dim(n_joints), t.noise * t.scale) for t in terms])
    if like is None or namespace(like) is np:
        return vec
    return Arrays.like(like).asarray(vec)


def declaration(n_joints, terms=OBS_TERMS):
    """The declaration as plain data (for ONNX metadata and deploy.yaml)."""
    out, start = [], 0
    for t in terms:
        d = asdict(t)
        d["size"] = t.dim(n_joints)
        d["start"] = start
        start += d["size"]
        out.append(d)
    return out
