"""PPO on rsl-rl-lib's extension points: runner, presets, checkpoints and run configs, ONNX export."""
