"""X02-lite jump env: the base env as it is; the task lives in its config."""
from ..base.legged_robot import LeggedRobot


class X02Jump(LeggedRobot):
    pass
