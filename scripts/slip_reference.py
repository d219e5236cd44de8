"""Print the SLIP reference of a task: per-jump distance, apex and flight time over one episode,
and where the CoM is at each touch-down; on the box task the reference lands on the box, as in the env,
and for each curriculum level how far its feet pass over the box's front face and land past it.

    python scripts/slip_reference.py --task x02_jump [--seconds 10]
    python scripts/slip_reference.py --task go2_box_jump
"""
import sys

from legged_srl.cli import ArgumentParser, add_cfg_arg, apply_overrides, positive
from legged_srl.envs import task_registry


def main(argv=None):
    parser = ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--task", default="x02_jump", help=f"one of {', '.join(task_registry.names())}")
    parser.add_argument("--seconds", type=positive(float), default=10.0)
    add_cfg_arg(parser)
    args = parser.parse_args(argv)
    cfg, train_cfg = task_registry.get_cfgs(args.task, parser)
    apply_overrides(cfg, train_cfg, args.cfg, parser)
    from legged_srl.slip import SlipFSM
    from legged_srl.slip.fsm import LANDING
    from legged_srl.slip.terrain import landing_height

    try:
        fsm = SlipFSM(cfg.slip, 1, tuple(cfg.commands.jump_distance), backend="numpy")
    except ValueError as e:   # a --cfg the SLIP cannot run (e.g. a command past its reach)
        parser.error(str(e))
    box = cfg.terrain.box_front_x is not None
    dt = cfg.control.control_dt
    print(f"{args.task}: SLIP reference, commands U{tuple(cfg.commands.jump_distance)} m, reach {fsm.max_distance:.3f} m"
          + (f", box {cfg.terrain.box_height} m high from x = {cfg.terrain.box_front_x} m" if box else ""))
    print(f"{'jump':>4} {'command (m)':>12} {'distance (m)':>13} {'apex (m)':>9} {'flight (s)':>11} "
          f"{'touch-down CoM x, z (m)':>24}")
    command, touchdown = float(fsm.command[0]), (float("nan"), float("nan"))
    for _ in range(int(args.seconds / dt)):
        j, was = int(fsm.jumps[0]), int(fsm.state[0])
        if box:   # as the env: the terrain one command ahead of the foot
            fsm.landing_height = landing_height(fsm, cfg.terrain)
        fsm.step(dt)
        if int(fsm.state[0]) == LANDING and was != LANDING:
            touchdown = (float(fsm.p_m[0, 0]), float(fsm.p_m[0, 1]))
        if int(fsm.jumps[0]) > j:
            print(f"{j + 1:>4} {command:>12.3f} {float(fsm.last_distance[0]):>13.3f} "
                  f"{float(fsm.last_apex[0]):>9.3f} {float(fsm.last_flight_time[0]):>11.3f} "
                  f"{touchdown[0]:>15.3f}, {touchdown[1]:.3f}")
            command = float(fsm.command[0])
    if box and cfg.terrain.box_curriculum and cfg.terrain.start_push_stiffness is not None:
        try:
            print_levels(cfg)
        except ValueError as e:   # a --cfg curriculum the SLIP cannot run (no touch-down, no levels)
            parser.error(str(e))
    return 0


def print_levels(cfg):
    """Each curriculum level's first jump from x = 0: the front and rear feet's height over the box
    top where they pass its face in flight, and where they land, from the face on."""
    import numpy as np

    from legged_srl.slip.box import curriculum_crossings

    c, face = curriculum_crossings(cfg), cfg.terrain.box_front_x
    front, rear = c.feet_x >= 0, c.feet_x < 0
    print("\ncurriculum levels: the feet over the face in flight (m over the box top; '-': they do not "
          "pass it in flight) and their touch-down x past the face (m)")
    print(f"{'level':>5} {'box (m)':>8} {'push (N/m)':>11} {'command (m)':>12} {'front over':>11} "
          f"{'rear over':>10} {'front land':>11} {'rear land':>10}")
    fmt = lambda v: f"{v:+.3f}" if np.isfinite(v) else "-"  # noqa: E731
    for i in range(len(c.heights)):
        print(f"{i:>5} {c.heights[i]:>8.3f} {c.k_rows[i, 2]:>11.0f} {c.commands[i]:>12.3f} "
              f"{fmt(np.min(c.clearance[i, front])):>11} {fmt(np.min(c.clearance[i, rear])):>10} "
              f"{np.min(c.touchdown_x[i, front]) - face:>+11.3f} {np.min(c.touchdown_x[i, rear]) - face:>+10.3f}")


if __name__ == "__main__":
    sys.exit(main())
