"""Export of a trained policy to a NumPy-only folder for the robot controller."""
