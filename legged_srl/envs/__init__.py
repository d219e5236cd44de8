"""Tasks: importing this package registers every task with the task registry."""
from ..utils.task_registry import task_registry
from .go2.go2_config import Go2BoxJumpCfg, Go2JumpCfg, Go2JumpCfgPPO, Go2JumpRandomCfg
from .go2.go2_jump import Go2Jump
from .x02.x02_config import X02JumpCfg, X02JumpCfgPPO, X02JumpRandomCfg
from .x02.x02_jump import X02Jump

task_registry.register("x02_jump", X02Jump, X02JumpCfg, X02JumpCfgPPO)
task_registry.register("x02_jump_random", X02Jump, X02JumpRandomCfg, X02JumpCfgPPO)
task_registry.register("go2_jump", Go2Jump, Go2JumpCfg, Go2JumpCfgPPO)
task_registry.register("go2_jump_random", Go2Jump, Go2JumpRandomCfg, Go2JumpCfgPPO)
task_registry.register("go2_box_jump", Go2Jump, Go2BoxJumpCfg, Go2JumpCfgPPO)
