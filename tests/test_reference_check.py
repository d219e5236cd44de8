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
    # the X02's reference as mapped today: the push drives backward and the CoP leaves the sole
    assert rc == 1
    assert "infeasible: push impulse x" in out and "infeasible: centre of pressure" in out
    # the Go2's, with its CoM following the SLIP: feasible
    assert script("reference_check").main(["--task", "go2_jump"]) == 0
    assert capsys.readouterr().out.rstrip().endswith("feasible")
    # the box reference's long, soft push keeps the calf within its torque
    assert script("reference_check").main(["--task", "go2_box_jump"]) == 0
    assert capsys.readouterr().out.rstrip().endswith("feasible")
