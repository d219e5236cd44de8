"""The box-jump curriculum's SLIP references, and where their feet pass the box's front face.

Each level of the curriculum (``terrain.box_curriculum``) has its own SLIP: the push stiffness and
the lean interpolated from a long flat jump (``terrain.start_push_stiffness``,
``terrain.start_distance``) to the task's SLIP and command at the full box. The SLIP is a pronk: every
real foot copies the virtual foot's motion at its own offset, so the front feet leave the ground
ahead of the CoM and must rise past the box top before they reach its face, and one jump must carry
the rear feet past the face. ``face_crossing`` measures both for each level, so a scene (face
distance, tuck, SLIP) that makes the reference itself trip on the box is seen before any training.
"""
from typing import NamedTuple

import numpy as np

from .fsm import ACCEL, FLIGHT, SlipFSM
from .terrain import landing_height


def level_heights(terrain, levels):
    """The box height of each of ``levels`` curriculum levels, flush (0) to ``terrain.box_height``;
    one level: the full box."""
    if levels < 1:
        raise ValueError(f"terrain.box_levels must be >= 1, got {levels}")
    full = float(terrain.box_height)
    return np.linspace(0.0, full, levels) if levels > 1 else np.full(1, full)


def reference_levels(gen, terrain, levels, control_dt):
    """The SLIP of each of ``levels`` curriculum levels for the SlipFSM ``gen`` (the task's SLIP and
    command at the top level): push stiffness and lean interpolated from the start SLIP to it; each
    level's command is its SLIP's simulated flat-ground distance, so the landing-height lookup one
    command ahead stays right. -> numpy (stiffness rows (L, 6), leans (L,), distances (L,))."""
    top = levels - 1
    k_top = np.asarray(gen.k, dtype=np.float64)
    k_start = k_top.copy()
    k_start[ACCEL + 1] = float(terrain.start_push_stiffness)
    lean_s, dist_s, _ = SlipFSM.calibrate(dict(gen.params, stiffness=list(k_start)))
    lean0 = float(np.interp(float(terrain.start_distance), dist_s, lean_s))
    lean1 = float(np.interp(gen.distance_range[1], gen.calib_distance, gen.calib_lean))
    f = np.arange(levels) / top
    k_rows = np.tile(k_start, (levels, 1))
    k_rows[:, ACCEL + 1] = k_start[ACCEL + 1] + f * (k_top[ACCEL + 1] - k_start[ACCEL + 1])
    leans = lean0 + f * (lean1 - lean0)
    dists, _ = SlipFSM.one_jump(gen.params, leans, k_env=k_rows, control_dt=control_dt)
    return k_rows, leans, dists


def face_crossing(params, k_rows, leans, commands, heights, terrain, feet_x, control_dt, horizon_s=3.0):
    """One reference jump per level (numpy), from the virtual foot at x = 0 (the robot's CoM at reset)
    onto a box of ``heights`` (L,), landing where the terrain is one command ahead, as in the env.
    For every real foot at ``feet_x`` (legs,) from the virtual foot (the stand pose's foot offsets):
    its height over the box top where it passes the front face in flight (nan where it does not pass
    it in flight: it lands before the face, or starts past it) and its x at the touch-down.
    -> (clearance (L, legs), touchdown_x (L, legs))."""
    n, feet_x, commands = len(leans), np.asarray(feet_x, dtype=np.float64), np.asarray(commands)
    fsm = SlipFSM(params, n, backend="numpy", fixed_lean=np.asarray(leans, dtype=np.float64))
    fsm.k_env = np.asarray(k_rows, dtype=np.float64)
    fsm.command = commands.astype(np.float64)   # each level's own (resampled only after a whole jump)
    heights, face = np.asarray(heights, dtype=np.float64), float(terrain.box_front_x)
    clearance = np.full((n, len(feet_x)), np.inf)
    touchdown = np.full((n, len(feet_x)), np.nan)
    for _ in range(int(horizon_s / control_dt)):
        was_flight, before = fsm.state == FLIGHT, fsm.p_f.copy()
        fsm.landing_height = landing_height(fsm, terrain, box_height=heights)
        fsm.step(control_dt)
        x0, x1 = before[:, :1] + feet_x, fsm.p_f[:, :1] + feet_x   # (L, legs)
        flying = (was_flight | (fsm.state == FLIGHT))[:, None]
        passes = flying & (x0 < face) & (x1 >= face)
        z = before[:, 1:] + (face - x0) / np.maximum(x1 - x0, 1e-9) * (fsm.p_f[:, 1:] - before[:, 1:])
        clearance = np.where(passes, np.minimum(clearance, z - heights[:, None]), clearance)
        landed = (was_flight & (fsm.state != FLIGHT))[:, None] & np.isnan(touchdown)
        touchdown = np.where(landed, x1, touchdown)
        if not np.isnan(touchdown).any():
            break
    if np.isnan(touchdown).any():
        raise ValueError(f"slip: no touch-down within {horizon_s} s at levels {np.where(np.isnan(touchdown[:, 0]))[0]}")
    return np.where(np.isinf(clearance), np.nan, clearance), touchdown


class Crossings(NamedTuple):
    """Each curriculum level's SLIP and how its first jump passes the box's face (``curriculum_crossings``)."""
    k_rows: np.ndarray      # (L, 6) stiffness per state
    commands: np.ndarray    # (L,) m
    heights: np.ndarray     # (L,) box height, m
    feet_x: np.ndarray      # (legs,) each real foot's x offset from the virtual foot, m
    clearance: np.ndarray   # (L, legs) m over the box top at the face; nan: not passed in flight
    touchdown_x: np.ndarray  # (L, legs) m


def curriculum_crossings(cfg):
    """``face_crossing`` of every level of a box task config's curriculum, the real feet at the
    stand pose's offsets (the feedforward's nominal feet)."""
    from .feedforward import default_angles, legs

    t, dt = cfg.terrain, cfg.control.control_dt
    gen = SlipFSM(cfg.slip, 1, tuple(cfg.commands.jump_distance), backend="numpy")
    levels = int(t.box_levels)
    heights = level_heights(t, levels)
    k_rows, leans, dists = reference_levels(gen, t, levels, dt)
    feet_x = legs(cfg.ik, cfg.asset.joint_names, default_angles(cfg))[1][:, 0]
    clearance, touchdown = face_crossing(gen.params, k_rows, leans, dists, heights, t, feet_x, dt)
    return Crossings(k_rows, dists, heights, feet_x, clearance, touchdown)
