"""The deploy runtime: a policy bundle (policy.onnx + deploy.yaml) driving a robot.

Needs numpy and onnxruntime only (plus the pure-Python ``legged_srl.slip``, ``legged_srl.ik``,
``legged_srl.observation`` and ``legged_srl.math``, which run on numpy: the feedforward and the
observation are the very code used in training, not a copy). No torch, warp or rsl_rl.

Per control step (100 Hz) ``step`` takes sensor-like inputs — IMU orientation and gyro, joint
encoders, a base-velocity estimate — runs the SLIP FSM + IK feedforward and the policy, and returns
joint position targets clamped to the joint ranges. ``torques`` is the joint PD for the 1 kHz loop,
clamped to the torque limits. Non-finite or out-of-range inputs switch that robot to a damping
mode (zero stiffness, damping only) until ``reset``, like a real robot's safety state.
"""
import json
import math

import numpy as np

from legged_srl import observation
from legged_srl.math import Arrays, quat_to_rpy
from legged_srl.slip import CosineOscillator, Feedforward, SlipFSM
from legged_srl.slip.feedforward import legs
from legged_srl.slip.offsets import JointOffsets

META_KEY = "legged_srl"
BUNDLE_VERSION = 4   # the metadata format this runtime reads (rl/export.py writes it)


class BundleError(ValueError):
    """A bundle that cannot drive this robot, or inputs that do not fit it (one-line reason)."""


def load_metadata(onnx_path):
    import onnx

    try:
        model = onnx.load(onnx_path, load_external_data=False)
    except Exception as e:  # noqa: BLE001  (any parse failure is a corrupt bundle)
        raise BundleError(f"{onnx_path}: not a readable ONNX file ({type(e).__name__})")
    meta = {p.key: p.value for p in model.metadata_props}
    if META_KEY not in meta:
        raise BundleError(f"{onnx_path}: no '{META_KEY}' metadata; export it with scripts/play.py")
    facts = json.loads(meta[META_KEY])
    if facts.get("bundle_version") != BUNDLE_VERSION:
        raise BundleError(f"{onnx_path}: bundle format {facts.get('bundle_version')}, this runtime reads "
                          f"{BUNDLE_VERSION}; re-export it with scripts/play.py")
    return facts


