"""Quaternion (w, x, y, z) rotations in the functions numpy and torch share (see ``arrays``)."""
import numpy as np

from .arrays import namespace


def quat_to_rpy(q):
    """(..., 4) quaternions -> roll, pitch, yaw (ZYX Euler), each (...)."""
    xp = namespace(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = xp.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = xp.arcsin(xp.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = xp.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def quat_rotate_inverse(q, v):
    """Rotate world vectors v (..., 3) into the frame of quaternions q (..., 4)."""
    xp = namespace(q)
    w, u = q[..., :1], q[..., 1:]
    a = v * (2.0 * w * w - 1.0)
    if xp is np:
        b = np.cross(u, v, axis=-1) * w * 2.0
        c = u * (u * v).sum(-1, keepdims=True) * 2.0
    else:
        b = xp.cross(u, v, dim=-1) * w * 2.0
        c = u * (u * v).sum(-1, keepdim=True) * 2.0
    return a - b + c

