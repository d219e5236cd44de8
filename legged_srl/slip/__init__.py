"""The SLIP reference (paper §3.2): six-state FSM, the cosine-oscillator ablation, and the
feedforward that turns either into joint targets through the IK."""
from .fsm import SlipFSM, SlipTargets, STATES
from .oscillator import CosineOscillator
from .feedforward import Feedforward

__all__ = ["SlipFSM", "SlipTargets", "STATES", "CosineOscillator", "Feedforward"]
