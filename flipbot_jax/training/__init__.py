"""Training: config and presets, the one training function, runs and sweeps, checkpoints."""
