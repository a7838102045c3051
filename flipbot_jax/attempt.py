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
    run = sim.rollout(m, d, ctrls)
    d_end, drag = run.data, run.drag
    # a state that went non-finite or exploded during the attempt is caught at its end, as
    # C MuJoCo's attempt does (cmujoco.py); the start is checked too, for the swipe's state
    diverged = sim.diverged(d) | sim.diverged(d_end) | swipe_diverged
    return sim.outcome(drag, action_si[3], diverged, sim.mapper.present_sheets(p, jnp))
