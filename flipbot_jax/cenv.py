"""The paper-stack environment on C MuJoCo: same scenes, schedules and outcome as env.py.

A CPU backend for training and evaluation where MJX on a CPU would be too slow: scenes are
drawn and advanced by the JAX environment's own (cheap, physics-free) functions, the physics
runs in C MuJoCo on every core through `mujoco.rollout`.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from flipbot_jax.cmujoco import CSimulator
from flipbot_jax.env import EnvConfig, PaperStackEnv, StepInfo
from flipbot_jax.outcome import Outcome


@dataclasses.dataclass
class CEnvState:
    scenes: object          # SceneParams batch (NumPy)
    models: list
    states: np.ndarray      # post-swipe physics states
    obs: dict               # depth (n, r, r), ft (n, 6)
    end_poses: np.ndarray
    swipe_diverged: np.ndarray
    key: jax.Array


class CPaperStackEnv:
    """Batched reset / step on C MuJoCo; numpy in, numpy out."""

    def __init__(self, cfg: EnvConfig = EnvConfig(), nthread: int | None = None,
                 solver_iterations: int | None = None, ls_iterations: int | None = None):
        self.cfg = cfg
        self.jax_env = PaperStackEnv(cfg)   # scene sampling and stack progression only
        self.csim = CSimulator(cfg.sim, nthread, solver_iterations, ls_iterations)
        self._sample = jax.jit(jax.vmap(self.jax_env.sample_scene, in_axes=(0, None)))
        self._next = jax.jit(jax.vmap(self.jax_env.next_scene, in_axes=(0, 0, 0, None)))
        self._rng = None

    def _split(self, scenes):
        n = len(np.asarray(scenes.scenario))
        return [jax.tree.map(lambda x: np.asarray(x)[i], scenes) for i in range(n)]

    def _swipe(self, scenes, key) -> tuple:
        seed = int(jax.random.randint(key, (), 0, 2**31 - 1))
        return self.csim.swipe(self._split(scenes), np.random.default_rng(seed))

    def _width(self, property_noise):
        return jnp.float32(self.cfg.scenes.property_noise if property_noise is None
                           else property_noise)

    def reset(self, key: jax.Array, batch: int, property_noise=None) -> CEnvState:
        k_scene, k_swipe, k_next = jax.random.split(key, 3)
        scenes = jax.tree.map(np.asarray, self._sample(jax.random.split(k_scene, batch),
                                                       self._width(property_noise)))
        return self.reset_to(scenes, k_swipe, k_next)

    def reset_to(self, scenes, key: jax.Array, carry_key: jax.Array | None = None) -> CEnvState:
        scenes = jax.tree.map(np.asarray, scenes)
        models, states, obs, ends, div = self._swipe(scenes, key)
        return CEnvState(scenes, models, states, obs, ends, div,
                         carry_key if carry_key is not None else jax.random.fold_in(key, 1))

    def restore(self, saved: dict) -> CEnvState:
        """An env state from its checkpointed arrays (models are rebuilt from the scenes)."""
        scenes = jax.tree.map(np.asarray, saved["scenes"])
        models = [self.csim.scene_model(p) for p in self._split(scenes)]
        return CEnvState(scenes, models, np.asarray(saved["states"]),
                         {k: np.asarray(v) for k, v in saved["obs"].items()},
                         np.asarray(saved["end_poses"]), np.asarray(saved["swipe_diverged"]),
                         jnp.asarray(saved["key"]))

    def step(self, state: CEnvState, action: np.ndarray,
             property_noise=None) -> tuple[CEnvState, StepInfo]:
        grid = self.cfg.grid
        action = np.asarray(action, dtype=np.float64)
        n = len(state.models)
        if action.shape != (n, 4):
            raise ValueError(f"action must have shape ({n}, 4), got {action.shape}")
        action_si = grid.physical(grid.snap(action))
        scene_list = self._split(state.scenes)
        out: Outcome = self.csim.attempt(state.models, scene_list, state.states,
                                         state.end_poses, action_si)
        diverged = out.diverged | state.swipe_diverged
        mode = np.where(diverged, 4, out.mode)
        moved = np.where(diverged, 0, out.sheets_moved)
        reward = (mode == 0).astype(np.float32)
        k_next, k_swipe, k_carry = jax.random.split(state.key, 3)
        nxt, done = self._next(state.scenes, jnp.asarray(moved), jax.random.split(k_next, n),
                               self._width(property_noise))
        nxt = jax.tree.map(np.asarray, nxt)
        new = self.reset_to(nxt, k_swipe, k_carry)
        info = StepInfo(reward=reward, sheets_moved=moved, mode=mode, diverged=diverged,
                        duration_s=out.duration_s, stack_done=np.asarray(done),
                        page=np.asarray(state.scenes.page), scenario=np.asarray(state.scenes.scenario))
        return new, info
