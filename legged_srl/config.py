"""legged_gym-style nested config classes: to a dict (a run's config.yaml) and back, and --cfg edits."""
import inspect
import numbers


def by_joint_name(mapping, joint):
    """The value of ``mapping``'s longest key contained in the joint name ``joint`` ('' matches every
    joint), or None: the configs' joint-name tables (control.k_b_deg)."""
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


def restore(cfg, saved, path=""):
    """Set config object ``cfg`` to ``saved`` (a dict from ``class_to_dict``, e.g. a run's config.yaml)
    whole; ValueError (one line) for a key this config does not have (a run of an older version)."""
    for key, val in saved.items():
        where = f"{path}.{key}" if path else key
        if not hasattr(cfg, key):
            raise ValueError(f"has {where}, which this version's config does not: "
                             "a run of an older legged_srl; retrain it")
        old = getattr(cfg, key)
        if _is_config(old) and isinstance(val, dict):
            restore(old, val, where)
        else:
            setattr(cfg, key, val)


def override(cfg, item):
    """Apply one SECTION.KEY=VALUE (--cfg, a YAML value) to a config; the key must exist and the value
    be of its kind (a number for a number, a list of as many for a list). ValueError (one line) otherwise."""
    import yaml

    if "=" not in item or "." not in item.split("=", 1)[0]:
        raise ValueError(f"--cfg {item!r}: expected SECTION.KEY=VALUE")
    path, text = item.split("=", 1)
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ValueError(f"--cfg {item!r}: {text!r} is not a YAML value ({str(e).splitlines()[0]})") from None
    *sections, key = path.split(".")
    obj = cfg
    for i, sec in enumerate(sections):
        if not hasattr(obj, sec):
            raise ValueError(f"--cfg {item!r}: no config section {sec!r}")
        if isinstance(getattr(obj, sec), dict):
            # SECTION.DICT.NAME=VALUE sets one entry; the dict is copied, so the task's class-level
            # default stays as it is for other tasks
            if i != len(sections) - 1:
                raise ValueError(f"--cfg {item!r}: {sec!r} is a mapping; expected {'.'.join(sections[:i + 1])}.NAME=VALUE")
            mapping = getattr(obj, sec)
            if key in mapping:
                value = _of_kind(item, mapping[key], value)
            setattr(obj, sec, {**mapping, key: value})
            return
        obj = getattr(obj, sec)
    if not hasattr(obj, key) or _is_config(getattr(obj, key)):
        raise ValueError(f"--cfg {item!r}: {'.'.join(sections)} has no key {key!r}")
    setattr(obj, key, _of_kind(item, getattr(obj, key), value))


def _is_number(x):
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def _of_kind(item, old, value):
    """``value`` checked against the kind of the value it replaces (None: anything)."""
    if _is_number(old):
        if isinstance(value, str):
            try:
                value = float(value)   # YAML reads 1e-4 (no dot) as a string
            except ValueError:
                pass
        if not _is_number(value):
            raise ValueError(f"--cfg {item!r}: takes a number, not {value!r}")
    elif isinstance(old, bool) and not isinstance(value, bool):
        raise ValueError(f"--cfg {item!r}: takes true or false, not {value!r}")
    elif isinstance(old, str) and not isinstance(value, str):
        raise ValueError(f"--cfg {item!r}: takes a name, not {value!r}")
    elif isinstance(old, dict) and not isinstance(value, dict):
        raise ValueError(f"--cfg {item!r}: takes a mapping {{NAME: VALUE}}, not {value!r}")
    elif isinstance(old, (list, tuple)) and old:
        if not isinstance(value, (list, tuple)) or len(value) != len(old):
            raise ValueError(f"--cfg {item!r}: takes a list of {len(old)}, like {list(old)}, not {value!r}")
        if all(_is_number(v) for v in old) and not all(_is_number(v) for v in value):
            raise ValueError(f"--cfg {item!r}: takes a list of {len(old)} numbers, not {value!r}")
    return value
