"""SLIP six-state FSM (paper §3.2), the oscillator ablation and the feedforward."""
import numpy as np
import pytest
import torch

from legged_srl.slip import CosineOscillator, SlipFSM
from legged_srl.slip.feedforward import make_feedforward
from legged_srl.slip.fsm import ACCEL, CONTACT, FLIGHT, INIT, RECOVERY
from tests.conftest import script

DT = 0.01


def params(cfg):
    return {k: getattr(cfg.slip, k) for k in dir(cfg.slip) if not k.startswith("_")}


def run(fsm, seconds):
    states, forces, jumps = [], [], []
    for _ in range(int(seconds / DT)):
        j = fsm.jumps.copy() if isinstance(fsm.jumps, np.ndarray) else fsm.jumps.clone()
        fsm.step(DT)
        states.append(fsm.state.copy() if isinstance(fsm.state, np.ndarray) else fsm.state.clone())
        forces.append(fsm.force())
        done = fsm.jumps > j
        jumps.append((done, fsm.last_distance.copy() if isinstance(fsm.last_distance, np.ndarray) else fsm.last_distance.clone()))
    return states, forces, jumps


def whole_flights(flight):
    """Index arrays of the flights in a per-step FLIGHT flag series that end before the series does."""
    runs = np.split(np.arange(len(flight)), np.flatnonzero(np.diff(flight)) + 1)
    return [r for r in runs if flight[r[0]] and r[-1] < len(flight) - 1]


def test_state_order_every_cycle(robot_cfg):
    fsm = SlipFSM(robot_cfg.slip, 1, robot_cfg.commands.jump_distance, backend="numpy")
    states, _, _ = run(fsm, 10.0)
    seq = [int(states[0][0])]
    for s in states[1:]:
        if int(s[0]) != seq[-1]:
            seq.append(int(s[0]))
    cycle = [-1, 0, 1, 2, 3, 4]
    start = seq.index(0) - 1 if seq[0] != -1 else 0
    expected = [cycle[(i + cycle.index(seq[start])) % 6] for i in range(len(seq) - start)]
    assert seq[start:] == expected
    assert seq.count(2) >= 4, f"only {seq.count(2)} flights in 10 s"


def test_no_force_in_flight(robot_cfg):
    fsm = SlipFSM(robot_cfg.slip, 4, robot_cfg.commands.jump_distance, backend="numpy")
    states, forces, _ = run(fsm, 5.0)
    seen = 0
    for s, f in zip(states, forces):
        fl = s == FLIGHT
        seen += fl.sum()
        assert np.all(f[fl] == 0)
    assert seen > 0


def test_force_is_paper_equation(robot_cfg):
    """F_i = -k_i dL n - c_i v_m (states 0, 1, 3); the vector form for -1 and 4 (module docstring)."""
    p = params(robot_cfg)
    fsm = SlipFSM(robot_cfg.slip, 6, backend="numpy")
    rng = np.random.default_rng(0)
    fsm.state = np.array([-1, 0, 1, 2, 3, 4])
    fsm.p_m = rng.normal(size=(6, 2)) * 0.05 + [0, p["stand_height"]]
    fsm.p_f = rng.normal(size=(6, 2)) * 0.05
    fsm.v_m = rng.normal(size=(6, 2))
    fsm.rest_len = rng.uniform(0.2, 0.9, size=6)
    fsm.r_target = rng.normal(size=(6, 2)) * 0.05 + [0, p["stand_height"]]
    fsm.t_state = np.full(6, p["lean_ramp_s"] + 0.01)   # state -1 past its ease into the lean
    f = fsm.force()
    for i, s in enumerate(fsm.state):
        k, c = p["stiffness"][s + 1], p["damping"][s + 1]
        leg = fsm.p_m[i] - fsm.p_f[i]
        if s in (0, 1, 3):
            L = np.linalg.norm(leg)
            expect = -k * (L - fsm.rest_len[i]) * leg / L - c * fsm.v_m[i]
        elif s in (INIT, RECOVERY):
            expect = -k * (leg - fsm.r_target[i]) - c * fsm.v_m[i] + [0, p["mass"] * p["gravity"]]
        else:
            expect = np.zeros(2)
        np.testing.assert_allclose(f[i], expect, rtol=1e-12, atol=1e-12)


