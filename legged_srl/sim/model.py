"""Loading a task's MJCF and reading the robot facts (gains, limits, names) off it.

The model is the one source of joint names and order, PD gains, torque limits and joint ranges;
everything downstream (the env, the ONNX metadata, the deploy runtime) reads them from here."""
import os

import mujoco
import numpy as np

from .. import ROBOTS_DIR


def load_model(cfg, scene=None):
    """MjModel of a task config's scene, its actuator order checked against ``asset.joint_names``."""
    path = os.path.join(ROBOTS_DIR, scene or cfg.asset.scene)
    if not os.path.isfile(path):
        scenes = sorted(os.path.relpath(os.path.join(d, f), ROBOTS_DIR) for d, _, fs in os.walk(ROBOTS_DIR)
                        for f in fs if f.startswith("scene") and f.endswith(".xml"))
        raise ValueError(f"asset.scene: no MJCF at {path}; the scenes here: {', '.join(scenes)}")
    if not float(cfg.sim.dt) > 0:
        raise ValueError(f"sim.dt must be > 0 s, got {cfg.sim.dt}")
    model = mujoco.MjModel.from_xml_path(path)
    model.opt.timestep = float(cfg.sim.dt)
    names = [model.actuator(i).name for i in range(model.nu)]
    if names != list(cfg.asset.joint_names):
        raise ValueError(f"{path}: actuators {names} do not match asset.joint_names {list(cfg.asset.joint_names)}")
    for i in range(model.nu):
        j = model.actuator_trnid[i, 0]
        if model.joint(j).name != names[i] and model.joint(j).name != names[i] + "_joint":
            raise ValueError(f"{path}: actuator {names[i]} drives joint {model.joint(j).name}")
    # The base's CoM is randomized at run time (body_ipos; domain_rand.com_offset_m). Native MuJoCo
    # skips body_ipos for a body compiled with its CoM at the body origin (body_sameframe, the X02
    # pelvis), MuJoCo Warp never does: the base's inertial frame is computed in full on both.
    base = model.body(cfg.asset.base_body).id
    model.body_sameframe[base] = mujoco.mjtSameFrame.mjSAMEFRAME_NONE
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
    for i, name in enumerate(cfg.asset.joint_names):
        q[qadr[i]] = cfg.init_state.default_joint_angles.get(name, 0.0)
    return q


def model_facts(model, cfg):
    """The robot facts a policy bundle carries: names, default angles, gains, limits."""
    jids = model.actuator_trnid[:, 0]
    return {
        "joint_names": list(cfg.asset.joint_names),
        "default_joint_pos": [float(cfg.init_state.default_joint_angles.get(n, 0.0)) for n in cfg.asset.joint_names],
        "kp": model.actuator_gainprm[:, 0].tolist(),
        "kd": (-model.actuator_biasprm[:, 2]).tolist(),
        "torque_limit": model.actuator_forcerange[:, 1].tolist(),
        "joint_lower": model.jnt_range[jids, 0].tolist(),
        "joint_upper": model.jnt_range[jids, 1].tolist(),
        "total_mass": float(model.body_subtreemass[1]),
    }


def set_pd_gains(model, facts):
    """Write kp, kd and torque limits (``model_facts`` layout, matched by joint name) into the
    position actuators: a policy runs with the PD it was trained with, whatever the MJCF says now."""
    for i, name in enumerate(facts["joint_names"]):
        a = model.actuator(name).id
        kp, kd, tau = float(facts["kp"][i]), float(facts["kd"][i]), float(facts["torque_limit"][i])
        model.actuator_gainprm[a, 0] = kp
        model.actuator_biasprm[a, 1:3] = (-kp, -kd)
        model.actuator_forcerange[a] = (-tau, tau)


def foot_contact_heights(model, foot_sites):
    """Per foot site: its height above the ground when the foot rests on it (sphere radius, or 0
    for a sole site)."""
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
        g = geoms[0]
        out.append(float(model.geom_size[g, 0]) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE else 0.0)
    return np.array(out)
