"""Tasks: importing this package registers every task with the task registry."""
from ..utils.task_registry import task_registry
from .go2.go2_config import Go2JumpCfg, Go2JumpCfgPPO, Go2JumpRandomCfg
from .x02.x02_config import X02JumpCfg, X02JumpCfgPPO, X02JumpRandomCfg

task_registry.register("x02_jump", None, X02JumpCfg, X02JumpCfgPPO)
task_registry.register("x02_jump_random", None, X02JumpRandomCfg, X02JumpCfgPPO)
task_registry.register("go2_jump", None, Go2JumpCfg, Go2JumpCfgPPO)
task_registry.register("go2_jump_random", None, Go2JumpRandomCfg, Go2JumpCfgPPO)