def test_lean_eases_in_without_a_step_in_force(robot_cfg):
    """slip.lean_ramp_s: entering state -1 from rest at the stand pose the force is the weight's (no
    step), half-way its target is half-way to the lean (smoothstep), after the ramp the lean's."""
    p = dict(params(robot_cfg), lean_ramp_s=0.4)
    fsm = SlipFSM(p, 1, (0.2, 0.2), backend="numpy")
    fsm.reset()
    lean = fsm.r_target[0].copy()
    assert lean[0] > 0.005   # a forward lean to ease into
    np.testing.assert_allclose(fsm.force()[0], [0.0, p["mass"] * p["gravity"]], atol=1e-9)
    k = p["stiffness"][0]
    for t, w in ((0.2, 0.5), (0.5, 1.0)):
        fsm.t_state[:] = t
        expect = -k * (fsm.p_m[0] - fsm.p_f[0] - (fsm.r0 + w * (lean - fsm.r0))) + [0, p["mass"] * p["gravity"]]
        np.testing.assert_allclose(fsm.force()[0], expect, atol=1e-9)
    stepped = SlipFSM(dict(p, lean_ramp_s=0.0), 1, (0.2, 0.2), backend="numpy")
    stepped.reset()
    assert abs(stepped.force()[0, 0]) > 0.5 * k * lean[0]   # without the ease the force steps at once


DISTANCES = {"x02": (0.1, 0.2, 0.3), "go2": (0.1, 0.3, 0.5)}


@pytest.mark.parametrize("robot", sorted(DISTANCES))
def test_reference_reaches_commanded_distance(robot):
    from tests.conftest import ROBOTS

    cfg = ROBOTS[robot]()
    calib = SlipFSM.calibrate(params(cfg))
    for d in DISTANCES[robot]:
        fsm = SlipFSM(cfg.slip, 1, (d, d), backend="numpy", calibration=calib)
        _, _, jumps = run(fsm, 10.0)
        got = [float(dist[0]) for done, dist in jumps if done[0]]
        assert len(got) >= 4
        assert np.all(np.abs(np.array(got) - d) <= 0.05 * d), (d, got)
        assert 0.05 < fsm.last_apex[0] < 0.4, "implausible apex height"


def test_batched_envs_are_independent(robot_cfg):
    """Two envs with different commands each match their own single-env run (float64)."""
    calib = SlipFSM.calibrate(params(robot_cfg))
    lo, hi = 0.05, 0.25
    both = SlipFSM(robot_cfg.slip, 2, (lo, hi), backend="numpy", calibration=calib, seed=3)
    both.command = np.array([lo, hi])
    both.lean = both._lean_of(both.command)
    both.r_target[:, 0] = both.lean
    singles = []
    for d in (lo, hi):
        s = SlipFSM(robot_cfg.slip, 1, (d, d), backend="numpy", calibration=calib)
        singles.append(s)
    for _ in range(150):  # up to the first re-sampled command
        both.step(DT)
        for s in singles:
            s.step(DT)
        if int(both.jumps.max()) >= 1:
            break
        for i, s in enumerate(singles):
            np.testing.assert_allclose(both.p_m[i], s.p_m[0], atol=1e-9)
            assert int(both.state[i]) == int(s.state[0])
    assert np.abs(both.p_m[0] - both.p_m[1]).max() > 0.01


def test_random_commands_per_jump(robot_cfg):
    fsm = SlipFSM(robot_cfg.slip, 64, (0.0, 0.3), backend="torch", seed=1)
    first = fsm.command.clone()
    assert first.std() > 0.05
    for _ in range(300):
        fsm.step(DT)
    changed = fsm.command != first
    assert changed[fsm.jumps >= 1].all()


@pytest.mark.parametrize("name,value,match", [
    ("stiffness", [-1.0, 1, 1, 0, 1, 1], r"slip.stiffness\[state -1\]"),
    ("damping", [1, 1, 1, 5.0, 1, 1], "state 2"),
    ("stiffness", [1, 1, 1], "one value per state"),
    ("mass", 0.0, "slip.mass"),
    ("flight_tuck", -0.05, "slip.flight_tuck"),
    ("flight_tuck", 1.0, "stand_height"),
])
def test_bad_config_raises(robot_cfg, name, value, match):
    p = params(robot_cfg)
    p[name] = value
    with pytest.raises(ValueError, match=match):
        SlipFSM(p, 1, backend="numpy")


def test_out_of_reach_command_raises(robot_cfg):
    with pytest.raises(ValueError, match="reach"):
        SlipFSM(robot_cfg.slip, 1, (0.0, 5.0), backend="numpy")


