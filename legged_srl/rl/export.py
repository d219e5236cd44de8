"""Policy export: one self-contained ``policy.onnx`` (normalizer inside, dynamic batch, metadata)
and a human-readable ``deploy.yaml`` with the same facts. Together they are a deploy bundle."""
import copy
import json
import os

import torch

from deploy.runtime import BUNDLE_VERSION, META_KEY, load_metadata

from .. import observation
from ..config import class_to_dict, plain
from ..sim.model import model_facts, nominal_tracking_error



class _Policy(torch.nn.Module):
    """obs -> deterministic action: the actor's normalizer, MLP and mean output."""

    def __init__(self, actor):
        super().__init__()
        self.obs_normalizer = copy.deepcopy(actor.obs_normalizer).cpu().eval()
        self.mlp = copy.deepcopy(actor.mlp).cpu().eval()
        self.out = (actor.distribution.as_deterministic_output_module() if actor.distribution is not None
                    else torch.nn.Identity())

    def forward(self, obs):
        return self.out(self.mlp(self.obs_normalizer(obs)))


def bundle_facts(env, task):
    """Everything the runtime needs, from the env (its config and model)."""
    cfg = env.cfg
    facts = model_facts(env.model, cfg)
    gen = env.ff.gen
    calib = getattr(gen, "calib_lean", None)
    slip = class_to_dict(cfg.slip)
    return {
        "bundle_version": BUNDLE_VERSION,
        "task": task,
        "robot": os.path.dirname(cfg.asset.scene),
        "scene": cfg.asset.scene,
        **facts,
        "k_b": env.k_b.cpu().tolist(),
        "control_dt": float(cfg.control.control_dt),
        "sim_dt": float(cfg.sim.dt),
        "feedforward": cfg.control.feedforward,
        "resync_touchdown": bool(cfg.control.resync_touchdown),
        "force_feedforward": env.ff.force_feedforward,
        "stance_attitude_gain": list(env.ff.attitude_gain),
        # the joint offsets' window and the model's own error over it at the robot's 1 kHz PD
        "offset_window": None if env.offsets is None else [env.offsets.start, env.offsets.end],
        "offset_nominal": None if env.offsets is None else nominal_tracking_error(
            cfg, env.model, (env.offsets.start, env.offsets.end)).tolist(),
        "jump_distance": [float(v) for v in cfg.commands.jump_distance],
        "observation": observation.declaration(env.num_actions),
        "obs_dim": env.n_obs,
        "action_dim": env.num_actions,
        "foot_sites": list(cfg.asset.foot_sites),
        "slip": {k: (list(v) if isinstance(v, tuple) else v) for k, v in slip.items()},
        "slip_calibration": None if calib is None else {
            "lean": gen.calib_lean.tolist(), "distance": gen.calib_distance.tolist(),
            "cycle_time": gen.calib_cycle_time.tolist()},
        "slip_com_shift": None if env.ff.com_shift is None else env.ff.com_shift.tolist(),
        "slip_centroidal_map": None if env.ff.centroidal_map is None else env.ff.centroidal_map.tolist(),
        "ik": class_to_dict(cfg.ik),
        "max_pitch_deg": float(cfg.termination.max_pitch_deg),
        "max_roll_deg": float(cfg.termination.max_roll_deg),
    }


