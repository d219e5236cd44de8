"""Can the robot follow its reference? The SLIP feedforward followed exactly, judged by inverse dynamics.

The trunk is held level and moves with the SLIP mass (the base follows p_m as the feedforward maps
it: feet at their targets, in the base frame); the joints are a_ff. Velocities and accelerations
are central differences over the control step. MuJoCo's inverse dynamics, contacts off, gives the
generalized force that motion needs; its six free-joint rows are what the ground must supply. In
stance that wrench must act within the feet's support polygon (its centre of pressure), the
push's ground impulse must match the SLIP's (the jump the SLIP plans is the one the robot makes),
and the joint torques (the wrench spread over the stance feet by least squares) must stay within
the actuators' limits. In flight nothing can supply a wrench, so any is reported as infeasible.

With ``slip.centroidal`` (the X02's; ``centroidal=`` overrides) the motion is the centroidal mapping
instead (``sim/centroidal.py``): the feet held in the world, soles level, the base's x, z and pitch
solved so that the whole-body CoM moves with the SLIP mass with no angular momentum about it: what the
feedforward's fitted plan approximates. ``play_open_loop`` replays a checked motion on the robot
(contacts on): its joint angles as PD targets plus the inverse dynamics' torques / kp.
"""
from dataclasses import dataclass, field

import numpy as np

from ..slip.fsm import ACCEL, FLIGHT, STATES

COP_INSIDE_MIN = 0.95        # share of stance steps with the centre of pressure in the support polygon
PUSH_IMPULSE_TOL = 0.20      # push impulse (x and z each) within this share of the SLIP's
FLIGHT_FORCE_TOL = 0.10      # in flight: the ground force the motion would need, as a share of m g


@dataclass
class ReferenceCheck:
    task: str
    mass: float
    state: np.ndarray          # (T,) SLIP state of each control step
    force: np.ndarray          # (T, 3) ground force the motion needs, world (N)
    cop_margin: np.ndarray     # (T,) centre of pressure's distance inside the support polygon (m; < 0: outside)
    torque_ratio: np.ndarray   # (T, nu) |joint torque| / limit
    joint_speed: np.ndarray    # (T, nu) |joint velocity| (rad/s)
    angmom: np.ndarray         # (T,) angular momentum about the CoM, pitch axis (N m s)
    slip_impulse: np.ndarray   # (2,) the SLIP's ground impulse over the push (x, z), N s
    robot_impulse: np.ndarray  # (2,) the robot's, same steps
    joint_names: list = field(default_factory=list)
    qpos: np.ndarray = None    # (T, nq) the motion judged, one row per step above
    tau: np.ndarray = None     # (T, nu) the joint torques it needs (actuator order)
    slip_travel: float = 0.0   # the SLIP mass's forward travel over the motion (m)

    @property
    def stance(self):
        return self.state != FLIGHT

    def cop_inside(self):
        return float((self.cop_margin[self.stance] >= 0).mean())

    def impulse_error(self):
        """(x, z) |robot - SLIP| / |SLIP| of the push's ground impulse; an axis whose SLIP impulse is
        under 2 % of the whole (x of a jump in place) is measured against that 2 %."""
        floor = max(0.02 * float(np.linalg.norm(self.slip_impulse)), 1e-9)
        return np.abs(self.robot_impulse - self.slip_impulse) / np.maximum(np.abs(self.slip_impulse), floor)

    def flight_force(self):
        """Largest force the flight needs (share of m g); the steps next to take-off and touch-down,
        whose differences span a stance step, left out."""
        fl = ~self.stance
        fl = fl & np.roll(fl, 1) & np.roll(fl, -1)
        return float(np.abs(self.force[fl]).max() / (self.mass * 9.81)) if fl.any() else 0.0

    def failures(self):
        """One line per criterion the reference misses (empty: feasible)."""
        out = []
        if self.cop_inside() < COP_INSIDE_MIN:
            out.append(f"centre of pressure inside the support polygon in {self.cop_inside():.0%} of the stance "
                       f"steps (needs >= {COP_INSIDE_MIN:.0%})")
        err = self.impulse_error()
        for axis, e, r, s in zip("xz", err, self.robot_impulse, self.slip_impulse):
            if e > PUSH_IMPULSE_TOL:
                out.append(f"push impulse {axis}: the robot needs {r:+.2f} N s, the SLIP's is {s:+.2f} "
                           f"({e:.0%} off, allowed {PUSH_IMPULSE_TOL:.0%})")
        worst = self.torque_ratio.max(0)
        for j in np.flatnonzero(worst > 1.0):
            out.append(f"joint {self.joint_names[j]}: torque {worst[j]:.2f} x its limit")
        if self.flight_force() > FLIGHT_FORCE_TOL:
            out.append(f"flight: the motion needs an external force of {self.flight_force():.2f} m g "
                       f"(allowed {FLIGHT_FORCE_TOL:.2f}): the legs' swing moves the whole-body CoM off its ballistic path")
        return out

    def table(self):
        """Markdown table, one row per SLIP state."""
        head = ("| state | steps | CoP inside | CoP margin min (m) | F_x mean (N) | F_z mean (N) | "
                "torque / limit max | joint speed max (rad/s) | L_y max (N m s) |")
        rows = [head, "|" + "---|" * 9]
        for s in STATES:
            k = self.state == s
            if not k.any():
                continue
            inside = f"{(self.cop_margin[k] >= 0).mean():.2f}" if s != FLIGHT else "n/a"
            margin = f"{self.cop_margin[k].min():+.3f}" if s != FLIGHT else "n/a"
            j = int(self.torque_ratio[k].max(0).argmax())
            rows.append(f"| {s} | {int(k.sum())} | {inside} | {margin} | {self.force[k, 0].mean():+.1f} | "
                        f"{self.force[k, 2].mean():.1f} | {self.torque_ratio[k].max():.2f} ({self.joint_names[j]}) | "
                        f"{self.joint_speed[k].max():.1f} | {np.abs(self.angmom[k]).max():.2f} |")
        return "\n".join(rows)