def test_oscillator_same_interface(robot_cfg):
    osc = CosineOscillator(robot_cfg.slip, 3, robot_cfg.commands.jump_distance, backend="numpy")
    zs = []
    for _ in range(int(3 * robot_cfg.slip.oscillator_period_s / DT)):
        t = osc.step(DT)
        zs.append(t.com_pos[0, 1])
    assert int(osc.jumps[0]) in (2, 3)
    assert osc.last_distance[0] == pytest.approx(robot_cfg.commands.jump_distance[0])
    assert max(zs) - min(zs) == pytest.approx(2 * robot_cfg.slip.oscillator_com_amplitude, rel=0.05)


@pytest.mark.parametrize("kind", ["slip", "oscillator"])
def test_feedforward_stand_pose_is_default(robot_cfg, kind):
    """At the stand pose the feedforward gives the default joint angles; numpy == torch."""
    robot_cfg.control.feedforward = kind
    robot_cfg.control.force_feedforward = 0.0   # the legs' geometry (the force adds the weight's torques)
    ff_np = make_feedforward(robot_cfg, 2, backend="numpy")
    ff_t = make_feedforward(robot_cfg, 2, backend="torch")
    t = ff_np.gen.targets()
    stand = type(t)(t.com_pos * 0 + [0, robot_cfg.slip.stand_height], t.com_vel, t.foot_pos * 0, t.state, t.stand_offset)
    np.testing.assert_allclose(ff_np.joint_targets(stand), np.tile(ff_np.default, (2, 1)), atol=1e-9)
    for _ in range(50):
        _, a_np = ff_np.step(DT)
        _, a_t = ff_t.step(DT)
    np.testing.assert_allclose(a_t.numpy(), a_np, atol=1e-4)


def test_feedforward_check_reports_the_push(capsys):
    import re

    feedforward_check = script("feedforward_check")
    assert feedforward_check.main(["--task", "go2_jump", "--steps", "72"]) == 0
    out = capsys.readouterr().out
    m = re.search(r"ground impulse x ([-+.\d]+) N s .* needs ([-+.\d]+)\), z ([-+.\d]+) N s", out)
    assert m, out[-500:]
    impulse_x, needed_x, impulse_z = (float(v) for v in m.groups())
    assert needed_x > 0 and impulse_z > 0   # the SLIP pushes forward; the ground carried the push


def test_slip_reference_and_feedforward_check_take_cfg(capsys):
    """--cfg as in train.py: the printed reference follows the override; one the SLIP cannot run
    (a command past its reach) is a one-line error, exit 2."""
    feedforward_check, slip_reference = script("feedforward_check"), script("slip_reference")

    assert slip_reference.main(["--task", "go2_jump", "--cfg", "commands.jump_distance=[0.5,0.5]", "--seconds", "3"]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines() if line.strip()[:1].isdigit()]
    assert rows and all(abs(float(r[1]) - 0.5) < 1e-9 and abs(float(r[2]) - 0.5) < 0.02 for r in rows), rows
    for tool in (slip_reference, feedforward_check):
        with pytest.raises(SystemExit) as e:
            tool.main(["--task", "go2_jump", "--cfg", "commands.jump_distance=[5,5]"])
        assert e.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "exceeds this SLIP's reach" in err[0], err
    for bad, why in (("terrain.box_levels=0", "box_levels must be >= 1"), ("terrain.start_push_stiffness=90000", "no touch-down")):
        with pytest.raises(SystemExit) as e:   # the box curriculum's per-level table
            slip_reference.main(["--task", "go2_box_jump", "--seconds", "1", "--cfg", bad])
        assert e.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and why in err[0], err


@pytest.mark.parametrize("backend", ["numpy", "torch"])
def test_per_env_stiffness_rows(robot_cfg, backend):
    """k_env (a curriculum's stiffness per env): rows equal to the config reproduce it exactly; a
    row with another push stiffness moves that env as an FSM configured with it does."""
    stiff = list(robot_cfg.slip.stiffness)
    softer = stiff.copy()
    softer[2] = 0.8 * stiff[2]
    leans = [0.01, 0.01]
    base = SlipFSM(robot_cfg.slip, 2, backend=backend, fixed_lean=leans)
    rows = SlipFSM(robot_cfg.slip, 2, backend=backend, fixed_lean=leans)
    rows.k_env = rows.arr.asarray(np.array([stiff, softer]))
    soft = SlipFSM(dict(params(robot_cfg), stiffness=softer), 2, backend=backend, fixed_lean=leans)
    for _ in range(300):
        for f in (base, rows, soft):
            f.step(0.01)
    p = lambda f: np.asarray(f.p_m, dtype=np.float64)  # noqa: E731
    assert int(base.jumps[0]) >= 1
    np.testing.assert_allclose(p(rows)[0], p(base)[0], atol=1e-6)
    np.testing.assert_allclose(p(rows)[1], p(soft)[1], atol=1e-6)
    assert abs(p(rows)[1] - p(base)[1]).max() > 1e-3