def export_bundle(actor, env, task, out_dir):
    """Write out_dir/policy.onnx (+ metadata) and out_dir/deploy.yaml; return the facts."""
    import onnx
    import yaml

    os.makedirs(out_dir, exist_ok=True)
    facts = bundle_facts(env, task)
    std = action_std(actor)
    if std is not None:   # not used to act: the exploration noise a fine-tune (train.py --init_from) resumes with
        facts["action_std"] = std.tolist()
    policy = _Policy(actor)
    path = os.path.join(out_dir, "policy.onnx")
    dummy = torch.zeros(1, env.n_obs)
    torch.onnx.export(policy, (dummy,), path, dynamo=False, opset_version=17, input_names=["obs"],
                      output_names=["actions"], dynamic_axes={"obs": {0: "batch"}, "actions": {0: "batch"}})
    model = onnx.load(path)
    meta = {META_KEY: json.dumps(facts), "robot": facts["robot"], "task": task,
            "joint_names": ",".join(facts["joint_names"]), "obs_dim": str(env.n_obs), "control_dt": str(facts["control_dt"])}
    del model.metadata_props[:]
    for k, v in meta.items():
        model.metadata_props.add(key=k, value=v)
    onnx.save_model(model, path, save_as_external_data=False)
    onnx.checker.check_model(path)
    with open(os.path.join(out_dir, "deploy.yaml"), "w") as f:
        f.write("# legged_srl deploy bundle: the facts inside policy.onnx's metadata, for people.\n")
        yaml.safe_dump(plain(facts), f, sort_keys=False, default_flow_style=None, width=120)
    return facts


def action_std(actor):
    """The actor's exploration standard deviation per action (None without a Gaussian distribution)."""
    d = actor.distribution
    if hasattr(d, "std_param"):
        return d.std_param.detach().cpu()
    if hasattr(d, "log_std_param"):
        return d.log_std_param.detach().exp().cpu()
    return None


def load_bundle_actor(actor, env, task, bundle_dir):
    """Set ``actor`` (observation normalizer, MLP, exploration std) from a bundle's policy.onnx, to
    fine-tune a shipped policy: the inverse of ``export_bundle``. The bundle must be of the same robot,
    joints, observation and network shape (another task of the robot is fine); ValueError (one line)
    otherwise. The critic is not in a bundle and starts fresh; the normalizer keeps adapting from the
    bundle's statistics; the std is the bundle's where it carries one (``action_std``, bundles exported
    since), else the run's ``policy.init_noise_std``."""
    import onnx
    from onnx import numpy_helper

    path = os.path.join(bundle_dir, "policy.onnx")
    if not os.path.isfile(path):
        raise ValueError(f"--init_from {bundle_dir}: no policy.onnx there (a bundle folder, e.g. deploy/policies/{task})")
    facts = load_metadata(path)
    ours = json.loads(json.dumps(bundle_facts(env, task)))   # as the metadata stores them
    for key in ("robot", "joint_names", "obs_dim", "action_dim", "observation"):
        if facts.get(key) != ours[key]:
            raise ValueError(f"--init_from {bundle_dir}: its {key} ({facts.get(key)}) is not this run's ({ours[key]})")
    model = onnx.load(path)
    weights = {i.name: torch.from_numpy(numpy_helper.to_array(i).copy()) for i in model.graph.initializer}
    mlp = {k[len("mlp."):]: v for k, v in weights.items() if k.startswith("mlp.")}
    norm = actor.obs_normalizer
    # (x - mean) / (std + eps): the export folds std + eps into the Div node's constant
    div = [n for n in model.graph.node if n.op_type == "Div"]
    if not hasattr(norm, "_mean") or "obs_normalizer._mean" not in weights or len(div) != 1 or div[0].input[1] not in weights:
        raise ValueError(f"--init_from {bundle_dir}: its policy.onnx and this run's actor do not both normalize observations")
    try:
        actor.mlp.load_state_dict(mlp)
    except RuntimeError as e:
        raise ValueError(f"--init_from {bundle_dir}: its network does not fit this run's actor ({str(e).splitlines()[0][:120]})")
    with torch.no_grad():
        std = weights[div[0].input[1]] - norm.eps
        norm._mean.copy_(weights["obs_normalizer._mean"])
        norm._std.copy_(std)
        norm._var.copy_(std ** 2)
        norm.count.fill_(10 ** 9)   # a long history: new samples move the statistics little
        d, std = actor.distribution, facts.get("action_std")
        if std is not None and hasattr(d, "std_param"):
            d.std_param.copy_(torch.tensor(std))
        elif std is not None and hasattr(d, "log_std_param"):
            d.log_std_param.copy_(torch.tensor(std).log())
    return facts
