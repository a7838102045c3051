"""The paper-stack environment as a `brax.envs.Env`, so that Brax's own trainers run on it
(needs the brax extra: pip install -e ".[brax]").

One attempt per episode, as here: `step` makes the attempt, reports `done` = 1, and its state
is already the next attempt's (the stack advanced, a finished one replaced), so no reset is
needed between episodes. The observation is the 7 pooled features this project's policy reads
(the depth crop's mean, m, and the six F/T channels). Train with `wrap` (not Brax's default
`envs.training.wrap`, whose auto-reset would rewind every environment to its first stack):

    env = BraxPaperStack(EnvConfig(sim=SimConfig(backend="warp")), batch=1024)
    brax.training.agents.sac.train.train(env, ..., episode_length=1, discounting=0.0,
                                         wrap_env_fn=wrap)
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from brax.envs import base
from brax.envs.wrappers import training as brax_training

from flipbot_jax.agents.sac.networks import pooled_features
from flipbot_jax.env.env import EnvConfig, PaperStackEnv


class BraxPaperStack(base.Env):
    """`PaperStackEnv` behind Brax's interface; `batch` sizes MuJoCo Warp's buffers for the
    environments Brax steps in one call."""

    def __init__(self, cfg: EnvConfig = EnvConfig(), batch: int = 1):
        self.env = PaperStackEnv(cfg).sized(batch)

    def reset(self, rng) -> base.State:
        state = self.env.reset(rng)
        zero = jnp.float32(0.0)
        return base.State(pipeline_state=state, obs=self._obs(state), reward=zero, done=zero,
                          metrics={"sheets_moved": zero}, info={})

    def step(self, state: base.State, action) -> base.State:
        nxt, info = self.env.step(state.pipeline_state, action)
        metrics = dict(state.metrics, sheets_moved=info.sheets_moved.astype(jnp.float32))
        return state.replace(pipeline_state=nxt, obs=self._obs(nxt),
                             reward=info.reward.astype(jnp.float32), done=jnp.float32(1.0),
                             metrics=metrics)

    @staticmethod
    def _obs(state):
        obs = state.swipe.obs
        return pooled_features(obs.depth, obs.ft)

    @property
    def observation_size(self) -> int:
        return 7

    @property
    def action_size(self) -> int:
        return 4

    @property
    def backend(self) -> str:
        return self.env.cfg.sim.backend


def _replicated(tree, devices):
    """What `jax.device_put_replicated` gave (this JAX has dropped it; Brax's trainers still
    call it): each leaf stacked once per device, for `pmap`."""
    return jax.tree.map(lambda a: jnp.broadcast_to(a, (len(devices),) + jnp.shape(a)), tree)


if "device_put_replicated" not in vars(jax):
    jax.device_put_replicated = _replicated


def wrap(env: base.Env, episode_length: int = 1, action_repeat: int = 1,
         randomization_fn=None) -> base.Env:
    """Brax's training wrappers without the auto-reset: vmapped, episodes of one attempt."""
    if randomization_fn is not None:
        raise ValueError("the paper stack randomises its own scenes (scenes.property_noise)")
    return brax_training.EpisodeWrapper(brax_training.VmapWrapper(env), episode_length,
                                        action_repeat)
