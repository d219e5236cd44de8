"""Simulator backends behind one interface: MuJoCo Warp (GPU) and native MuJoCo (CPU)."""
from .model import load_model, default_qpos, model_facts

__all__ = ["load_model", "default_qpos", "model_facts"]
