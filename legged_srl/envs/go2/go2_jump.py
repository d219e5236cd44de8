"""Go2 jump env: the base env as it is; the task lives in its config."""
from ..base.legged_robot import LeggedRobot


class Go2Jump(LeggedRobot):
    pass
