"""Loading a task's MJCF and reading the robot facts (gains, limits, names) off it.

The model is the one source of joint names and order, PD gains, torque limits and joint ranges;
everything downstream (the env, the ONNX metadata, the deploy runtime) reads them from here."""
import copy
import os

import mujoco
import numpy as np

from .. import ROBOTS_DIR
from ..slip.feedforward import default_angles

JOINT_SUFFIXES = ("", "_joint")   # the task's joint J is a model's joint named J or J_joint


def load_model(cfg, scene=None):
    """MjModel of a task config's scene, its actuator order checked against ``asset.joint_names``."""
    path = os.path.join(ROBOTS_DIR, scene or cfg.asset.scene)
    if not os.path.isfile(path):
        scenes = sorted(os.path.relpath(os.path.join(d, f), ROBOTS_DIR) for d, _, fs in os.walk(ROBOTS_DIR)
                        for f in fs if f.startswith("scene") and f.endswith(".xml"))
        raise ValueError(f"asset.scene: no MJCF at {path}; the scenes here: {', '.join(scenes)}")
    if not float(cfg.sim.dt) > 0:
        raise ValueError(f"sim.dt must be > 0 s, got {cfg.sim.dt}")
    model = _prepared(mujoco.MjModel.from_xml_path(path), cfg)
    names = [model.actuator(i).name for i in range(model.nu)]
    if names != list(cfg.asset.joint_names):
        raise ValueError(f"{path}: actuators {names} do not match asset.joint_names {list(cfg.asset.joint_names)}")
    for i in range(model.nu):
        j = model.actuator_trnid[i, 0]
        if model.joint(j).name not in [names[i] + suffix for suffix in JOINT_SUFFIXES]:
            raise ValueError(f"{path}: actuator {names[i]} drives joint {model.joint(j).name}")
    return model


def joint_qpos_adr(model):
    """qpos / qvel addresses of the actuated joints, in actuator order."""
    jids = model.actuator_trnid[:, 0]
    return model.jnt_qposadr[jids].copy(), model.jnt_dofadr[jids].copy()


def default_qpos(model, cfg):
    """qpos of the default standing pose: base at ``init_state.base_height``, level, joints at default."""
    q = model.qpos0.copy()
    q[0:3] = [0.0, 0.0, float(cfg.init_state.base_height)]
    q[3:7] = [1.0, 0.0, 0.0, 0.0]
    qadr, _ = joint_qpos_adr(model)
    q[qadr] = default_angles(cfg)
    return q


def model_facts(model, cfg):
    """The robot facts a policy bundle carries: names, default angles, gains, limits."""
    jids = model.actuator_trnid[:, 0]
    return {
        "joint_names": list(cfg.asset.joint_names),
        "default_joint_pos": default_angles(cfg).tolist(),
        "kp": model.actuator_gainprm[:, 0].tolist(),
        "kd": (-model.actuator_biasprm[:, 2]).tolist(),
        "torque_limit": model.actuator_forcerange[:, 1].tolist(),
        "joint_lower": model.jnt_range[jids, 0].tolist(),
        "joint_upper": model.jnt_range[jids, 1].tolist(),
        "total_mass": float(model.body_subtreemass[1]),
    }


def com_shift(model, cfg, span=(0.08, 0.1)):
    """(2, 2) A: how far the whole-body CoM moves in the base frame (x, z) per metre of the
    feedforward's leg deviation, dCoM = A dev, least squares over dev_x in +-span[0] and dev_z in
    +-span[1] (m, the SLIP's lean, compression and push) with the trunk level."""
    from ..slip.feedforward import make_feedforward

    ff = make_feedforward(cfg, 1, backend="numpy", kp=model.actuator_gainprm[:, 0])   # its legs' IK only
    grid = np.array([(x, z) for x in np.linspace(-span[0], span[0], 5) for z in np.linspace(-span[1], span[1], 5)])
    qadr, _ = joint_qpos_adr(model)
    data = mujoco.MjData(model)
    com = []
    for q in ff.joint_angles(ff.legs_at(np.concatenate([np.zeros((1, 2)), grid]))):
        data.qpos[:] = default_qpos(model, cfg)
        data.qpos[0:3] = 0.0
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        com.append(data.subtree_com[1][[0, 2]].copy())
    com = np.array(com)
    return np.linalg.lstsq(grid, com[1:] - com[0], rcond=None)[0].T


