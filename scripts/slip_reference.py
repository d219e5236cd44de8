"""Print the SLIP reference of a task: per-jump distance, apex and flight time over one episode,
and where the CoM is at each touch-down; on the box task the reference lands on the box, as in the env.

    python scripts/slip_reference.py --task x02_jump [--seconds 10]
    python scripts/slip_reference.py --task go2_box_jump
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from legged_srl.utils.cli import ArgumentParser  # noqa: E402
from legged_srl.utils.task_registry import task_registry  # noqa: E402


def main(argv=None):
    parser = ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--task", default="x02_jump", help=f"one of {', '.join(task_registry.names())}")
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args(argv)
    cfg = task_registry.get_cfgs(args.task, parser)[0]
    from legged_srl.slip import SlipFSM
    from legged_srl.slip.fsm import LANDING
    from legged_srl.utils.metrics import ground_height

    fsm = SlipFSM(cfg.slip, 1, tuple(cfg.commands.jump_distance), backend="numpy")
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
            fsm.landing_height = ground_height(fsm.p_f[:, 0] + fsm.command, cfg.terrain)
        fsm.step(dt)
        if int(fsm.state[0]) == LANDING and was != LANDING:
            touchdown = (float(fsm.p_m[0, 0]), float(fsm.p_m[0, 1]))
        if int(fsm.jumps[0]) > j:
            print(f"{j + 1:>4} {command:>12.3f} {float(fsm.last_distance[0]):>13.3f} "
                  f"{float(fsm.last_apex[0]):>9.3f} {float(fsm.last_flight_time[0]):>11.3f} "
                  f"{touchdown[0]:>15.3f}, {touchdown[1]:.3f}")
            command = float(fsm.command[0])
    return 0


if __name__ == "__main__":
    sys.exit(main())