@pytest.mark.parametrize("backend", ["numpy", "torch"])
def test_foot_placement_puts_the_landing_feet_ahead_of_a_fast_robot(robot_cfg, backend):
    """slip.placement_gain k: with the robot dv faster than the SLIP's take-off speed its landing
    foot lands k dv further ahead (the swing's end, at the apex); without robot_vx (calibration, no
    robot) or at k = 0 the foot is the SLIP's own."""
    k, dv = 0.1, 0.4
    dist = robot_cfg.commands.jump_distance
    fsms = [SlipFSM(dict(params(robot_cfg), placement_gain=g), 1, dist, backend=backend, seed=3) for g in (0.0, k, k)]
    a = lambda x: np.asarray(x, dtype=np.float64)  # noqa: E731
    ahead = None
    for _ in range(300):
        for i, f in enumerate(fsms):
            if i == 1 and a(f.state)[0] == FLIGHT:
                f.robot_vx = f.vx_takeoff + dv
            f.step(DT)
        fl = a(fsms[0].state)[0] == FLIGHT
        assert (a(fsms[2].p_f) == a(fsms[0].p_f)).all()   # no robot_vx: unchanged
        np.testing.assert_allclose(a(fsms[1].p_m), a(fsms[0].p_m), atol=1e-6)   # the mass is the SLIP's
        if fl and a(fsms[0].t_state)[0] >= a(fsms[0].t_apex)[0]:   # past the apex: the landing offset
            ahead = a(fsms[1].p_f)[0, 0] - a(fsms[0].p_f)[0, 0]
            break
        fsms[1].robot_vx = None
    assert ahead == pytest.approx(k * dv, abs=1e-6)   # float32 on torch


@pytest.mark.parametrize("backend", ["numpy", "torch"])
def test_touchdown_ends_the_flight_only_after_the_robot_has_left_the_ground(robot_cfg, backend):
    """touchdown (the robot's feet down, set each step): a robot that lifted off and is down again
    ends the reference's flight once min_flight_s has passed; a robot that never left the ground
    (feet down throughout) leaves the reference's flight as long as its own clock says."""
    dist = robot_cfg.commands.jump_distance
    fsms = [SlipFSM(robot_cfg.slip, 1, dist, backend=backend, seed=3) for _ in range(3)]
    a = lambda x: np.asarray(x, dtype=np.float64)  # noqa: E731
    flight = [0, 0, 0]
    for _ in range(600):
        for i, f in enumerate(fsms):
            fl = a(f.state)[0] == FLIGHT
            if i == 1:    # stands: its feet are down all along
                f.touchdown = f.touchdown | True
            if i == 2 and fl:   # jumps: off the ground for 5 steps of the flight, then down
                f.touchdown = f.touchdown | (flight[2] >= 5)
            flight[i] += int(fl)
            f.step(DT)
        if all(a(f.jumps)[0] >= 1 for f in fsms):
            break
    min_steps = int(round(float(robot_cfg.slip.min_flight_s) / DT))
    assert flight[1] == flight[0] > min_steps + 5   # standing does not shorten the reference's flight
    assert min_steps <= flight[2] <= min_steps + 1   # the lifted-off robot's landing ends it at min_flight_s


@pytest.mark.parametrize("backend", ["numpy", "torch"])
def test_distance_feedback_aims_the_next_jump_by_the_robots_shortfall(robot_cfg, backend):
    """slip.distance_gain g: a robot that travels less than its command during a jump (its speed
    integrated over the cycle) has the next jump's lean chosen for command + g * shortfall; without
    a robot speed (calibration, no robot) or at g = 0 the lean is the command's own."""
    g, v = 0.5, 0.05
    cmd = float(robot_cfg.commands.jump_distance[1])
    fsms = [SlipFSM(dict(params(robot_cfg), distance_gain=gain), 1, (cmd, cmd), backend=backend, seed=3)
            for gain in (g, 0.0, g)]
    a = lambda x: np.asarray(x, dtype=np.float64)  # noqa: E731
    for f in fsms[:2]:
        f.robot_vx = f.arr.asarray([v])
    t = 0.0
    while a(fsms[0].jumps)[0] < 1:
        for f in fsms:
            f.step(DT)
        t += DT
        assert t < 10.0
    bias = a(fsms[0].distance_bias)[0]
    assert bias == pytest.approx(g * (cmd - v * t), abs=g * v * DT + 1e-6)   # the cycle's travel is v t
    lean = lambda d: float(a(fsms[0]._lean_of(fsms[0].arr.asarray([d])))[0])  # noqa: E731
    assert a(fsms[0].lean)[0] == pytest.approx(lean(cmd + bias), abs=1e-6) and lean(cmd + bias) > lean(cmd)
    for f in fsms[1:]:
        assert a(f.distance_bias)[0] == 0.0 and a(f.lean)[0] == pytest.approx(lean(cmd), abs=1e-6)


