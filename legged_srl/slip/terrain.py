"""The ground under the reference: flat, or the box-jump scene's box from its front face on.

One implementation of the landing height for the env, sim2sim, the box curriculum's reference
check and ``scripts/slip_reference.py``: a jump lands where the terrain is one commanded distance
ahead of the SLIP's foot.
"""
from ..math import namespace


def ground_height(x, terrain, box_height=None):
    """Ground height (m) under world x ((N,) or (N, k)) for a task's ``terrain`` config: flat 0, or
    the box's height from its front face on; box_height: (N,) per world (the training curriculum's),
    else terrain.box_height."""
    xp = namespace(x)
    if terrain.box_front_x is None:
        return 0 * x
    h = float(terrain.box_height) if box_height is None else box_height.reshape((-1,) + (1,) * (x.ndim - 1))
    return xp.where(x >= float(terrain.box_front_x), 0 * x + h, 0 * x)


def landing_height(gen, terrain, offset_x=0.0, box_height=None):
    """(N,) where the SLIP ``gen``'s current jump lands: the ground one command ahead of its foot;
    offset_x: the robot's CoM minus the SLIP's at reset (the reference runs in its own frame)."""
    return ground_height(gen.p_f[:, 0] + offset_x + gen.command, terrain, box_height)


def on_box(down, feet_x, terrain, rest_height):
    """(N,) every foot down on the box top (box-jump scene), or None on flat ground. A foot whose
    centre is within its rest height (sphere radius) of the front face rests on the edge: not on top."""
    if terrain.box_front_x is None:
        return None
    return (down & (feet_x >= float(terrain.box_front_x) + rest_height)).all(-1)
