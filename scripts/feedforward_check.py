"""The SLIP feedforward alone on the robot (k_b = 0, no policy): what the first push does.

    python scripts/feedforward_check.py --task go2_jump

Plain MuJoCo at the training step, DR off, the joint PD tracking a_ff from the SLIP FSM + IK. Every
4 control steps: the SLIP state, the ground force on the robot (world x, z), its moment about the
CoM (y), the CoM velocity next to the SLIP's, the trunk's pitch rate and the largest PD error.
Then the push phase (state 1) summed: the impulses the ground gave and what the SLIP's take-off
needs. A robot that follows its reference gets a forward impulse near the SLIP's and little moment.
"""
import sys

from legged_srl.cli import ArgumentParser, add_cfg_arg, apply_overrides, positive
from legged_srl.envs import task_registry


def main(argv=None):
    parser = ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--task", default="go2_jump", help=f"one of {', '.join(task_registry.names())}")
    parser.add_argument("--steps", type=positive(int), default=110, help="control steps (the first jump: ~100)")
    add_cfg_arg(parser)
    args = parser.parse_args(argv)
    cfg, train_cfg = task_registry.get_cfgs(args.task, parser)
    apply_overrides(cfg, train_cfg, args.cfg, parser)
    import mujoco
    import numpy as np

    from legged_srl.math import quat_to_rpy
    from legged_srl.sim import default_qpos, load_model
    from legged_srl.sim.model import joint_qpos_adr, model_feedforward
    from legged_srl.slip.fsm import ACCEL

    try:
        m = load_model(cfg)
        ff = model_feedforward(cfg, m, 1, backend="numpy")
    except ValueError as e:   # a --cfg the model or the SLIP cannot run (e.g. a command past its reach)
        parser.error(str(e))
    d = mujoco.MjData(m)
    d.qpos[:] = default_qpos(m, cfg)
    mujoco.mj_forward(m, d)
    ff.gen.reset(None, foot_x=np.array([d.subtree_com[0][0]]), ground_height=0.0)
    qadr, _ = joint_qpos_adr(m)
    dt = cfg.control.control_dt
    decimation = int(round(dt / m.opt.timestep))
    mass = float(m.body_subtreemass[0])
    f6, push, push_vx = np.zeros(6), np.zeros(3), 0.0
    x0, slip_x0 = float(d.subtree_com[0][0]), float(ff.gen.targets().com_pos[0, 0])
    print(f"{args.task}: SLIP feedforward alone, plain MuJoCo at {m.opt.timestep} s, DR off, mass {mass:.1f} kg")
    print(f"{'step':>4} {'state':>5} {'F_x (N)':>8} {'F_z (N)':>8} {'M_y (Nm)':>9} {'v_x robot/SLIP':>15} "
          f"{'v_z robot/SLIP':>15} {'pitch rate':>10} {'PD err (rad)':>12}")
    for k in range(args.steps):
        t, a_ff = ff.step(dt)
        d.ctrl[:] = a_ff[0]
        force, moment = np.zeros(3), np.zeros(3)
        for _ in range(decimation):
            mujoco.mj_step(m, d)
            for i in range(d.ncon):
                c = d.contact[i]
                mujoco.mj_contactForce(m, d, i, f6)
                fw = c.frame.reshape(3, 3).T @ f6[:3]   # contact frame (normal, tangents) -> world
                force += fw / decimation
                moment += np.cross(c.pos - d.subtree_com[0], fw) / decimation
        state = int(t.state[0])
        if state == ACCEL:
            push += np.array([force[0], moment[1], force[2]]) * dt
            push_vx = float(t.com_vel[0, 0])
        if k % 4 == 0:
            v, err = d.subtree_linvel[0], np.abs(a_ff[0] - d.qpos[qadr]).max()
            print(f"{k:>4} {state:>5} {force[0]:>8.1f} {force[2]:>8.1f} {moment[1]:>9.2f} "
                  f"{v[0]:>+7.2f}/{t.com_vel[0, 0]:<+7.2f} {v[2]:>+7.2f}/{t.com_vel[0, 1]:<+7.2f} {d.qvel[4]:>10.2f} {err:>12.2f}")
    print(f"push (state 1): ground impulse x {push[0]:+.2f} N s (the SLIP's take-off v_x {push_vx:+.2f} m/s needs "
          f"{mass * push_vx:+.2f}), z {push[2]:.2f} N s, moment about the CoM {push[1]:+.3f} N m s")
    print(f"after {args.steps} steps: CoM moved {d.subtree_com[0][0] - x0:+.3f} m forward (the SLIP's "
          f"{float(t.com_pos[0, 0]) - slip_x0:+.3f} m), CoM height {d.subtree_com[0][2]:.3f} m, "
          f"trunk pitch {float(np.degrees(quat_to_rpy(d.qpos[3:7])[1])):+.1f} deg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