class SrlRuntime:
    def __init__(self, bundle_dir, joint_names=None, robot=None, num_robots=1, damping_kd=None, seed=0):
        """joint_names: the robot's joint order (mapped by name); robot: its name, checked against the bundle."""
        import onnxruntime as ort

        path = f"{bundle_dir}/policy.onnx"
        self.meta = m = load_metadata(path)
        if robot is not None and m["robot"] != robot:
            raise BundleError(f"bundle is for robot {m['robot']!r}, not {robot!r}")
        names = list(m["joint_names"])
        self.n = len(names)
        if joint_names is not None:
            joint_names = list(joint_names)
            if sorted(joint_names) != sorted(names):
                missing = sorted(set(names) - set(joint_names))
                extra = sorted(set(joint_names) - set(names))
                raise BundleError(f"bundle joints do not match the robot: missing {missing}, unexpected {extra}")
            self.to_bundle = np.array([joint_names.index(nm) for nm in names])   # robot order -> bundle order
            self.to_robot = np.argsort(self.to_bundle)
        else:
            self.to_bundle = self.to_robot = np.arange(self.n)
        dim = observation.obs_dim(self.n)
        declared = [(t["name"], t["size"]) for t in m["observation"]]
        ours = [(t["name"], t["size"]) for t in observation.declaration(self.n)]
        if declared != ours or m["obs_dim"] != dim:
            raise BundleError(f"bundle observation {declared} (dim {m['obs_dim']}) does not match this runtime's {ours} (dim {dim})")
        self.session = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
        inp = self.session.get_inputs()[0]
        if inp.shape[-1] != dim:
            raise BundleError(f"policy.onnx takes {inp.shape[-1]} observations, the declaration {dim}")
        self.num = int(num_robots)
        self.dt = float(m["control_dt"])
        f = lambda k: np.asarray(m[k], dtype=np.float64)  # noqa: E731
        self.default, self.k_b = f("default_joint_pos"), f("k_b")
        self.lower, self.upper = f("joint_lower"), f("joint_upper")
        self.kp, self.kd, self.tau_max = f("kp"), f("kd"), f("torque_limit")
        self.damping_kd = self.kd if damping_kd is None else np.full(self.n, float(damping_kd))
        self.max_tilt = math.radians(max(m["max_pitch_deg"], m["max_roll_deg"])) * 2
        try:
            self.ff = self._feedforward(m, seed)
        except (ValueError, KeyError) as e:
            raise BundleError(f"bundle's SLIP/IK parameters are unusable: {e}")
        window = m.get("offset_window")   # absent in bundles before it: no offsets measured
        self.offsets = None if window is None else JointOffsets(Arrays("numpy"), self.num, window, m["offset_nominal"])
        self.steps = np.zeros(self.num)   # control steps since each robot's reset
        self.damping = np.zeros(self.num, dtype=bool)
        self.last_target = np.tile(self.default, (self.num, 1))   # bundle order; the damping mode holds it
        self.has_target = np.zeros(self.num, dtype=bool)          # a valid target since the start
        self.last_obs = None
        # the feedforward applied at the last step: the observation's a_ff, as in training (the env
        # builds its observation after its step); the stand pose after a reset
        self.a_ff = np.tile(self.default, (self.num, 1))
        # sim2sim only (0 on a robot): uniform noise on the observation, this times the declaration's
        # training noise, to check how a policy copes with noisy sensors
        self.obs_noise_level = 0.0
        self._noise_rng = np.random.default_rng(seed)

    def _feedforward(self, m, seed):
        cal = m["slip_calibration"]
        dist = tuple(m["jump_distance"])
        if m["feedforward"] == "oscillator":
            gen = CosineOscillator(m["slip"], self.num, dist, backend="numpy", seed=seed)
        else:
            table = None if cal is None else (cal["lean"], cal["distance"], cal["cycle_time"])
            gen = SlipFSM(m["slip"], self.num, dist, backend="numpy", seed=seed, calibration=table)
        ik, nominal, index = legs(m["ik"], m["joint_names"], self.default)
        self.use_ff = m["feedforward"] != "none"
        return Feedforward(gen, ik, nominal, index, self.default, m["slip_com_shift"], kp=self.kp,
                           force_feedforward=m["force_feedforward"], stance_attitude_gain=m["stance_attitude_gain"],
                           centroidal_map=m.get("slip_centroidal_map"))   # absent in bundles before it: level trunk

    def reset(self, robot_ids=None, com_x=0.0):
        """Start a jump sequence: the SLIP at rest with the CoM at com_x; leave damping mode."""
        ids = np.arange(self.num) if robot_ids is None else np.asarray(robot_ids)
        self.ff.gen.reset(ids, foot_x=com_x, ground_height=0.0)
        self.damping[ids] = False
        self.steps[ids] = 0
        self.a_ff[ids] = self.default
        if self.offsets is not None:
            mask = np.zeros(self.num, dtype=bool)
            mask[ids] = True
            self.offsets.reset(mask)

    def _inputs(self, **arrays):
        """The inputs as (num_robots, size) float64 arrays; BundleError naming any of the wrong size."""
        sizes = {"imu_quat": 4, "gyro": 3, "lin_vel_base": 3, "q": self.n, "dq": self.n, "target": self.n}
        out = []
        for name, x in arrays.items():
            a = np.atleast_2d(np.asarray(x, dtype=np.float64))
            if a.shape != (self.num, sizes[name]):
                raise BundleError(f"{name} has shape {np.shape(x)}; this runtime takes ({self.num}, {sizes[name]})"
                                  + (f" or ({sizes[name]},)" if self.num == 1 else ""))
            out.append(a)
        return out

    def _valid(self, quat, roll, pitch, gyro, lin_vel, q, dq):
        finite = np.isfinite(quat).all(-1) & np.isfinite(gyro).all(-1) & np.isfinite(lin_vel).all(-1) \
            & np.isfinite(q).all(-1) & np.isfinite(dq).all(-1)
        with np.errstate(invalid="ignore"):
            norm_ok = np.abs(np.linalg.norm(quat, axis=-1) - 1) < 0.1
            margin = 0.2
            in_range = ((q >= self.lower - margin) & (q <= self.upper + margin)).all(-1)
            upright = (np.abs(roll) < self.max_tilt) & (np.abs(pitch) < self.max_tilt)
            speed_ok = (np.abs(dq) < 100.0).all(-1) & (np.abs(gyro) < 50.0).all(-1)
        return finite & norm_ok & in_range & upright & speed_ok

    def step(self, imu_quat, gyro, lin_vel_base, q, dq, touchdown=None, landing_height=None):
        """One control step. Inputs (num_robots, ...) or single-robot vectors, joints in the robot's order;
        touchdown: (num_robots,) the robot's feet are down (contact sensors or an estimate), which
        re-synchronizes the SLIP's landing when the bundle was trained so; landing_height:
        (num_robots,) ground height where the current jump lands, in m (terrain perception; the box
        jump), None: flat ground. Returns joint position targets in the robot's order; a robot in
        damping mode gets its last valid targets (its measured angles where it had none)."""
        one = np.ndim(q) == 1
        quat, gyro, lin_vel, q, dq = self._inputs(imu_quat=imu_quat, gyro=gyro, lin_vel_base=lin_vel_base, q=q, dq=dq)
        q, dq = q[:, self.to_bundle], dq[:, self.to_bundle]
        roll, pitch, _ = quat_to_rpy(np.nan_to_num(quat))   # the IMU's tilt: the checks, the attitude gain
        self.damping |= ~self._valid(quat, roll, pitch, gyro, lin_vel, q, dq)
        if touchdown is not None and self.meta["resync_touchdown"] and hasattr(self.ff.gen, "touchdown"):
            self.ff.gen.touchdown = np.atleast_1d(np.asarray(touchdown, dtype=bool))
        if landing_height is not None and hasattr(self.ff.gen, "landing_height"):
            self.ff.gen.landing_height = np.broadcast_to(np.asarray(landing_height, dtype=np.float64), (self.num,)).copy()
        if hasattr(self.ff.gen, "robot_vx"):
            self.ff.gen.robot_vx = lin_vel[:, 0]   # the estimator's forward speed: foot placement, distance feedback
        self.ff.attitude = np.stack([roll, pitch], -1)
        _, a_ff = self.ff.step(self.dt)
        if not self.use_ff:
            a_ff = np.tile(self.default, (self.num, 1))
        values = observation.term_values(quat, lin_vel, gyro, q, dq, self.a_ff)
        noise = None
        if self.obs_noise_level:
            noise = self.obs_noise_level * self._noise_rng.uniform(-1.0, 1.0, (len(q), observation.obs_dim(self.n)))
        obs = np.nan_to_num(observation.build(values, self.n, noise=noise), nan=0.0, posinf=0.0, neginf=0.0).astype(np.float32)
        self.last_obs = obs
        a_fb = np.clip(self.session.run(None, {"obs": obs})[0].astype(np.float64), -1.0, 1.0)
        target = np.clip(a_ff + self.k_b * a_fb, self.lower, self.upper)
        self.a_ff = a_ff
        if self.offsets is not None:
            target = self.offsets.correct(self.steps, q, target, self.lower, self.upper)
        self.steps += 1
        measured = np.clip(np.where(np.isfinite(q), q, self.default), self.lower, self.upper)
        hold = np.where(self.has_target[:, None], self.last_target, measured)
        self.last_target = np.where(self.damping[:, None], hold, target)
        self.has_target |= ~self.damping
        out = self.last_target[:, self.to_robot]
        return out[0] if one else out

    def torques(self, target, q, dq, clamp=True):
        """Joint PD (run at 1 kHz) in the robot's order, clamped to the torque limits (clamp=False:
        the PD's demand before the clamp); damping mode: tau = -kd dq (0 for a non-finite dq)."""
        one = np.ndim(target) == 1
        target, q, dq = (a[:, self.to_bundle] for a in self._inputs(target=target, q=q, dq=dq))
        tau = self.kp * (target - q) - self.kd * dq
        tau = np.where(self.damping[:, None], -self.damping_kd * np.where(np.isfinite(dq), dq, 0.0), tau)
        tau = np.where(np.isfinite(tau), tau, 0.0)
        if clamp:
            tau = np.clip(tau, -self.tau_max, self.tau_max)
        tau = tau[:, self.to_robot]
        return tau[0] if one else tau
