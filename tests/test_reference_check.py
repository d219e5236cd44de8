"""reference_check: the SLIP reference followed exactly, judged by inverse dynamics."""
import numpy as np
import pytest

from legged_srl.envs import task_registry
from legged_srl.eval.reference import _hull, check_reference, polygon_margin
from legged_srl.slip.fsm import ACCEL, INIT, RECOVERY

from conftest import script


def test_polygon_margin():
    square = _hull(np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]]))
    assert len(square) == 4   # the inner point is not a vertex
    assert polygon_margin([0.5, 0.5], square) == pytest.approx(0.5)
    assert polygon_margin([0.9, 0.5], square) == pytest.approx(0.1)
    assert polygon_margin([1.2, 0.5], square) == pytest.approx(-0.2)
    segment = _hull(np.array([[0, 0], [1, 0]]))
    assert polygon_margin([0.5, 0.3], segment) == pytest.approx(-0.3)


@pytest.fixture(scope="module", params=["go2_jump", "x02_jump"])
def check(request):
    cfg, _ = task_registry.get_cfgs(request.param)
    return check_reference(request.param, cfg)


def test_inverse_dynamics_is_the_robots_physics(check):
    # drawn into the lean (state -1, its first steps) the ground carries the weight, and the push's
    # vertical impulse is about the SLIP's (its mass is the robot's)
    rest = np.flatnonzero(check.state == INIT)[:5]
    assert check.force[rest, 2] == pytest.approx(check.mass * 9.81, rel=0.05)
    assert check.robot_impulse[1] == pytest.approx(check.slip_impulse[1], rel=0.1)
    assert (check.state == ACCEL).sum() >= 5 and (~check.stance).sum() >= 10   # a push and a flight followed
    settled = np.flatnonzero(check.state == RECOVERY)[-5:]   # back at rest after the landing: over the feet
    assert (check.cop_margin[settled] > 0).all()
    assert check.force[settled, 2] == pytest.approx(check.mass * 9.81, rel=0.05)
    assert check.torque_ratio[rest].max() < 0.5


def test_reference_check_exit_code_names_what_is_infeasible(capsys):
    rc = script("reference_check").main(["--task", "x02_jump"])
    out = capsys.readouterr().out
    assert "| state |" in out and "push (state 1) ground impulse" in out
    # the X02's, mapped centroidally: only the hip's torque at the take-off step is over its limit
    assert rc == 1 and "CoM on the SLIP mass, no angular momentum" in out and "stays up" in out
    assert "infeasible: joint left_hip_pitch" in out
    assert "infeasible: push impulse" not in out and "infeasible: centre of pressure" not in out
    # with the trunk level the push drives backward and the CoP leaves the sole
    assert script("reference_check").main(["--task", "x02_jump", "--cfg", "slip.centroidal=false"]) == 1
    out = capsys.readouterr().out
    assert "trunk level" in out and "infeasible: push impulse x" in out and "infeasible: centre of pressure" in out
    # the Go2's, with its CoM following the SLIP: feasible
    assert script("reference_check").main(["--task", "go2_jump"]) == 0
    assert capsys.readouterr().out.rstrip().endswith("feasible")
    # the box reference's long, soft push keeps the calf within its torque
    assert script("reference_check").main(["--task", "go2_box_jump"]) == 0
    assert capsys.readouterr().out.rstrip().endswith("feasible")


def test_the_centroidal_mapping_keeps_the_com_on_the_slip_with_no_angular_momentum():
    from legged_srl.eval.reference import play_open_loop

    cfg, _ = task_registry.get_cfgs("x02_jump")
    check = check_reference("x02_jump", cfg, centroidal=True)
    stance = check.stance
    assert np.abs(check.angmom[stance]).max() < 0.3   # N m s (level trunk: up to 5.8 in the push)
    assert check.cop_inside() >= 0.95
    assert (check.impulse_error() < 0.2).all()
    assert check.flight_force() < 0.1
    pitch = np.degrees(2 * np.arctan2(check.qpos[:, 5], check.qpos[:, 3]))
    assert np.abs(pitch).max() > 5   # the trunk pitches against the legs' swing
    steps, total, travel, _ = play_open_loop(cfg, check)
    assert steps == total and 0.05 < travel < 0.3   # one forward jump landed, then 1 s standing
    level = check_reference("x02_jump", cfg, centroidal=False)
    steps, total, _, _ = play_open_loop(cfg, level)
    assert steps < total   # the level trunk topples


def test_the_centroidal_mapping_is_for_bipeds():
    cfg, _ = task_registry.get_cfgs("go2_jump")
    with pytest.raises(ValueError, match="bipeds"):
        check_reference("go2_jump", cfg, centroidal=True)


def test_a_jump_in_place_has_no_horizontal_impulse_to_miss():
    cfg, _ = task_registry.get_cfgs("x02_jump")
    cfg.commands.jump_distance = (0.0, 0.0)
    check = check_reference("x02_jump", cfg, centroidal=True)
    assert abs(check.slip_impulse[0]) < 1e-9
    assert (check.impulse_error() < 0.2).all() and not any("impulse" in f for f in check.failures())
