"""Print the SLIP reference of a task: per-jump distance, apex and flight time over one episode.

    python scripts/slip_reference.py --task x02_jump [--seconds 10]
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

    fsm = SlipFSM(cfg.slip, 1, tuple(cfg.commands.jump_distance), backend="numpy")
    dt = cfg.control.control_dt
    print(f"{args.task}: SLIP reference, commands U{tuple(cfg.commands.jump_distance)} m, reach {fsm.max_distance:.3f} m")
    print(f"{'jump':>4} {'command (m)':>12} {'distance (m)':>13} {'apex (m)':>9} {'flight (s)':>11}")
    command = float(fsm.command[0])
    for _ in range(int(args.seconds / dt)):
        j = int(fsm.jumps[0])
        fsm.step(dt)
        if int(fsm.jumps[0]) > j:
            print(f"{j + 1:>4} {command:>12.3f} {float(fsm.last_distance[0]):>13.3f} "
                  f"{float(fsm.last_apex[0]):>9.3f} {float(fsm.last_flight_time[0]):>11.3f}")
            command = float(fsm.command[0])
    return 0


if __name__ == "__main__":
    sys.exit(main())
