"""One attempt after the swipe: move to the action's pose, push, close, hold, count sheets."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from mujoco import mjx

from flipbot_jax import schedule
from flipbot_jax.outcome import Outcome
from flipbot_jax.scene import SceneParams
from flipbot_jax.sim import Simulator


def attempt(sim: Simulator, m: mjx.Model, d: mjx.Data, p: SceneParams, end_pose: jax.Array,
            action_si: jax.Array, swipe_diverged=False) -> Outcome:
    """Run the action (x m, z m, theta rad, close) from the post-swipe state; count sheets."""
    ctrls = schedule.act_controls(end_pose, action_si, sim.cfg.motion, jnp)
    _, _, drag = sim.rollout(m, d, ctrls)
    diverged = sim.diverged(d) | swipe_diverged
    return sim.outcome(drag, action_si[3], diverged, sim.mapper.present_sheets(p, jnp))
