"""The environment behind Brax's interface (flipbot_jax/env/brax_env.py; needs the brax extra,
which CI does not install: skipped there)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

pytest.importorskip("brax")

from flipbot_jax.env.brax_env import BraxPaperStack, wrap  # noqa: E402
from flipbot_jax.env.env import EnvConfig  # noqa: E402
from flipbot_jax.physics.config import SimConfig  # noqa: E402
from flipbot_jax.physics.motion import SHORT_MOTION  # noqa: E402


def test_one_attempt_per_episode_and_the_stack_goes_on():
    """Brax's vmapped episodes of one attempt: done after each, the reward the attempt's, the
    observation the 7 pooled features of the next attempt's swipe, whose stack advanced."""
    env = wrap(BraxPaperStack(EnvConfig(sim=SimConfig(motion=SHORT_MOTION)), batch=2))
    state = jax.jit(env.reset)(jax.random.split(jax.random.PRNGKey(0), 2))
    assert state.obs.shape == (2, 7) and env.observation_size == 7 and env.action_size == 4
    nxt = jax.jit(env.step)(state, jnp.array([[0.0, 0.2, -1.0, 1.0]] * 2))
    assert np.asarray(nxt.done).tolist() == [1.0, 1.0]
    assert set(np.asarray(nxt.reward).tolist()) <= {0.0, 1.0}
    assert (np.asarray(nxt.pipeline_state.attempts) == 1).all()
    pages = np.asarray(nxt.pipeline_state.scene.page)
    moved = np.asarray(nxt.metrics["sheets_moved"]).astype(int)
    np.testing.assert_array_equal(pages, np.asarray(state.pipeline_state.scene.page) + moved)
    depth = np.asarray(nxt.pipeline_state.swipe.obs.depth).mean(axis=(1, 2))
    np.testing.assert_allclose(np.asarray(nxt.obs)[:, 0], depth, rtol=1e-6)
    with pytest.raises(ValueError, match="randomises"):
        wrap(BraxPaperStack(), randomization_fn=lambda *a: a)
