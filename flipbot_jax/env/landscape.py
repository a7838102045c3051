"""Every action from the same post-swipe state: how many sheets does each take?

The landscape of a scene is the physics' answer without a policy: one swipe, then each action
of a list attempted from the state that swipe left. Any backend; one compiled program per
physics serves every scene.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from flipbot_jax.env import scenes
from flipbot_jax.env.attempt import attempt
from flipbot_jax.env.outcome import Outcome
from flipbot_jax.env.swipe import SwipeResult, swipe
from flipbot_jax.physics.backend import Physics
from flipbot_jax.physics.scene import SceneParams


@functools.cache
def _program(physics: Physics):
    def run(p, actions_si, key):
        m = physics.scene_model(p)
        sw = swipe(physics, m, p, key)
        out = jax.vmap(lambda a: attempt(physics, m, sw.data, p, sw.end_pose, a,
                                         sw.diverged))(actions_si)
        return sw, out

    return jax.jit(run)


def every_action(physics: Physics, scene: SceneParams, actions_si,
                 key: jax.Array | None = None) -> tuple[SwipeResult, Outcome]:
    """One swipe in `scene` (noise from `key`, default PRNGKey(0)), then each of the (n, 4)
    actions in SI units (x m, z m, theta rad, close) from the state it left."""
    actions_si = np.asarray(actions_si)
    if actions_si.ndim != 2 or actions_si.shape[1] != 4:
        raise ValueError(f"actions must be (n, 4) in SI units, got shape {actions_si.shape}")
    key = jax.random.PRNGKey(0) if key is None else key
    return _program(physics)(scenes.canonical(scene), jnp.asarray(actions_si, jnp.float32), key)


@functools.cache
def _swipes(physics: Physics):
    return jax.jit(jax.vmap(lambda p, k: swipe(physics, physics.scene_model(p), p, k)))


def swipe_scenes(physics: Physics, scene_list: list[SceneParams],
                 key: jax.Array | None = None) -> SwipeResult:
    """The swipe of each scene of a list, as one batch (noise keys split from `key`)."""
    from flipbot_jax.physics.scene import stack_scenes

    key = jax.random.PRNGKey(0) if key is None else key
    batch = scenes.canonical(stack_scenes(scene_list))
    return _swipes(physics)(batch, jax.random.split(key, len(scene_list)))
