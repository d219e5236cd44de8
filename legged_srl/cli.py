"""Command-line helpers shared by the scripts: one-line errors, legged_gym's flags, --cfg."""
import argparse
import math
import os
import sys

from .config import override


class ArgumentParser(argparse.ArgumentParser):
    """argparse that reports a bad flag in one line (no usage dump) and exits with code 2."""

    def error(self, message):
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        sys.exit(2)


def add_legged_gym_args(parser, task_default="x02_jump"):
    """legged_gym's flags, same names and meaning."""
    from .envs import task_registry

    parser.add_argument("--task", default=task_default, help=f"task name: {', '.join(task_registry.names())}")
    parser.add_argument("--num_envs", type=positive(int), help="number of parallel environments")
    parser.add_argument("--seed", type=positive(int, zero=True), help="random seed")
    parser.add_argument("--max_iterations", type=positive(int), help="PPO iterations to run")
    parser.add_argument("--resume", action="store_true", help="resume from a checkpoint of --load_run")
    parser.add_argument("--load_run", default="-1", help="run folder under logs/<experiment>/ (-1: latest)")
    parser.add_argument("--checkpoint", type=int, default=-1, help="checkpoint iteration (-1: latest)")
    parser.add_argument("--experiment_name", help="logs/<experiment_name>/ (default: the task's)")
    parser.add_argument("--run_name", help="suffix of the run folder")
    parser.add_argument("--headless", action="store_true", help="no viewer (always true for training)")
    parser.add_argument("--device", help="cpu, cuda or cuda:N (default: cuda:0 when available)")
    parser.add_argument("--sim", choices=("auto", "warp", "mujoco"), default="auto",
                        help="physics backend: warp (MuJoCo Warp) or mujoco (CPU); auto: warp on a GPU")
    return parser


def add_cfg_arg(parser, help="override a task config value, as in train.py (e.g. commands.jump_distance=[0.5,0.5])"):
    """--cfg SECTION.KEY=VALUE, repeatable; apply_overrides applies them."""
    parser.add_argument("--cfg", action="append", default=[], metavar="SECTION.KEY=VALUE", help=help)
    return parser


def positive(kind=int, zero=False):
    """An argparse type: a finite number > 0 (>= 0 with zero=True)."""
    def check(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number")
        if not math.isfinite(v) or v < 0 or (v == 0 and not zero):
            raise argparse.ArgumentTypeError(f"{text!r} must be a finite number {'>=' if zero else '>'} 0")
        return v
    return check


def apply_overrides(env_cfg, train_cfg, items, parser):
    """--cfg items onto the task (or, for a section only the PPO config has, the PPO) config;
    a bad one is the parser's one-line error."""
    for item in items:
        try:
            section = item.split(".", 1)[0]
            override(train_cfg if hasattr(train_cfg, section) and not hasattr(env_cfg, section) else env_cfg, item)
        except ValueError as e:
            parser.error(str(e))


def writable_dir(path, parser, what="logs"):
    """Create ``path`` (and its parents) or end with the parser's one-line error."""
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as e:
        hint = "; set LEGGED_SRL_LOGS to a writable folder" if what == "logs" else ""
        parser.error(f"cannot create the {what} folder {path} ({e.strerror or type(e).__name__}){hint}")
    return path


def writable_file(path, parser, flag):
    """``path`` if a file can be written there (its folder exists and is writable), else the parser's
    one-line error: checked before the work whose result goes there."""
    existed = os.path.exists(path)
    try:
        open(path, "a").close()
    except OSError as e:
        parser.error(f"{flag} {path}: cannot write a file there ({e.strerror or type(e).__name__})")
    if not existed:
        os.remove(path)
    return path


def device_of(name):
    """A --device value (default: cuda:0 when a GPU is present, else cpu); ValueError (one line) for
    one that is malformed or names a GPU this machine lacks."""
    import re

    import torch

    if name is None:
        return "cuda:0" if torch.cuda.is_available() else "cpu"
    if name != "cpu" and not re.fullmatch(r"cuda(:\d+)?", name):
        raise ValueError(f"--device {name!r}: accepted are cpu, cuda, cuda:N")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"--device {name}: no CUDA GPU here; use --device cpu")
    return name if name != "cuda" else "cuda:0"