@pytest.mark.parametrize("backend", ["numpy", "torch"])
def test_stance_attitude_gain_raises_the_feet_of_the_high_side(robot_cfg, backend):
    """control.stance_attitude_gain (k_roll, k_pitch): in stance a roll lifts the left feet by
    k_roll * roll and lowers the right ones; a pitch (nose down) lowers the front feet and lifts the
    rear ones by k_pitch * pitch (a biped has no front legs); in flight, or without an attitude, the
    targets are the SLIP's own. numpy and torch alike."""
    robot_cfg.control.stance_attitude_gain = (0.1, 0.2)
    robot_cfg.control.force_feedforward = 0.0   # the legs' geometry alone
    ff = make_feedforward(robot_cfg, 3, backend=backend)
    a = lambda x: np.asarray(x, dtype=np.float64)  # noqa: E731
    t = ff.gen.targets()
    plain = a(ff.foot_targets(t))
    ff.attitude = ff.gen.arr.asarray([[0.2, 0.0], [0.0, 0.1], [0.2, 0.1]])
    feet = a(ff.foot_targets(t))
    nominal = a(ff.nominal)
    side, front = np.sign(nominal[:, 1]), np.sign(nominal[:, 0]) * (len(nominal) > 2)
    np.testing.assert_allclose(feet[0, :, 2] - plain[0, :, 2], 0.1 * 0.2 * side, atol=1e-6)
    np.testing.assert_allclose(feet[1, :, 2] - plain[1, :, 2], -0.2 * 0.1 * front, atol=1e-6)
    np.testing.assert_allclose(feet[2, :, 2] - plain[2, :, 2], 0.02 * side - 0.02 * front, atol=1e-6)
    np.testing.assert_allclose(feet[..., :2], plain[..., :2], atol=1e-9)
    assert (side > 0).any() and (side < 0).any()
    flight = type(t)(t.com_pos, t.com_vel, t.foot_pos, 0 * t.state + FLIGHT, t.stand_offset)
    ff_none = make_feedforward(robot_cfg, 3, backend=backend)
    np.testing.assert_allclose(a(ff.foot_targets(flight)), a(ff_none.foot_targets(flight)), atol=1e-9)


@pytest.mark.parametrize("backend", ["numpy", "torch"])
def test_flight_tuck_lifts_the_feet_in_flight_and_leaves_the_mass_alone(robot_cfg, backend):
    """slip.flight_tuck: the flight foot rises by up to the tuck (all of it at the apex), none at
    take-off and touch-down; the mass, the states and every foot outside flight are untouched."""
    tuck = 0.3 * robot_cfg.slip.stand_height
    dist = robot_cfg.commands.jump_distance
    plain = SlipFSM(robot_cfg.slip, 2, dist, backend=backend, seed=3)
    tucked = SlipFSM(dict(params(robot_cfg), flight_tuck=tuck), 2, dist, backend=backend, seed=3)
    a = lambda x: np.asarray(x, dtype=np.float64)  # noqa: E731
    lift, flight = [], []
    for _ in range(400):
        plain.step(DT)
        tucked.step(DT)
        np.testing.assert_allclose(a(tucked.p_m), a(plain.p_m), atol=1e-9)
        assert (a(tucked.state) == a(plain.state)).all()
        fl = a(plain.state) == FLIGHT
        dz = a(tucked.p_f)[:, 1] - a(plain.p_f)[:, 1]
        np.testing.assert_allclose(a(tucked.p_f)[:, 0], a(plain.p_f)[:, 0], atol=1e-9)
        assert (dz[~fl] == 0).all()
        lift.append(dz[0])
        flight.append(fl[0])
    flights = whole_flights(flight)
    assert len(flights) >= 2
    for r in flights:
        z = np.asarray(lift)[r]
        assert z.min() >= -1e-9 and z.max() <= tuck + 1e-9
        assert z.max() > 0.8 * tuck, "the foot never drawn up near the apex"
        assert z[0] < 0.5 * tuck and z[-1] < 0.5 * tuck, "tucked at take-off or touch-down"


