"""Task registry (legged_gym pattern): a task name -> (env class, env cfg, train cfg)."""


class TaskRegistry:
    def __init__(self):
        self.tasks = {}

    def register(self, name, env_class, env_cfg, train_cfg):
        self.tasks[name] = (env_class, env_cfg, train_cfg)

    def names(self):
        return sorted(self.tasks)

    def _lookup(self, name, parser=None):
        if name not in self.tasks:
            msg = f"unknown task {name!r}; accepted: {', '.join(self.names())}"
            if parser is not None:
                parser.error(msg)  # one line on stderr, exit code 2
            raise KeyError(msg)
        return self.tasks[name]

    def get_cfgs(self, name, parser=None):
        """Fresh (env_cfg, train_cfg) instances of a task; runs log under the task's name unless its
        train config names an experiment."""
        _, env_cfg, train_cfg = self._lookup(name, parser)
        env, train = env_cfg(), train_cfg()
        if train.runner.experiment_name is None:
            train.runner.experiment_name = name
        return env, train

    def make_env(self, name, env_cfg, parser=None, **kwargs):
        """The task's env on env_cfg (legged_gym's make_env); with a parser, a config the env refuses
        (ValueError: a --cfg value, a missing scene) is the parser's one-line error, exit 2."""
        env_class = self._lookup(name, parser)[0]
        if parser is None:
            return env_class(env_cfg, **kwargs)
        try:
            return env_class(env_cfg, **kwargs)
        except ValueError as e:
            parser.error(str(e))
