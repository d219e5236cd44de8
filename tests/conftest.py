import pytest

from legged_srl.envs.go2.go2_config import Go2JumpCfg
from legged_srl.envs.x02.x02_config import X02JumpCfg

ROBOTS = {"x02": X02JumpCfg, "go2": Go2JumpCfg}


@pytest.fixture(params=sorted(ROBOTS))
def robot_cfg(request):
    return ROBOTS[request.param]()
