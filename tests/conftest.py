import importlib.util
import os

import pytest

from legged_srl.envs.go2.go2_config import Go2JumpCfg
from legged_srl.envs.x02.x02_config import X02JumpCfg

ROBOTS = {"x02": X02JumpCfg, "go2": Go2JumpCfg}
SCRIPTS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "scripts")


@pytest.fixture(params=sorted(ROBOTS))
def robot_cfg(request):
    return ROBOTS[request.param]()


def script(name):
    """A module of scripts/ (its main(argv) is the command line), loaded from its file."""
    spec = importlib.util.spec_from_file_location(f"scripts_{name}", os.path.join(SCRIPTS, f"{name}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
