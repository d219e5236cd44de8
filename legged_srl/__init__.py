"""legged_srl: SLIP-model feedforward + PPO feedback (SRL) for legged robot jumping."""
import os

ROOT_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RESOURCES_DIR = os.path.join(ROOT_DIR, "resources")
ROBOTS_DIR = os.path.join(RESOURCES_DIR, "robots")
LOGS_DIR = os.environ.get("LEGGED_SRL_LOGS", os.path.join(ROOT_DIR, "logs"))  # where runs and evaluations go

__version__ = "0.1.0"
