"""Runs on disk: logs/<experiment>/<date_time>_<run_name>/ with model_<it>.pt checkpoints and the
run's config.yaml, which is the run: --resume, play.py and the export load it whole and apply the
command line on top."""
import glob
import os
import re

from ..config import class_to_dict, plain, restore

RUN_CONFIG = "config.yaml"


def write_run_config(run_dir, task, env_cfg, train_cfg, **extra):
    import yaml

    os.makedirs(run_dir, exist_ok=True)
    with open(os.path.join(run_dir, RUN_CONFIG), "w") as f:
        yaml.safe_dump({"task": task, "env": plain(class_to_dict(env_cfg)), "train": plain(class_to_dict(train_cfg)),
                        **plain(extra)}, f, sort_keys=False)


def read_run_config(run_dir):
    """The run's config.yaml as train.py wrote it ({} when it has none)."""
    import yaml

    path = os.path.join(run_dir, RUN_CONFIG)
    if not os.path.isfile(path):
        return {}
    with open(path) as f:
        return yaml.safe_load(f) or {}


def load_run(run_dir, task, env_cfg, train_cfg):
    """Set env_cfg and train_cfg to the run's config whole; return the config. ValueError (one line)
    for a run without one, of another task, or written by an older version."""
    run = read_run_config(run_dir)
    where = os.path.join(run_dir, RUN_CONFIG)
    if not all(isinstance(run.get(k), dict) for k in ("env", "train", "model_facts")):
        raise ValueError(f"{where}: no config written by this version's train.py (env, train and model_facts sections)")
    if run.get("task") != task:
        raise ValueError(f"{where}: the run is of task {run.get('task')!r}, not {task!r}")
    try:
        restore(env_cfg, run["env"])
        restore(train_cfg, run["train"])
    except ValueError as e:
        raise ValueError(f"{where} {e}") from None
    if "centroidal" not in run["env"].get("slip", {}):   # a run from before the centroidal plan: a level trunk
        env_cfg.slip.centroidal = False
    return run


def check_checkpoint(path):
    """Raise ValueError (one line) unless ``path`` is an rsl_rl checkpoint."""
    import torch

    try:
        d = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # noqa: BLE001  (pickle, zip and IO errors alike mean a bad file)
        raise ValueError(f"checkpoint {path} could not be loaded ({type(e).__name__}: {str(e).splitlines()[0][:100]})")
    if not isinstance(d, dict) or "actor_state_dict" not in d:
        raise ValueError(f"checkpoint {path} could not be loaded: no actor_state_dict (not an rsl_rl checkpoint)")
    return d


def find_checkpoint(log_root, load_run=-1, checkpoint=-1):
    """logs/<experiment>/<run>/model_<it>.pt: the latest run and checkpoint unless named."""
    if not os.path.isdir(log_root):
        raise ValueError(f"no runs under {log_root}")
    runs = sorted(d for d in os.listdir(log_root) if os.path.isdir(os.path.join(log_root, d)))
    if str(load_run) in ("-1", "None", ""):
        with_models = [r for r in runs if glob.glob(os.path.join(log_root, r, "model_*.pt"))]
        if not with_models:
            raise ValueError(f"no checkpoint (model_*.pt) in any run under {log_root}")
        run = with_models[-1]
    elif str(load_run) in runs:
        run = str(load_run)
    else:
        raise ValueError(f"--load_run {load_run!r} not found under {log_root}; runs: {', '.join(runs[-5:]) or 'none'}")
    run_dir = os.path.join(log_root, run)
    models = glob.glob(os.path.join(run_dir, "model_*.pt"))
    its = sorted(int(re.findall(r"model_(\d+)\.pt", os.path.basename(m))[0]) for m in models)
    if str(checkpoint) in ("-1", "None", ""):
        if not its:
            raise ValueError(f"no checkpoint (model_*.pt) in {run_dir}")
        return os.path.join(run_dir, f"model_{its[-1]}.pt")
    path = os.path.join(run_dir, f"model_{checkpoint}.pt")
    if not os.path.isfile(path):
        raise ValueError(f"--checkpoint {checkpoint} not found in {run_dir}; checkpoints: {its[-5:]}")
    return path
