"""Is the SLIP reference dynamically feasible for the robot? Exit 1 where it is not.

    python scripts/reference_check.py --task x02_jump
    python scripts/reference_check.py --task go2_box_jump --cycles 1

The feedforward a_ff followed exactly (trunk level, moving with the SLIP mass, DR off), MuJoCo
inverse dynamics at every control step: the ground wrench the motion needs, its centre of pressure
against the stance feet's support polygon, the push's ground impulse against the SLIP's, the joint
torques against their limits, the joints' speeds and the angular momentum about the CoM. One table
row per SLIP state. Feasible: the centre of pressure inside the polygon in >= 95 % of the stance
steps, the push impulse (x and z) within 20 % of the SLIP's, every torque within its limit, no
external force needed in flight (legged_srl/eval/reference.py). Then the motion replayed on the
robot open loop (contacts on: joint targets plus the torques it needs / kp, the last pose held 1 s):
how far it travels and whether it stays up.

A biped task with ``slip.centroidal`` (the X02's) is judged as its feedforward maps the SLIP: the
whole-body CoM on the SLIP mass, the angular momentum about it held at 0 by the trunk's pitch, the
feet fixed in the world (``--cfg slip.centroidal=false``: the trunk level).
"""
import sys

from legged_srl.cli import ArgumentParser, add_cfg_arg, apply_overrides, positive
from legged_srl.envs import task_registry


def main(argv=None):
    parser = ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--task", default="x02_jump", help=f"one of {', '.join(task_registry.names())}")
    parser.add_argument("--cycles", type=positive(int), default=1, help="jumps to follow")
    add_cfg_arg(parser)
    args = parser.parse_args(argv)
    cfg, train_cfg = task_registry.get_cfgs(args.task, parser)
    apply_overrides(cfg, train_cfg, args.cfg, parser)
    from legged_srl.eval.reference import check_reference, play_open_loop

    try:
        check = check_reference(args.task, cfg, cycles=args.cycles)
    except ValueError as e:
        parser.error(str(e))
    how = "CoM on the SLIP mass, no angular momentum" if cfg.slip.centroidal else "trunk level"
    print(f"{args.task}: the reference followed exactly ({how}), inverse dynamics at {cfg.control.control_dt} s, "
          f"mass {check.mass:.1f} kg")
    print(check.table())
    ix, iz = check.impulse_error()
    print(f"push (state 1) ground impulse: robot x {check.robot_impulse[0]:+.2f} z {check.robot_impulse[1]:.2f} N s, "
          f"SLIP x {check.slip_impulse[0]:+.2f} z {check.slip_impulse[1]:.2f} N s ({ix:.0%} / {iz:.0%} off)")
    print(f"centre of pressure inside the support polygon: {check.cop_inside():.0%} of the stance steps; "
          f"flight force {check.flight_force():.2f} m g")
    steps, total, travel, pitch = play_open_loop(cfg, check)
    print(f"replayed open loop: {'stays up' if steps == total else f'falls at step {steps} of {total}'}, "
          f"CoM travel {travel:+.3f} m (SLIP {check.slip_travel:+.3f} m), largest pitch {pitch:.1f} deg")
    failures = check.failures()
    for line in failures:
        print(f"infeasible: {line}")
    print("feasible" if not failures else f"{len(failures)} criteria missed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
