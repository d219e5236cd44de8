"""The MJCF models carry the published facts and stand under joint PD."""
import mujoco
import numpy as np
import pytest

from legged_srl.sim import default_qpos, load_model
from legged_srl.sim.model import joint_qpos_adr
from legged_srl.envs.go2.go2_config import Go2JumpCfg
from legged_srl.envs.x02.x02_config import X02JumpCfg


def test_x02_facts():
    cfg = X02JumpCfg()
    m = load_model(cfg)
    assert abs(m.body_subtreemass[1] - 28.0) <= 0.5
    assert m.nu == 10 and len(cfg.asset.joint_names) == 10
    for leg in ("left", "right"):
        assert np.allclose(m.body(f"{leg}_shank").pos, [0, 0, -0.35])   # thigh 0.35 m
        assert np.allclose(m.body(f"{leg}_foot").pos, [0, 0, -0.35])    # shank 0.35 m
        knee = m.actuator(f"{leg}_knee")
        assert knee.forcerange[1] == pytest.approx(180.0)              # knee peak torque
    # 168 cm standing straight
    d = mujoco.MjData(m)
    d.qpos[2] = 0.85
    mujoco.mj_kinematics(m, d)
    assert d.site("head_top").xpos[2] == pytest.approx(1.68, abs=0.01)


def test_go2_facts():
    cfg = Go2JumpCfg()
    m = load_model(cfg)
    assert abs(m.body_subtreemass[1] - 15.2) <= 0.03 * 15.2
    assert m.nu == 12
    for leg, (sx, sy) in {"FL": (1, 1), "FR": (1, -1), "RL": (-1, 1), "RR": (-1, -1)}.items():
        assert np.allclose(m.body(f"{leg}_hip").pos, [sx * 0.1934, sy * 0.0465, 0])
        assert np.allclose(m.body(f"{leg}_thigh").pos, [0, sy * 0.0955, 0])
        assert np.allclose(m.body(f"{leg}_calf").pos, [0, 0, -0.213])
        assert np.allclose(m.body(f"{leg}_foot").pos, [0, 0, -0.213])
        assert m.geom(f"{leg}_foot").size[0] == pytest.approx(0.022)
        lim = [m.actuator(f"{leg}_{j}").forcerange[1] for j in ("hip", "thigh", "calf")]
        assert lim == pytest.approx([23.7, 23.7, 45.43])
    # primitive collisions only
    colliding = (m.geom_contype | m.geom_conaffinity) > 0
    assert {int(t) for t in m.geom_type[colliding]} <= {
        int(mujoco.mjtGeom.mjGEOM_PLANE), int(mujoco.mjtGeom.mjGEOM_BOX), int(mujoco.mjtGeom.mjGEOM_SPHERE)}


def test_box_scene_has_box():
    cfg = Go2JumpCfg()
    m = load_model(cfg, scene="go2/scene_box.xml")
    box = m.geom("box")
    assert box.pos[2] + box.size[2] == pytest.approx(0.35)


def test_sensors_present(robot_cfg):
    m = load_model(robot_cfg)
    names = {m.sensor(i).name for i in range(m.nsensor)}
    assert {"imu_quat", "imu_gyro", "imu_linvel", "com_pos", "com_vel"} <= names
    # no joint dry friction: a constraint row per joint in every world's solver (physics speed)
    assert not m.dof_frictionloss.any()
    # no acceleration-stage sensor: it would add mj_rnePostConstraint to every physics step
    assert all(m.sensor_needstage[i] < int(mujoco.mjtStage.mjSTAGE_ACC) for i in range(m.nsensor))
    # each foot site touches the ground at the default pose (the contact detection's reference)
    from legged_srl.sim.model import foot_contact_heights

    d = mujoco.MjData(m)
    d.qpos[:] = default_qpos(m, robot_cfg)
    mujoco.mj_forward(m, d)
    z = np.array([d.site_xpos[m.site(s).id][2] for s in robot_cfg.asset.foot_sites])
    np.testing.assert_allclose(z - foot_contact_heights(m, robot_cfg.asset.foot_sites), 0.0, atol=0.01)


def test_stands_five_seconds_under_pd(robot_cfg):
    m = load_model(robot_cfg)
    d = mujoco.MjData(m)
    d.qpos[:] = default_qpos(m, robot_cfg)
    qadr, _ = joint_qpos_adr(m)
    d.ctrl[:] = d.qpos[qadr]
    h0 = d.qpos[2]
    for _ in range(int(5.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
        w, x, y, z = d.qpos[3:7]
        up_z = 1 - 2 * (x * x + y * y)              # z of the base's up axis
        assert up_z > np.cos(np.radians(15)), "base tilted more than 15 deg"
    assert abs(d.qpos[2] - h0) < 0.05
    assert np.linalg.norm(d.qvel[:3]) < 0.2
