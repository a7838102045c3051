"""The swipe primitive: the paper's coarse-to-fine exploration, as one pure function.

1. the sheets settle on the stack while the gripper hovers;
2. a 60x60 depth crop around the sheet corner is ray cast (metres, z-depth);
3. the gripper descends to the surface estimated from depth plus a tolerance, the finger is
   pressurised and presses into the stack, rubs a few millimetres towards the spine, settles;
4. the six F/T channels (N, N*m, sensor frame) are averaged over the last readings.
Every phase is a fixed-length `lax.scan`; the function is jitted (and vmapped) by its caller.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct
from mujoco import mjx

from flipbot_jax import depth as depth_lib
from flipbot_jax import schedule
from flipbot_jax.scene import SceneParams
from flipbot_jax.sim import Simulator


@struct.dataclass
class Observation:
    depth: Any   # (res, res) float32 z-depth of the crop, metres
    ft: Any      # (6,) float32 fx, fy, fz (N), mx, my, mz (N*m), sensor frame


@struct.dataclass
class SwipeResult:
    data: mjx.Data     # physics state after the swipe (the attempt continues from it)
    obs: Observation
    end_pose: Any      # (3,) wrist targets at the end of the swipe
    diverged: Any      # bool


def swipe(sim: Simulator, m: mjx.Model, p: SceneParams, key: jax.Array) -> SwipeResult:
    """Settle, look, touch, rub, sense. Noise comes from `key`; nothing is NaN on return."""
    motion, cam = sim.cfg.motion, sim.cfg.camera
    key_depth, key_ft = jax.random.split(key)
    d = sim.initial_data(m, p)
    d, ft_free, _ = sim.rollout(m, d, schedule.settle_controls(motion, jnp))

    depth = sim.depth_image(m, d)
    depth = depth + p.depth_noise_std_m * jax.random.normal(key_depth, depth.shape)
    surface = depth_lib.surface_estimate(depth, cam, jnp)

    ctrls, end_pose = schedule.swipe_controls(surface, sim.cfg.geometry.pad_radius_m,
                                              p.pad_offset_m, motion, jnp)
    d, ft, _ = sim.rollout(m, d, ctrls)
    start, stop = motion.ft_window()
    ft = ft[start:stop].mean(axis=0)
    if motion.ft_tare:   # the free-air reading (gravity on the fingers) is zeroed
        ft = ft - ft_free[-motion.ft_average_steps:].mean(axis=0)
    ft_scale = jnp.asarray([1.0, 1.0, 1.0, 0.1, 0.1, 0.1])
    ft = ft + p.ft_noise_std * ft_scale * jax.random.normal(key_ft, (6,))

    diverged = sim.diverged(d) | ~jnp.isfinite(ft).all() | ~jnp.isfinite(depth).all()
    obs = Observation(depth=jnp.nan_to_num(depth, nan=cam.max_depth_m).astype(jnp.float32),
                      ft=jnp.where(diverged, 0.0, jnp.nan_to_num(ft)).astype(jnp.float32))
    return SwipeResult(data=d, obs=obs, end_pose=end_pose, diverged=diverged)