def test_flight_tuck_same_on_numpy_and_torch(robot_cfg):
    """The deploy runtime runs the FSM on numpy, training on torch: the tucked foot agrees."""
    cfg = dict(params(robot_cfg), flight_tuck=0.3 * robot_cfg.slip.stand_height)
    dist = robot_cfg.commands.jump_distance
    fsms = [SlipFSM(cfg, 2, dist, backend=b, seed=3, fixed_lean=[0.01, 0.02]) for b in ("numpy", "torch")]
    seen = 0
    for _ in range(300):
        for f in fsms:
            f.step(DT)
        seen += int((np.asarray(fsms[0].state) == FLIGHT).sum())
        np.testing.assert_allclose(np.asarray(fsms[1].p_f, dtype=np.float64), fsms[0].p_f, atol=1e-5)
    assert seen > 0


def test_with_com_shift_the_whole_body_com_follows_the_slip_mass():
    """slip.whole_body_com: the legs placed by (I + A)^-1 so the robot's CoM (MuJoCo, trunk level)
    moves with the SLIP's leg deviation, where the base alone would be off by the legs' share."""
    import mujoco

    from legged_srl.envs import task_registry
    from legged_srl.sim import default_qpos, load_model
    from legged_srl.sim.model import com_shift, joint_qpos_adr
    from legged_srl.slip.feedforward import make_feedforward
    from legged_srl.slip.fsm import SlipTargets

    cfg, _ = task_registry.get_cfgs("go2_jump")
    cfg.control.force_feedforward = 0.0   # the legs' geometry alone
    m = load_model(cfg)
    A = com_shift(m, cfg)
    d, (qadr, _) = mujoco.MjData(m), joint_qpos_adr(m)
    devs = np.array([[0.0, 0.0], [0.04, -0.06], [-0.03, 0.05], [0.06, 0.08]])
    ff_np = make_feedforward(cfg, len(devs), backend="numpy", com_shift=A)
    ff_t = make_feedforward(cfg, len(devs), backend="torch", com_shift=A)
    r0 = ff_np.gen.r0
    for ff, err_max in ((ff_np, 0.003), (make_feedforward(cfg, len(devs), backend="numpy"), None)):
        t = SlipTargets(devs + r0, 0 * devs, 0 * devs, np.zeros(len(devs), dtype=int), r0)
        feet, q = ff.foot_targets(t), ff.joint_targets(t)
        com_minus_foot = []
        for i in range(len(devs)):   # the base put where foot 0 is at its target, the foot at the origin
            d.qpos[:] = default_qpos(m, cfg)
            d.qpos[0:3] = -feet[i, 0]
            d.qpos[qadr] = q[i]
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            com_minus_foot.append(d.subtree_com[1][[0, 2]])
        moved = np.array(com_minus_foot) - com_minus_foot[0]
        err = np.abs(moved - devs).max()
        if err_max is not None:
            assert err < err_max, err
        else:
            assert err > 0.005, err   # the base following the mass: the CoM lags the SLIP by the legs' share
    t = SlipTargets(devs + r0, 0 * devs, 0 * devs, np.zeros(len(devs), dtype=int), r0)
    tt = SlipTargets(*(torch.as_tensor(x, dtype=torch.float32) for x in (devs + r0, 0 * devs, 0 * devs)),
                     torch.zeros(len(devs), dtype=torch.long), torch.as_tensor(r0, dtype=torch.float32))
    np.testing.assert_allclose(ff_t.joint_targets(tt).numpy(), ff_np.joint_targets(t), atol=1e-5)


