"""Evaluation: the paper's metrics, the sim2sim loop, figures, curves, video and the paper-table driver."""
