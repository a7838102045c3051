"""The swipe primitive: the paper's coarse-to-fine exploration, as one pure function.

1. the sheets settle on the stack while the gripper hovers;
2. a 60x60 depth crop around the sheet corner is ray cast (metres, z-depth);
3. the gripper descends to the surface estimated from depth plus a tolerance, the finger is
   pressurised and presses into the stack, rubs a few millimetres towards the spine, settles;
4. the six F/T channels (N, N*m, sensor frame) are averaged over the last readings.
The swipe's physics is fixed-length `lax.scan`s (two rollouts around the look, or one scan with
the look inside it: `SimConfig.swipe_program`); the function is jitted (and vmapped) by its
caller.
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


def look(sim: Simulator, m: mjx.Model, p: SceneParams, d: mjx.Data, key: jax.Array):
    """The depth crop of the settled stack in `d`, and the touch planned from its surface:
    (depth (res, res), the touch's (swipe_steps, 3) targets, the pose it ends at). The ray
    cast reads nothing of `d` but the geoms' poses (`mjx.ray`)."""
    motion = sim.cfg.motion
    depth = sim.depth_image(m, d)
    depth = depth + p.depth_noise_std_m * jax.random.normal(key, depth.shape)
    depth = depth_lib.read_out(depth, sim.cfg.camera, jnp)
    surface = depth_lib.surface_estimate(depth, sim.cfg.camera, jnp)
    ctrls, end_pose = schedule.swipe_controls(surface, sim.cfg.geometry.pad_radius_m,
                                              p.pad_offset_m, motion, jnp)
    return depth, ctrls, end_pose


def swipe(sim: Simulator, m: mjx.Model, p: SceneParams, key: jax.Array) -> SwipeResult:
    """Settle, look, touch, rub, sense. Noise comes from `key`; nothing is NaN on return.

    Two layouts of one physics (`SimConfig.swipe_program`): two rollouts around the look, or
    one scan over the settle and the touch with the look a conditional inside it."""
    motion, cam = sim.cfg.motion, sim.cfg.camera
    key_depth, key_ft = jax.random.split(key)
    d_rest = sim.initial_data(m, p)
    if sim.cfg.swipe_in_two_rollouts:
        d, depth, end_pose, ft_free, ft = _swipe_two_rollouts(sim, m, p, d_rest, key_depth)
    else:
        d, depth, end_pose, ft_free, ft = _swipe_one_scan(sim, m, p, d_rest, key_depth)

    if motion.ft_tare:   # the free-air reading (gravity on the fingers) is zeroed
        ft = ft - ft_free
    ft_scale = jnp.asarray([1.0, 1.0, 1.0, 0.1, 0.1, 0.1])
    ft = ft + p.ft_noise_std * ft_scale * jax.random.normal(key_ft, (6,))

    diverged = sim.diverged(d) | ~jnp.isfinite(ft).all() | ~jnp.isfinite(depth).all()
    obs = Observation(depth=jnp.nan_to_num(depth, nan=cam.max_depth_m).astype(jnp.float32),
                      ft=jnp.where(diverged, 0.0, jnp.nan_to_num(ft)).astype(jnp.float32))
    return SwipeResult(data=d, obs=obs, end_pose=end_pose, diverged=diverged)


def _swipe_two_rollouts(sim: Simulator, m: mjx.Model, p: SceneParams, d_rest: mjx.Data,
                        key_depth: jax.Array):
    """The settle's rollout, the look at the settled stack, the touch's rollout: (final data,
    depth, end pose, the free-air F/T mean at the end of the settle, the touch's F/T mean over
    its window). No conditional inside a scan, and each rollout sums its window's F/T in its
    carry rather than recording every step's reading: on a GPU a MuJoCo Warp step whose
    reading a scan recorded cost 2.3x one whose reading it did not (BENCHMARKS.md). The
    program holds the step once more than the one scan."""
    motion = sim.cfg.motion
    settled = sim.rollout(m, d_rest, schedule.settle_controls(motion, jnp),
                          ft_window=motion.tare_window())
    depth, touch, end_pose = look(sim, m, p, settled.data, key_depth)
    touched = sim.rollout(m, settled.data, touch, ft_window=motion.ft_window())
    return touched.data, depth, end_pose, settled.ft, touched.ft


def _swipe_one_scan(sim: Simulator, m: mjx.Model, p: SceneParams, d_rest: mjx.Data,
                    key_depth: jax.Array):
    """The swipe as one `lax.scan` over its physics steps, so that a program holding it
    compiles the MJX step once; returns what `_swipe_two_rollouts` does. The depth crop is
    taken, and the touch planned from it, inside the scan at the first step after the settle
    (a conditional on the step index, the same for every environment of a batch, so the ray
    cast runs once and not on every step). Only the geoms' poses enter the conditional: with
    the whole data as its operand, XLA on a GPU copied every field of the scan's carry at
    every step (1.35 GB a step at 8,192 environments) before MuJoCo Warp's step, which
    updates the carry in place (BENCHMARKS.md)."""
    motion = sim.cfg.motion
    settle = schedule.settle_controls(motion, jnp)
    n_settle, n_swipe = motion.settle_steps, motion.swipe_steps

    def look_at(geom_poses):
        geom_xpos, geom_xmat = geom_poses
        return look(sim, m, p, d_rest.replace(geom_xpos=geom_xpos, geom_xmat=geom_xmat),
                    key_depth)

    def body(carry, t):
        d, plan = carry
        plan = jax.lax.cond(t == n_settle, look_at, lambda _: plan, (d.geom_xpos, d.geom_xmat))
        ctrl = jnp.where(t < n_settle, settle[jnp.minimum(t, n_settle - 1)],
                         plan[1][jnp.clip(t - n_settle, 0, n_swipe - 1)])
        d = mjx.step(m, d.replace(ctrl=ctrl))
        return (d, plan), d.sensordata[:6]

    unplanned = jax.tree.map(lambda s: jnp.zeros(s.shape, s.dtype),
                             jax.eval_shape(look_at, (d_rest.geom_xpos, d_rest.geom_xmat)))
    with jax.named_scope("physics_rollout"):
        (d, (depth, _, end_pose)), readings = jax.lax.scan(
            body, (d_rest, unplanned), jnp.arange(n_settle + n_swipe))
    free, sensed = slice(*motion.tare_window()), slice(*motion.ft_window())
    return (d, depth, end_pose, readings[:n_settle][free].mean(axis=0),
            readings[n_settle:][sensed].mean(axis=0))