def model_feedforward(cfg, model, num_envs, backend="torch", device=None, seed=0, kp=None):
    """``make_feedforward`` with what it takes from the MjModel: its com_shift and, for a SLIP
    feedforward with ``slip.centroidal``, its fitted centroidal map (the env, the checks, the benchmark)."""
    from ..slip.feedforward import make_feedforward
    from .centroidal import fit_centroidal_map

    cmap = fit_centroidal_map(cfg, model) if cfg.slip.centroidal and cfg.control.feedforward == "slip" else None
    return make_feedforward(cfg, num_envs, backend=backend, device=device, seed=seed, com_shift=com_shift(model, cfg),
                            kp=model.actuator_gainprm[:, 0] if kp is None else kp, centroidal_map=cmap)


def nominal_tracking_error(cfg, model, window, physics_dt=0.001):
    """(n_joints,) each joint's mean q - target over the ``window`` (start, end) control steps of the
    controller alone (no policy) on ``model`` with its PD as it is, DR off, one robot from the default
    pose: what ``slip.offsets.JointOffsets`` reads as no offset (the estimator itself reads it here)."""
    from ..math import Arrays, quat_rotate_inverse, quat_to_rpy
    from ..slip.offsets import JointOffsets

    dt = float(cfg.control.control_dt)
    m = copy.copy(model)
    m.opt.timestep = physics_dt
    d = mujoco.MjData(m)
    d.qpos[:] = default_qpos(m, cfg)
    mujoco.mj_forward(m, d)
    qadr, _ = joint_qpos_adr(m)
    facts = model_facts(m, cfg)
    lower, upper = np.asarray(facts["joint_lower"]), np.asarray(facts["joint_upper"])
    ff = model_feedforward(cfg, m, 1, backend="numpy", kp=facts["kp"])
    ff.gen.reset(np.array([0]), foot_x=d.sensor("com_pos").data[:1].copy(), ground_height=0.0)
    est = JointOffsets(Arrays("numpy"), 1, window, np.zeros(m.nu))
    for k in range(est.end + 1):   # the read at step end is the window's mean
        quat = d.qpos[None, 3:7].copy()
        if hasattr(ff.gen, "robot_vx"):
            ff.gen.robot_vx = quat_rotate_inverse(quat, d.qvel[None, 0:3].copy())[:, 0]
        roll, pitch, _ = quat_to_rpy(quat)
        ff.attitude = np.stack([roll, pitch], -1)
        _, a_ff = ff.step(dt)
        a_ff = a_ff if cfg.control.feedforward != "none" else np.asarray(facts["default_joint_pos"])[None]
        d.ctrl[:] = est.correct(np.array([float(k)]), d.qpos[None, qadr], np.clip(a_ff, lower, upper), lower, upper)[0]
        for _ in range(int(round(dt / physics_dt))):
            mujoco.mj_step(m, d)
    return est.offset[0]


def set_pd_gains(model, facts):
    """Write kp, kd and torque limits (``model_facts`` layout, matched by joint name) into the
    position actuators: a policy runs with the PD it was trained with, whatever the MJCF says now."""
    for i, name in enumerate(facts["joint_names"]):
        a = model.actuator(name).id
        kp, kd, tau = float(facts["kp"][i]), float(facts["kd"][i]), float(facts["torque_limit"][i])
        model.actuator_gainprm[a, 0] = kp
        model.actuator_biasprm[a, 1:3] = (-kp, -kd)
        model.actuator_forcerange[a] = (-tau, tau)


def foot_geoms(model, foot_sites):
    """Per foot site: its collision geom, the colliding geom of its body nearest the site (the foot,
    not another geom of the body: a calf's)."""
    sites = [model.site(i).name for i in range(model.nsite)]
    missing = [name for name in foot_sites if name not in sites]
    if missing:
        raise ValueError(f"asset.foot_sites {missing} are not sites of the model; its sites: {sites}")
    out = []
    for name in foot_sites:
        body = model.site_bodyid[model.site(name).id]
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body and model.geom_conaffinity[g]]
        if not geoms:
            raise ValueError(f"foot site {name!r}: its body has no colliding geom")
        site_pos = model.site_pos[model.site(name).id]
        out.append(min(geoms, key=lambda g: float(np.linalg.norm(model.geom_pos[g] - site_pos))))
    return out


def foot_contact_heights(model, foot_sites):
    """Per foot site: its height above the ground when the foot rests on it (sphere radius, or 0
    for a sole site)."""
    return np.array([float(model.geom_size[g, 0]) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE else 0.0
                     for g in foot_geoms(model, foot_sites)])


