"""Command-line helpers shared by the scripts: one-line errors, legged_gym's flags."""
import argparse
import sys


class ArgumentParser(argparse.ArgumentParser):
    """argparse that reports a bad flag in one line (no usage dump) and exits with code 2."""

    def error(self, message):
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        sys.exit(2)


def add_legged_gym_args(parser, task_default="x02_jump"):
    """legged_gym's flags, same names and meaning."""
    parser.add_argument("--task", default=task_default, help="task name (see --help for the list)")
    parser.add_argument("--num_envs", type=int, help="number of parallel environments")
    parser.add_argument("--seed", type=int, help="random seed")
    parser.add_argument("--max_iterations", type=int, help="PPO iterations to run")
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
    """An argparse type: a number > 0 (>= 0 with zero=True)."""
    def check(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number")
        if v < 0 or (v == 0 and not zero):
            raise argparse.ArgumentTypeError(f"{text!r} must be {'>=' if zero else '>'} 0")
        return v
    return check


def override(cfg, item):
    """Apply one SECTION.KEY=VALUE (--cfg) to a task config (the key must exist)."""
    import yaml

    if "=" not in item or "." not in item.split("=", 1)[0]:
        raise ValueError(f"--cfg {item!r}: expected SECTION.KEY=VALUE")
    path, text = item.split("=", 1)
    *sections, key = path.split(".")
    obj = cfg
    for i, sec in enumerate(sections):
        if not hasattr(obj, sec):
            raise ValueError(f"--cfg {item!r}: no config section {sec!r}")
        if isinstance(getattr(obj, sec), dict):
            # SECTION.DICT.NAME=VALUE sets one entry (a new name too: rewards.weights.body_pos=[1,1]);
            # the dict is copied, so the task's class-level default stays as it is for other tasks
            if i != len(sections) - 1:
                raise ValueError(f"--cfg {item!r}: {sec!r} is a mapping; expected {'.'.join(sections[:i + 1])}.NAME=VALUE")
            setattr(obj, sec, {**getattr(obj, sec), key: yaml.safe_load(text)})
            return
        obj = getattr(obj, sec)
    if not hasattr(obj, key):
        raise ValueError(f"--cfg {item!r}: {'.'.join(sections)} has no key {key!r}")
    value, old = yaml.safe_load(text), getattr(obj, key)
    if isinstance(old, (int, float)) and not isinstance(old, bool) and isinstance(value, str):
        try:
            value = float(value)   # YAML reads 1e-4 (no dot) as a string
        except ValueError:
            raise ValueError(f"--cfg {item!r}: {path} takes a number, not {text!r}")
    setattr(obj, key, value)


def apply_overrides(env_cfg, train_cfg, items, parser):
    """--cfg items onto the task (or, for a section only the PPO config has, the PPO) config;
    a bad one is the parser's one-line error."""
    for item in items:
        try:
            section = item.split(".", 1)[0]
            override(train_cfg if hasattr(train_cfg, section) and not hasattr(env_cfg, section) else env_cfg, item)
        except ValueError as e:
            parser.error(str(e))
