"""The joints' offsets, measured in the first stand and taken out of the targets (slip/offsets.py)."""
import numpy as np
import pytest
import torch

from legged_srl.envs import task_registry
from legged_srl.math import Arrays
from legged_srl.sim.model import load_model, nominal_tracking_error
from legged_srl.slip.offsets import JointOffsets


def _np(x):
    return x.numpy() if isinstance(x, torch.Tensor) else np.asarray(x)


def _plant(backend, off, sag, window=(2, 6), steps=10):
    """A plant holding each joint at its last target + its offset + its sag (the nominal)."""
    arr = Arrays(backend)
    n, nj = off.shape
    est = JointOffsets(arr, n, window, sag)
    lo, hi = arr.asarray(np.full(nj, -1.0)), arr.asarray(np.full(nj, 1.0))
    target = arr.asarray(np.tile(np.linspace(-0.3, 0.3, nj), (n, 1)))
    q, applied = target * 0, []
    for k in range(steps):
        a = est.correct(arr.asarray(np.full(n, float(k))), q, target, lo, hi)
        applied.append(_np(a).copy())
        q = a + arr.asarray(off) + arr.asarray(sag)[None]
    return est, _np(target), np.array(applied), _np(q)


@pytest.mark.parametrize("backend", ["numpy", "torch"])
def test_an_offset_is_measured_in_its_window_and_taken_out_after(backend):
    rng = np.random.default_rng(0)
    off, sag = rng.uniform(-0.05, 0.05, (3, 4)), rng.uniform(-0.02, 0.02, 4)
    est, target, applied, q = _plant(backend, off, sag)
    assert np.allclose(applied[:6], target[None], atol=1e-6)          # untouched until the window's end
    assert np.allclose(_np(est.offset), off, atol=1e-5)                # the offset, the sag left out
    assert np.allclose(applied[6:], (target - off)[None], atol=1e-5)   # then taken out of every target
    assert np.allclose(q, target + sag[None], atol=1e-5)               # the joints where the model holds them
    est.reset(np.array([True, False, False]) if backend == "numpy" else torch.tensor([True, False, False]))
    assert np.allclose(_np(est.offset)[0], 0) and np.allclose(_np(est.offset)[1:], off[1:], atol=1e-5)


@pytest.mark.parametrize("backend", ["numpy", "torch"])
def test_a_bad_reading_in_the_window_is_skipped_and_a_reset_clears_it(backend):
    """A non-finite encoder sample counts for nothing; a robot whose every sample was bad keeps 0."""
    arr = Arrays(backend)
    est = JointOffsets(arr, 2, (1, 4), np.zeros(2))
    lo, hi = arr.asarray(np.full(2, -1.0)), arr.asarray(np.full(2, 1.0))
    target = arr.asarray(np.zeros((2, 2)))
    for k, first in enumerate([0.0, 0.03, np.nan, 0.03, 0.0]):   # step 2: robot 0's joint 0 reads nan
        q = arr.asarray(np.array([[first, 0.01], [np.inf, np.inf]]))
        a = est.correct(arr.asarray(np.full(2, float(k))), q, target, lo, hi)
    assert np.allclose(_np(est.offset), [[0.03, 0.01], [0.0, 0.0]], atol=1e-9)
    assert np.allclose(_np(a)[0], [-0.03, -0.01], atol=1e-9) and np.isfinite(_np(a)).all()
    est.reset(np.array([True, True]) if backend == "numpy" else torch.tensor([True, True]))
    assert np.isfinite(_np(est.sum)).all() and not _np(est.count).any()


def test_offsets_same_on_numpy_and_torch():
    rng = np.random.default_rng(1)
    off, sag = rng.uniform(-0.05, 0.05, (2, 5)), rng.uniform(-0.02, 0.02, 5)
    a, b = _plant("numpy", off, sag)[2], _plant("torch", off, sag)[2]
    assert np.allclose(a, b, atol=1e-6)


def test_a_bad_window_is_refused():
    with pytest.raises(ValueError, match="offset_window"):
        JointOffsets(Arrays("numpy"), 1, (0, 5), np.zeros(3))
    with pytest.raises(ValueError, match="offset_window"):
        JointOffsets(Arrays("numpy"), 1, (5, 5), np.zeros(3))


def _x02_env(domain_rand, window=(5, 25), n=16, steps=40):
    """x02_jump, the controller alone, the DR's motor offset row alone (or DR off), no joint noise."""
    cfg, _ = task_registry.get_cfgs("x02_jump")
    cfg.env.num_envs, cfg.init_state.joint_noise, cfg.control.offset_window = n, 0.0, window
    d = cfg.domain_rand
    d.enabled = domain_rand
    d.base_mass_delta_kg = d.com_offset_m = (0.0, 0.0)
    d.motor_strength = d.kp_scale = d.kd_scale = (1.0, 1.0)
    d.push_vel_xy = d.push_ang_vel = d.gravity_delta = 0.0
    env = task_registry.make_env("x02_jump", cfg, sim_backend="mujoco", sim_device="cpu")
    for _ in range(steps):
        env.step(torch.zeros(n, env.num_actions))
    return env


def test_the_env_reads_no_offset_on_its_own_model_and_takes_the_drawn_ones_out():
    cfg, _ = task_registry.get_cfgs("x02_jump")
    assert cfg.control.offset_window is not None
    # the nominal is the model's own error over the window: the PD's sag (the knee's the largest)
    nominal = nominal_tracking_error(cfg, load_model(cfg), cfg.control.offset_window)
    knee = list(cfg.asset.joint_names).index("left_knee")
    assert np.abs(nominal).argmax() % 5 == knee and 0.01 < nominal[knee] < 0.05
    assert np.abs(_np(_x02_env(False).offsets.offset)).max() < 1e-5
    q0 = _np(_x02_env(False, None).q)
    env, plain = _x02_env(True), _x02_env(True, None)
    est, drawn = _np(env.offsets.offset).ravel(), _np(env.dr.motor_offset).ravel()
    assert np.corrcoef(est, drawn)[0, 1] > 0.6   # both feet down: the legs' closed chain shares the offsets
    # taken out, the joints come back toward the model's posture
    assert np.abs(_np(env.q) - q0).mean() < 0.85 * np.abs(_np(plain.q) - q0).mean()
