"""The tasks: one env class, a config per task, registered by name."""
from .base.legged_robot import LeggedRobot
from .base.legged_robot_config import LeggedRobotCfgPPO
from .go2.go2_config import Go2BoxJumpCfg, Go2JumpCfg, Go2JumpCfgPPO, Go2JumpRandomCfg
from .registry import TaskRegistry
from .x02.x02_config import X02JumpCfg, X02JumpRandomCfg

task_registry = TaskRegistry()
task_registry.register("x02_jump", LeggedRobot, X02JumpCfg, LeggedRobotCfgPPO)
task_registry.register("x02_jump_random", LeggedRobot, X02JumpRandomCfg, LeggedRobotCfgPPO)
task_registry.register("go2_jump", LeggedRobot, Go2JumpCfg, Go2JumpCfgPPO)
task_registry.register("go2_jump_random", LeggedRobot, Go2JumpRandomCfg, Go2JumpCfgPPO)
task_registry.register("go2_box_jump", LeggedRobot, Go2BoxJumpCfg, Go2JumpCfgPPO)