def test_force_feedforward_is_the_legs_jacobian_transpose(robot_cfg):
    """control.force_feedforward: the joint torques it adds are -J^T f with MuJoCo's own foot Jacobian
    at the a_ff angles (f: each leg's share of the SLIP's ground force), folded into a_ff as tau / kp
    times the gain, in the states FORCE_STATES; nothing in flight and landing; numpy == torch. With
    the X02's centroidal plan, the Jacobian of the legs under the trunk at its planned pitch."""
    import mujoco

    from legged_srl.sim import default_qpos, load_model
    from legged_srl.sim.centroidal import fit_centroidal_map
    from legged_srl.sim.model import joint_qpos_adr, model_facts
    from legged_srl.slip.feedforward import FORCE_STATES

    model = load_model(robot_cfg)
    kp = np.asarray(model_facts(model, robot_cfg)["kp"])
    C = fit_centroidal_map(robot_cfg) if robot_cfg.slip.centroidal else None
    robot_cfg.control.force_feedforward = 0.0
    plain = make_feedforward(robot_cfg, 1, backend="numpy", kp=kp, centroidal_map=C)
    robot_cfg.control.force_feedforward = 0.7
    ff = make_feedforward(robot_cfg, 1, backend="numpy", kp=kp, centroidal_map=C)
    ff_t = make_feedforward(robot_cfg, 1, backend="torch", kp=kp, centroidal_map=C)
    qadr, dadr = joint_qpos_adr(model)
    d = mujoco.MjData(model)
    jac = np.zeros((3, model.nv))
    seen = set()
    for _ in range(400):
        t, a = ff.step(DT)
        _, a0 = plain.step(DT)
        _, a_t = ff_t.step(DT)
        np.testing.assert_allclose(a_t.numpy(), a, atol=2e-3)
        state = int(t.state[0])
        if state not in FORCE_STATES:
            np.testing.assert_allclose(a, a0, atol=1e-9)
            seen.add(state)
            continue
        d.qpos[:] = default_qpos(model, robot_cfg)
        pitch = float(ff.planned_pitch(t)[0])
        d.qpos[3:7] = [np.cos(pitch / 2), 0.0, np.sin(pitch / 2), 0.0]
        d.qpos[qadr] = a0[0]
        mujoco.mj_forward(model, d)
        force = ff.gen.force(t.state, t.com_pos, t.com_vel, t.foot_pos)[0]
        f = np.array([force[0], 0.0, force[1]]) / len(robot_cfg.asset.foot_sites)
        for leg, site in enumerate(robot_cfg.asset.foot_sites):
            mujoco.mj_jacSite(model, d, jac, None, model.site(site).id)
            want = -(jac.T @ f)[dadr][ff.index[leg]]
            got = (a - a0)[0, ff.index[leg]] * kp[ff.index[leg]] / 0.7
            np.testing.assert_allclose(got, want, atol=0.02 * np.abs(want).max() + 1e-6)
        seen.add(state)
    assert seen >= {INIT, CONTACT, ACCEL, FLIGHT}


def test_the_slip_controller_alone_jumps_the_go2(tmp_path, capsys):
    """No policy (sim2sim --slip_only: k_b = 0): the Go2's feedforward with the CoM following the SLIP
    and the legs pushing with its force jumps on its own in plain MuJoCo at 1 kHz, DR off."""
    import json

    from legged_srl.envs import task_registry

    cfg, _ = task_registry.get_cfgs("go2_jump")
    assert cfg.control.force_feedforward > 0 and cfg.slip.whole_body_com
    out = tmp_path / "slip_only.json"
    assert script("sim2sim").main(["--task", "go2_jump", "--slip_only", "--episodes", "2", "--no_domain_rand",
                                   "--json", str(out)]) == 0
    assert "SLIP controller alone (k_b = 0)" in capsys.readouterr().out
    s = json.load(open(out))["summary"]
    assert s["success"] == 1.0 and s["jumps"] >= 5.5, s
    assert 0.2 < s["jump_distance_achieved"] < 0.36, s   # for the 0.3 m command


def test_the_slip_controller_alone_jumps_the_x02(tmp_path, capsys):
    """No policy, DR off, plain MuJoCo at 1 kHz: the X02's feedforward with the centroidal plan (the
    trunk pitching so the CoM follows the SLIP mass with no angular momentum) lands forward jumps."""
    import json

    from legged_srl.envs import task_registry

    cfg, _ = task_registry.get_cfgs("x02_jump")
    assert cfg.slip.centroidal and cfg.control.force_feedforward > 0
    out = tmp_path / "slip_only.json"
    assert script("sim2sim").main(["--task", "x02_jump", "--slip_only", "--episodes", "2", "--no_domain_rand",
                                   "--json", str(out)]) == 0
    s = json.load(open(out))["summary"]
    assert s["success"] == 1.0 and s["survival"] == 1.0 and s["jumps"] >= 4.5, s
    assert 0.15 < s["jump_distance_achieved"] < 0.25, s   # for the 0.2 m command


