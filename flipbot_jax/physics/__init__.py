"""The simulated paper stack: MJCF, scene mapping, camera, gripper motion and the physics
backends (C MuJoCo, MJX's JAX pipeline, MuJoCo Warp) behind one interface."""
