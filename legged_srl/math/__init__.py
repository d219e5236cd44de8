"""The leaf everything may use: one array API over numpy and torch, and rotations written in it."""
from .arrays import Arrays, namespace
from .rotations import quat_rotate_inverse, quat_to_rpy

__all__ = ["Arrays", "namespace", "quat_rotate_inverse", "quat_to_rpy"]