def load_user_model(path, cfg):
    """Another MJCF of the task's robot (a user's own description, robot or scene file), rebuilt to
    what sim2sim runs; ValueError (one line) for what does not match. Joints by name
    (``JOINT_SUFFIXES``); the model's actuators replaced by position actuators named as the task's
    joints, in its order (their gains come from the bundle: ``set_pd_gains``); a foot site where the
    model lacks one, at the lowest colliding geom below the leg's last IK joint at the default pose
    (a sphere's centre, another geom's bottom); an IMU site at the base origin where there is none;
    the task's sensors in place of the model's; a floor plane where there is none."""
    where = f"--model {path}"
    if not os.path.isfile(path):
        raise ValueError(f"{where}: no such file")
    try:
        spec = mujoco.MjSpec.from_file(path)
    except Exception as e:  # noqa: BLE001  (any parse error means a file MuJoCo cannot load)
        raise ValueError(f"{where}: MuJoCo cannot load it ({str(e).splitlines()[0][:160]})")
    joints = {j.name for j in spec.joints}
    match = {n: next((n + s for s in JOINT_SUFFIXES if n + s in joints), None) for n in cfg.asset.joint_names}
    missing = [n for n, j in match.items() if j is None]
    if missing:
        raise ValueError(f"{where}: no joint named J or J_joint for {missing}; its joints: {sorted(joints)}")
    base = spec.body(cfg.asset.base_body)
    if base is None:
        raise ValueError(f"{where}: no body {cfg.asset.base_body!r} (asset.base_body); its bodies: "
                         f"{[b.name for b in spec.bodies if b.name]}")
    for element in list(spec.actuators) + list(spec.sensors):
        spec.delete(element)
    for name in cfg.asset.joint_names:
        a = spec.add_actuator(name=name, target=match[name], trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_position(kp=1.0, kv=0.0)
        a.forcelimited, a.forcerange = mujoco.mjtLimited.mjLIMITED_TRUE, [-1.0, 1.0]
    sites = {s.name for s in spec.sites}
    if "imu" not in sites:
        base.add_site(name="imu")
    if not any(g.type == mujoco.mjtGeom.mjGEOM_PLANE for g in spec.worldbody.geoms):
        spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05])
    if any(f not in sites for f in cfg.asset.foot_sites):
        _add_foot_sites(spec, cfg, match, sites)
    s = mujoco.mjtSensor
    for name, kind, objtype, obj in [("imu_quat", s.mjSENS_FRAMEQUAT, "site", "imu"), ("imu_gyro", s.mjSENS_GYRO, "site", "imu"),
                                     ("imu_linvel", s.mjSENS_VELOCIMETER, "site", "imu"),
                                     ("com_pos", s.mjSENS_SUBTREECOM, "body", cfg.asset.base_body),
                                     ("com_vel", s.mjSENS_SUBTREELINVEL, "body", cfg.asset.base_body)] + \
            [(f"{f}_pos", s.mjSENS_FRAMEPOS, "site", f) for f in cfg.asset.foot_sites]:
        spec.add_sensor(name=name, type=kind, objtype=getattr(mujoco.mjtObj, f"mjOBJ_{objtype.upper()}"), objname=obj)
    return _prepared(spec.compile(), cfg)


def _add_foot_sites(spec, cfg, match, sites):
    m = _prepared(spec.compile(), cfg)
    d = mujoco.MjData(m)
    d.qpos[:] = default_qpos(m, cfg)
    mujoco.mj_forward(m, d)
    for leg, foot in zip(cfg.ik.joints, cfg.asset.foot_sites):
        if foot in sites:
            continue
        top = m.jnt_bodyid[m.joint(match[leg[-1]]).id]
        below = [b for b in range(m.nbody) if b == top or top in ancestors(m, b)]
        geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] in below and (m.geom_contype[g] or m.geom_conaffinity[g])]
        if not geoms:
            raise ValueError(f"--model: no colliding geom below joint {match[leg[-1]]} for the foot site {foot!r}")
        g = min(geoms, key=lambda g: d.geom_xpos[g][2])
        pos = m.geom_pos[g].copy()
        if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_SPHERE:   # a sole: the site on its bottom
            pos[2] -= float(m.geom_size[g, 2])
        spec.body(m.body(m.geom_bodyid[g]).name).add_site(name=foot, pos=pos)


def ancestors(m, b):
    """The bodies above body b, its parent first, up to the world (0)."""
    out = []
    while b:
        b = int(m.body_parentid[b])
        out.append(b)
    return out


def _prepared(model, cfg):
    """The task's physics step, and the base's inertial frame computed in full: its CoM is randomized
    (body_ipos), which native MuJoCo skips for a body compiled with its CoM at its origin
    (body_sameframe, the X02 pelvis) and MuJoCo Warp never does."""
    model.opt.timestep = float(cfg.sim.dt)
    model.body_sameframe[model.body(cfg.asset.base_body).id] = mujoco.mjtSameFrame.mjSAMEFRAME_NONE
    return model