def test_sim2sim_runs_the_controller_alone_with_cfg_overrides(tmp_path, capsys):
    """--slip_only --cfg: the zero-policy bundle is exported from the overridden config (the task's own
    stays as it was); --cfg with a trained bundle is a one-line error."""
    import json
    import os

    from deploy.runtime import load_metadata
    from legged_srl.envs import task_registry

    out = tmp_path / "slip_only.json"
    assert script("sim2sim").main(["--task", "go2_jump", "--slip_only", "--episodes", "1", "--seconds", "1",
                                   "--no_domain_rand", "--cfg", "control.force_feedforward=0.3", "--json", str(out)]) == 0
    assert "control.force_feedforward=0.3" in capsys.readouterr().out
    run = json.load(open(out))
    assert run["cfg"] == ["control.force_feedforward=0.3"]
    assert load_metadata(os.path.join(run["bundle"], "policy.onnx"))["force_feedforward"] == pytest.approx(0.3)
    assert task_registry.get_cfgs("go2_jump")[0].control.force_feedforward == pytest.approx(0.8)
    with pytest.raises(SystemExit) as e:
        script("sim2sim").main(["--task", "go2_jump", "--cfg", "slip.placement_gain=0.2"])
    assert e.value.code == 2 and "--cfg needs --slip_only" in capsys.readouterr().err


def test_the_centroidal_plan_pitches_the_trunk_over_level_soles():
    """The X02's feedforward: pitch and base offset from the fitted map, the feet seen from the planned
    base, the ankles keeping the soles level in the world; torch (env) and numpy (runtime) agree."""
    from legged_srl.envs import task_registry
    from legged_srl.sim.centroidal import fit_centroidal_map
    from legged_srl.slip.feedforward import Feedforward
    from legged_srl.slip.fsm import SlipTargets

    cfg, _ = task_registry.get_cfgs("x02_jump")
    C = fit_centroidal_map(cfg)
    assert C[1, 0] < -1.0 and C[2, 0] < -0.5   # leaning forward or squatting pitches the trunk nose-up
    dev = np.array([[0.0, 0.0], [0.05, -0.05], [-0.03, -0.1]])
    r0 = np.array([0.0, cfg.slip.stand_height])
    out = []
    for backend in ("numpy", "torch"):
        ff = make_feedforward(cfg, 3, backend=backend, kp=np.full(10, 400.0), centroidal_map=C)
        a = ff.gen.arr
        state = np.array([0, 1, 0]) if backend == "numpy" else torch.tensor([0, 1, 0])
        t = SlipTargets(a.asarray(r0 + dev), a.asarray(np.zeros((3, 2))), a.asarray(np.zeros((3, 2))), state,
                        a.asarray(r0))
        pitch = np.asarray(ff.planned_pitch(t), dtype=np.float64)
        np.testing.assert_allclose(pitch, C[0, 0] + dev @ C[1:, 0], rtol=1e-5, atol=1e-6)
        q = np.asarray(ff.joint_angles(ff.foot_targets(t), ff.planned_pitch(t)), dtype=np.float64)
        for h, k, an in ff.index:
            np.testing.assert_allclose(q[:, h] + q[:, k] + q[:, an] + pitch, 0.0, atol=1e-5)   # soles level
        out.append((q, np.asarray(ff.joint_targets(t), dtype=np.float64)))
    np.testing.assert_allclose(out[0][0], out[1][0], atol=1e-5)   # the pitched legs
    np.testing.assert_allclose(out[0][1], out[1][1], atol=2e-4)   # + the force offsets (float32 differences)
    go2 = make_feedforward(task_registry.get_cfgs("go2_jump")[0], 1, backend="numpy", kp=np.full(12, 40.0))
    with pytest.raises(ValueError, match="bipeds"):
        Feedforward(go2.gen, go2.ik, go2.nominal, go2.index, go2.default, centroidal_map=C)


def test_flight_swing_comes_to_rest_at_the_apex(robot_cfg):
    """The leg swings from its take-off offset to the landing offset and stops there at the apex with
    zero relative speed (smoothstep), so the swing kicks the whole-body CoM at no flight step."""
    fsm = SlipFSM(robot_cfg.slip, 1, robot_cfg.commands.jump_distance, backend="numpy")
    offsets, flight = [], []
    for _ in range(400):
        fsm.step(DT)
        offsets.append((fsm.p_m - fsm.p_f)[0, 0])
        flight.append(int(fsm.state[0]) == FLIGHT)
    r = whole_flights(flight)[0]
    speed = np.abs(np.diff(np.asarray(offsets)[r])) / DT   # the foot's x relative to the mass
    apex = int(round(float(fsm.t_apex[0]) / DT))
    assert speed[1:apex - 1].max() > 0.1, "the leg does not swing"
    assert speed[apex + 1:].max() < 1e-9, "the leg still swings after the apex"
    last = int(np.flatnonzero(speed > 1e-9)[-1])   # the swing's last moving step: slow, not at full speed
    assert speed[last] < 0.3 * speed.max(), "the swing stops with a kick at the apex"
    assert (np.diff(speed[last - 3: last + 1]) < 0).all(), "the swing does not slow into the apex"
