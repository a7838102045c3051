"""The swipe primitive: the paper's coarse-to-fine exploration, as one pure function.

1. the sheets settle on the stack while the gripper hovers;
2. a 60x60 depth crop around the sheet corner is ray cast (metres, z-depth);
3. the gripper descends to the surface estimated from depth plus a tolerance, the finger is
   pressurised and presses into the stack, rubs a few millimetres towards the spine, settles;
4. the six F/T channels (N, N*m, sensor frame) are averaged over the last readings, zeroed by
   the free-air reading at the end of the hover.
Written once against the physics interface (`flipbot_jax/physics/backend.py`); jitted and
vmapped by its caller.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from flipbot_jax.physics import camera, motion
from flipbot_jax.physics.backend import Look, Physics, two_rollouts
from flipbot_jax.physics.scene import SceneParams

FT_NOISE_SCALE = (1.0, 1.0, 1.0, 0.1, 0.1, 0.1)   # torques' noise, N*m per N of the forces'


@struct.dataclass
class Observation:
    depth: Any   # (res, res) float32 z-depth of the crop, metres
    ft: Any      # (6,) float32 fx, fy, fz (N), mx, my, mz (N*m), sensor frame


@struct.dataclass
class SwipeResult:
    data: Any          # physics state after the swipe (the attempt continues from it)
    obs: Observation
    end_pose: Any      # (3,) wrist targets at the end of the swipe
    diverged: Any      # bool
    ft_series: Any = None  # (touch steps, 6) every reading of the touch, when asked for
    touch: Any = None      # (touch steps, 3) the touch's wrist targets, with ft_series


def look(physics: Physics, m, p: SceneParams, d, key: jax.Array) -> Look:
    """The depth crop of the settled stack in `d` as the camera reports it (noise, depth unit),
    and the touch planned from the surface it shows."""
    cam = physics.cfg.camera
    depth = physics.depth_image(m, d)
    depth = (depth + p.depth_bias_m
             + p.depth_noise_std_m * jax.random.normal(key, depth.shape))
    depth = camera.read_out(depth, cam, jnp)
    surface = camera.surface_estimate(depth, cam, jnp)
    touch, end_pose = motion.swipe_controls(surface, physics.cfg.geometry.pad_radius_m,
                                            gripper_offset(physics, p), physics.cfg.motion, jnp)
    return Look(depth=depth, touch=touch, end_pose=end_pose)


def _with_sensor_noise(series, p: SceneParams, key: jax.Array):
    """Tared F/T readings (steps, 6) as the sensor gives them: each with its own noise."""
    noise = jax.random.normal(key, series.shape)
    return (series + p.ft_noise_std * jnp.asarray(FT_NOISE_SCALE) * noise).astype(jnp.float32)


def press_again(physics: Physics, m, p: SceneParams, touch, key: jax.Array):
    """Every F/T reading (touch steps, 6; tared, each with the sensor's noise) of the wrist
    targets `touch` from the scene at rest, and whether the physics diverged: a second press
    at a swipe's spot, planned from that swipe's look (`motion.deeper_touch`)."""
    mo = physics.cfg.motion
    settle = motion.settle_controls(mo, jnp, physics.float_dtype)
    touch = jnp.asarray(touch, physics.float_dtype)
    given = lambda d: Look(depth=None, touch=touch, end_pose=touch[-1])
    d, _, ft_free, every = two_rollouts(physics, m, physics.initial_data(m, p), settle, given,
                                        mo.tare_window(), None)
    series = _with_sensor_noise(every - ft_free, p, key)
    return series, physics.diverged(d) | ~jnp.isfinite(series).all()


def gripper_offset(physics: Physics, p: SceneParams):
    """(2,) x, z error of the gripper this attempt: the arm's repeatability and its z drift
    over the pages flipped."""
    drift = physics.mapper.z_drift(p, jnp)
    return p.pad_offset_m + jnp.stack([0.0 * drift, drift])


def swipe(physics: Physics, m, p: SceneParams, key: jax.Array,
          ft_series: bool = False) -> SwipeResult:
    """Settle, look, touch, rub, sense. Noise comes from `key`; nothing is NaN on return.
    With `ft_series`, the result also holds every F/T reading of the touch (tared, each with
    the sensor's noise) and the touch's commanded wrist targets, as a swipe log records them
    (`flipbot_jax.calibrate`)."""
    mo, cam = physics.cfg.motion, physics.cfg.camera
    key_depth, key_ft = jax.random.split(key)
    settle = motion.settle_controls(mo, jnp, physics.float_dtype)
    look_here = lambda d: look(physics, m, p, d, key_depth)
    series = None
    if ft_series:   # two rollouts, the touch's every reading kept
        d, seen, ft_free, every = two_rollouts(physics, m, physics.initial_data(m, p), settle,
                                               look_here, mo.tare_window(), None)
        start, stop = mo.ft_window()
        ft = every[start:stop].mean(axis=0)
        series = _with_sensor_noise(every - ft_free, p, jax.random.fold_in(key_ft, 1))
    else:
        d, seen, ft_free, ft = physics.settle_look_touch(
            m, physics.initial_data(m, p), settle, look_here, mo.tare_window(), mo.ft_window())
    ft = ft - ft_free   # the free-air reading (gravity on the fingers) is zeroed
    ft = ft + p.ft_noise_std * jnp.asarray(FT_NOISE_SCALE) * jax.random.normal(key_ft, (6,))
    depth = seen.depth
    diverged = physics.diverged(d) | ~jnp.isfinite(ft).all() | ~jnp.isfinite(depth).all()
    depth, ft = depth.astype(jnp.float32), ft.astype(jnp.float32)
    obs = Observation(depth=jnp.nan_to_num(depth, nan=cam.max_depth_m),
                      ft=jnp.where(diverged, 0.0, jnp.nan_to_num(ft)))
    return SwipeResult(data=d, obs=obs, end_pose=seen.end_pose, diverged=diverged,
                       ft_series=series, touch=seen.touch if ft_series else None)