def _turn(o, a, b):
    """z of (a - o) x (b - o): > 0 for a left turn."""
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _hull(points):
    """Convex hull of 2-D points, counter-clockwise (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.round(points, 9))))
    if len(pts) < 3:
        return np.array(pts)

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and _turn(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out[:-1]
    return np.array(half(pts) + half(pts[::-1]))


def polygon_margin(point, polygon):
    """Signed distance of a 2-D point inside a convex counter-clockwise polygon (< 0: outside);
    a polygon of 2 points is a segment of zero width (its distance, negated)."""
    p = np.asarray(point, float)
    if len(polygon) == 1:
        return -float(np.linalg.norm(p - polygon[0]))
    if len(polygon) == 2:
        a, b = polygon
        t = np.clip(np.dot(p - a, b - a) / max(np.dot(b - a, b - a), 1e-12), 0.0, 1.0)
        return -float(np.linalg.norm(p - (a + t * (b - a))))
    edges = np.roll(polygon, -1, 0) - polygon
    normals = np.stack([edges[:, 1], -edges[:, 0]], -1) / np.linalg.norm(edges, axis=1, keepdims=True)  # outward
    return float(-((p - polygon) * normals).sum(-1).max())


def _footprint(m, d, geom):
    """World (x, y) points of a foot geom's contact patch: a box's bottom corners, else its centre."""
    import mujoco

    c, R = d.geom_xpos[geom], d.geom_xmat[geom].reshape(3, 3)
    if m.geom_type[geom] == mujoco.mjtGeom.mjGEOM_BOX:
        sx, sy, sz = m.geom_size[geom]
        corners = np.array([[x, y, -sz] for x in (-sx, sx) for y in (-sy, sy)])
        return (c + corners @ R.T)[:, :2]
    return c[None, :2]


def check_reference(task, cfg, cycles=1, max_steps=600, centroidal=None):
    """Follow ``task``'s feedforward exactly for ``cycles`` jumps (DR off); a ReferenceCheck.
    ``centroidal`` (default: ``slip.centroidal``): the SLIP's motion mapped with the whole-body CoM on
    the SLIP mass and no angular momentum (module docstring; bipeds), the feedforward of
    ``slip.centroidal`` solved exactly."""
    import mujoco

    from ..sim import load_model
    from ..sim.centroidal import reference_motion
    from ..sim.model import foot_geoms, joint_qpos_adr

    centroidal = bool(cfg.slip.centroidal) if centroidal is None else centroidal
    m = load_model(cfg)
    motion = reference_motion(cfg, m, cycles, max_steps, centroidal)
    qs, states, slip_pos = motion.qpos, motion.state, motion.slip_pos
    d = mujoco.MjData(m)
    _, dadr = joint_qpos_adr(m)
    sites = [m.site(s).id for s in cfg.asset.foot_sites]
    feet = foot_geoms(m, cfg.asset.foot_sites)
    point_feet = all(m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE for g in feet)
    dt = float(cfg.control.control_dt)
    T = len(qs) - 2   # central differences: the inner steps
    qvel = np.zeros((T, m.nv))
    qacc = np.zeros((T, m.nv))
    back, ahead = np.zeros(m.nv), np.zeros(m.nv)
    for k in range(T):
        mujoco.mj_differentiatePos(m, back, dt, qs[k], qs[k + 1])
        mujoco.mj_differentiatePos(m, ahead, dt, qs[k + 1], qs[k + 2])
        qvel[k], qacc[k] = (back + ahead) / 2, (ahead - back) / dt
    slip_acc = (slip_pos[2:] - 2 * slip_pos[1:-1] + slip_pos[:-2]) / dt ** 2

    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)   # the ground is what we solve for
    limit = m.actuator_forcerange[:, 1]
    mass = float(m.body_subtreemass[0])
    state = states[1:-1]
    force, margin, angmom = np.zeros((T, 3)), np.zeros(T), np.zeros(T)
    tau_ratio, taus = np.zeros((T, m.nu)), np.zeros((T, m.nu))
    jac_p, jac_r = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    for k in range(T):
        d.qpos[:], d.qvel[:], d.qacc[:] = qs[k + 1], qvel[k], qacc[k]
        mujoco.mj_inverse(m, d)
        mujoco.mj_subtreeVel(m, d)
        angmom[k] = d.subtree_angmom[1][1]
        f = d.qfrc_inverse.copy()
        base = d.qpos[0:3]
        force[k] = f[0:3]
        torque = d.xmat[1].reshape(3, 3) @ f[3:6]   # the free joint's moment is in the base frame
        if state[k] == FLIGHT:
            taus[k] = f[dadr]
            tau_ratio[k] = np.abs(f[dadr]) / limit
            margin[k] = np.nan
            continue
        # the centre of pressure on the plane of the stance feet
        h = float(np.mean([d.site_xpos[s][2] for s in sites])) - (0.0 if not point_feet else float(m.geom_size[feet[0], 0]))
        fz = f[2]
        if fz <= 1e-6:
            margin[k] = -np.inf   # the ground would have to pull
        else:
            cop = np.array([base[0] + ((h - base[2]) * f[0] - torque[1]) / fz,
                            base[1] + (torque[0] + (h - base[2]) * f[1]) / fz])
            poly = _hull(np.concatenate([_footprint(m, d, g) for g in feet]))
            margin[k] = polygon_margin(cop, poly)
        # the wrench spread over the stance feet (least squares): forces at the feet, moments on soles
        cols = []
        for s in sites:
            mujoco.mj_jacSite(m, d, jac_p, jac_r, s)
            cols.append(jac_p.copy())
            if not point_feet:
                cols.append(jac_r.copy())
        J = np.concatenate(cols)                     # (3 or 6 per foot, nv)
        lam = np.linalg.lstsq(J[:, :6].T, f[:6], rcond=None)[0]
        taus[k] = f[dadr] - (J.T @ lam)[dadr]
        tau_ratio[k] = np.abs(taus[k]) / limit
    push = state == ACCEL
    robot_impulse = force[push][:, [0, 2]].sum(0) * dt
    slip_impulse = (float(cfg.slip.mass) * (slip_acc[push] + np.array([0.0, 9.81]))).sum(0) * dt
    return ReferenceCheck(task, mass, state, force, margin, tau_ratio, np.abs(qvel[:, dadr]), angmom,
                          slip_impulse, robot_impulse, list(cfg.asset.joint_names), qs[1:-1], taus,
                          float(slip_pos[-1, 0] - slip_pos[0, 0]))


def play_open_loop(cfg, check, hold_s=1.0):
    """Replay ``check``'s motion on the robot (plain MuJoCo, contacts on, DR off): PD targets its joint
    angles plus the torques it needs / kp, then its last pose held ``hold_s``. Returns (steps
    survived, total steps, forward travel of the CoM (m), largest |pitch| (deg)); it falls at the
    first |pitch| or |roll| over the termination limits."""
    import mujoco

    from ..math import quat_to_rpy
    from ..sim import load_model
    from ..sim.model import joint_qpos_adr

    m = load_model(cfg)
    d = mujoco.MjData(m)
    qadr, _ = joint_qpos_adr(m)
    kp = m.actuator_gainprm[:, 0]
    dt = float(cfg.control.control_dt)
    decimation = int(round(dt / m.opt.timestep))
    targets = check.qpos[:, qadr] + check.tau / kp
    hold = int(round(hold_s / dt))
    targets = np.concatenate([targets, np.repeat(targets[-1:], hold, 0)])
    d.qpos[:] = check.qpos[0]
    mujoco.mj_forward(m, d)
    for _ in range(int(round(0.4 / m.opt.timestep))):   # settle on the ground at the first pose
        d.ctrl[:] = targets[0]
        mujoco.mj_step(m, d)
    x0, worst = float(d.subtree_com[1][0]), 0.0
    lim_p, lim_r = np.radians(cfg.termination.max_pitch_deg), np.radians(cfg.termination.max_roll_deg)
    for k, target in enumerate(targets):
        d.ctrl[:] = target
        for _ in range(decimation):
            mujoco.mj_step(m, d)
        roll, pitch, _ = quat_to_rpy(d.qpos[3:7][None])
        worst = max(worst, float(np.degrees(abs(pitch[0]))))
        if abs(pitch[0]) > lim_p or abs(roll[0]) > lim_r:
            return k + 1, len(targets), float(d.subtree_com[1][0]) - x0, worst
    return len(targets), len(targets), float(d.subtree_com[1][0]) - x0, worst
