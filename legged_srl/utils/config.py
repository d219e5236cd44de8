"""legged_gym-style nested config classes: helpers to turn them into dicts and back."""
import inspect


def by_joint_name(mapping, joint):
    """The value of ``mapping``'s longest key contained in the joint name ``joint`` ('' matches every
    joint), or None: the configs' joint-name tables (control.k_b_deg, control.attitude_servo)."""
    keys = [k for k in mapping if k in joint]
    return mapping[max(keys, key=len)] if keys else None


def _is_config(val):
    return inspect.isclass(val) or (hasattr(val, "__dict__") and type(val).__module__ != "builtins"
                                    and not callable(val))


def class_to_dict(obj):
    """Nested config class (or instance) -> plain dict (what gets saved as the resolved config)."""
    if not _is_config(obj):
        return obj
    out = {}
    for key in dir(obj):
        if key.startswith("_"):
            continue
        val = getattr(obj, key)
        if _is_config(val):
            out[key] = class_to_dict(val)
        elif callable(val):
            continue
        elif isinstance(val, (list, tuple)):
            out[key] = [class_to_dict(v) for v in val]
        else:
            out[key] = val
    return out


def plain(x):
    """Tuples -> lists and numpy scalars -> Python numbers, so a dict dumps as plain YAML."""
    if isinstance(x, dict):
        return {k: plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if hasattr(x, "item") and hasattr(x, "dtype"):
        return x.item()
    return x


def update_class_from_dict(obj, d):
    for key, val in d.items():
        attr = getattr(obj, key, None)
        if inspect.isclass(attr) and isinstance(val, dict):
            update_class_from_dict(attr, val)
        else:
            setattr(obj, key, val)


class BaseConfig:
    """Instantiating a config instantiates its nested classes, so a task's copy can be edited freely."""

    def __init__(self):
        self._init_members(self)

    @staticmethod
    def _init_members(obj):
        for key in dir(obj):
            if key.startswith("__"):
                continue
            var = getattr(obj, key)
            if inspect.isclass(var):
                inst = var()
                setattr(obj, key, inst)
                BaseConfig._init_members(inst)


# what train.py's flags change in the env (--cfg sim.dt=..., --feedforward, --disable_reward, any
# control.* or slip.* value) and what a rollout, an export or a resumed run must keep, since the
# feedforward and the control the policy learned against are made of them: a run's config.yaml
# records them. Of TRAINED_SECTIONS, every key the task's config has.
TRAINED_SETTINGS = (("sim", "dt"), ("rewards", "disabled"), ("commands", "jump_distance"))
TRAINED_SECTIONS = ("control", "slip")
# control options newer than some runs, at the value a run that predates them ran with (off)
OPTIONAL_CONTROL = {"force_feedforward": 0.0, "force_feedforward_states": [1]}


def trained_keys(env_cfg, settings=TRAINED_SETTINGS, sections=TRAINED_SECTIONS):
    """``settings`` and every (section, key) of env_cfg's ``sections``."""
    return tuple(settings) + tuple((s, k) for s in sections for k in dir(getattr(env_cfg, s)) if not k.startswith("_"))


# --resume continues the run's reward too (play.py and the export need none of it)
RESUMED_REWARD_SETTINGS = tuple(("rewards", k) for k in ("weights", "late_stage_iteration", "only_positive_rewards",
                                                       "tracking_kernel", "velocity_error_scale", "sigma_velocity",
                                                       "sigma_foot_pos", "sigma_body_pos"))


def trained_settings(env_cfg, run_cfg, doing, keep=(), settings=TRAINED_SETTINGS):
    """Set env_cfg's ``settings`` to the run's (run_cfg: its config.yaml), but those in ``keep``
    ("section.key" paths given on the command line), with a note for each that differs from the task's: an RL-only run
    (--feedforward none) rolled out, exported or resumed with the task's SLIP feedforward would get a
    motion it never trained with."""
    from ..slip.fsm import OPTIONAL_PARAMS

    trained = run_cfg.get("env") or {}
    for section, key in trained_keys(env_cfg, settings):
        ran = trained.get(section) or {}
        if f"{section}.{key}" in keep or not ran:
            continue
        if key in ran:
            value = ran[key]
        elif section == "slip" and key in OPTIONAL_PARAMS:   # a SLIP parameter newer than the run: it ran without it
            value = OPTIONAL_PARAMS[key]
        elif section == "control" and key in OPTIONAL_CONTROL:
            value = OPTIONAL_CONTROL[key]
        else:
            continue
        default = getattr(getattr(env_cfg, section), key)
        if section == "sim":
            value, default = float(value), float(default)
        elif isinstance(default, (list, tuple)):
            value, default = list(value), list(default)
        elif isinstance(default, dict):   # rewards.weights: {term: (early, late)}, lists in the YAML
            value = {k: list(v) if isinstance(v, (list, tuple)) else v for k, v in value.items()}
            default = {k: list(v) if isinstance(v, (list, tuple)) else v for k, v in default.items()}
        if value != default:
            print(f"note: the run trained with {section}.{key} = {value} (task default {default}); {doing} with it")
            setattr(getattr(env_cfg, section), key, value)
