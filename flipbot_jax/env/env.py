"""The vectorised paper-stack environment: reset / step as pure functions of explicit state.

One step is one attempt: the action is executed from the post-swipe state of the current
page, sheets are counted from the simulated state, the stack advances (pages flipped, sheets
taken out), and the swipe of the next attempt produces the next observation. A book or box
that is done (fewer sheets left than the dynamic top layers) is replaced by a fresh one. The
physics is whichever backend `EnvConfig.sim.backend` names. `vmap` is applied here, in the
`batch_*` methods, and nowhere else. `advance` is `reset_to` and `step` in one function, so
that a caller that needs both compiles the swipe once.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from flipbot_jax.env import actions as actions_lib
from flipbot_jax.env import outcome, scenes
from flipbot_jax.env.attempt import attempt
from flipbot_jax.env.scenes import SceneDistribution
from flipbot_jax.env.swipe import Observation, SwipeResult, swipe
from flipbot_jax.physics.backend import make_physics
from flipbot_jax.physics.config import SimConfig
from flipbot_jax.physics.scene import SceneParams


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    sim: SimConfig = SimConfig()
    grid: actions_lib.ActionGrid = actions_lib.ActionGrid()
    scenes: SceneDistribution = SceneDistribution()


@struct.dataclass
class EnvState:
    scene: SceneParams
    swipe: SwipeResult      # post-swipe physics and the observation of the coming attempt
    key: Any
    property_noise: Any     # the paper randomisation's width for the stacks that follow
    attempts: Any           # counters since reset
    successes: Any
    diverged: Any
    stacks_done: Any


@struct.dataclass
class StepInfo:
    reward: Any
    sheets_moved: Any
    mode: Any
    diverged: Any
    duration_s: Any
    stack_done: Any
    page: Any               # page of the attempt just made
    scenario: Any


class PaperStackEnv:
    """Pure reset/step over one environment, plus their vmapped batch versions."""

    def __init__(self, cfg: EnvConfig = EnvConfig()):
        self.cfg = cfg
        self.physics = make_physics(cfg.sim)
        self.n_sheets = cfg.sim.geometry.n_sheets

    @property
    def observation_shapes(self) -> dict[str, tuple]:
        r = self.cfg.sim.camera.resolution
        return {"depth": (r, r), "ft": (6,)}

    def _noise(self, property_noise):
        width = self.cfg.scenes.property_noise if property_noise is None else property_noise
        return jnp.asarray(width, jnp.float32)

    # --- reset / step -------------------------------------------------------------------
    def reset(self, key: jax.Array, property_noise=None) -> EnvState:
        """A fresh stack of the distribution (its randomisation `property_noise` wide, by
        default the distribution's), settled and swiped."""
        k_scene, k_rest = jax.random.split(key)
        noise = self._noise(property_noise)
        return self.reset_to(scenes.sample_scene(self.cfg.scenes, k_scene, noise), k_rest, noise)

    def reset_to(self, scene: SceneParams, key: jax.Array, property_noise=None) -> EnvState:
        """Start at a given scene: settle and swipe."""
        k_swipe, k_carry = jax.random.split(key)
        zero = jnp.int32(0)
        return self._swiped(scenes.canonical(scene), k_swipe, k_carry,
                            self._noise(property_noise), (zero, zero, zero, zero))

    def step(self, state: EnvState, action: jax.Array) -> tuple[EnvState, StepInfo]:
        """One attempt with action in [-1, 1]^4, then the swipe of the next attempt."""
        out, nxt, done, k_swipe, k_carry = self._attempt(state, action)
        counts = self._counts(state, out, done, restart=False)
        return (self._swiped(nxt, k_swipe, k_carry, state.property_noise, counts),
                self._info(state, out, done))

    def advance(self, state: EnvState, action: jax.Array, restart) -> tuple[EnvState, StepInfo]:
        """`step`, or, where the traced bool `restart` is true, `reset_to(state.scene,
        state.key)`: one compiled program for both (`batch_advance` shares `restart` over the
        batch, so the attempt is a real conditional, skipped on a restart). The swipe comes
        after the branch and is compiled once; with `reset_to` and `step` jitted apart it is
        compiled in each. `unswiped` gives the state to restart from; a restart's info says
        no attempt: mode 'none', nothing moved, no reward."""
        attempted = jax.eval_shape(lambda: self._attempt(state, action))

        def restart_here():
            k_swipe, k_carry = jax.random.split(state.key)
            like = lambda x, s: jnp.broadcast_to(jnp.asarray(x, s.dtype), s.shape)
            none = jax.tree.map(lambda s: jnp.zeros(s.shape, s.dtype), attempted[0])
            none = none.replace(mode=jnp.asarray(outcome.NONE, none.mode.dtype))  # not SUCCESS
            return jax.tree.map(like, (none, state.scene, False, k_swipe, k_carry), attempted)

        out, nxt, done, k_swipe, k_carry = jax.lax.cond(
            restart, restart_here, lambda: self._attempt(state, action))
        counts = self._counts(state, out, done, restart)
        return (self._swiped(nxt, k_swipe, k_carry, state.property_noise, counts),
                self._info(state, out, done))

    def unswiped(self, scene: SceneParams, key: jax.Array, property_noise=None) -> EnvState:
        """A state at `scene` whose swipe has not run: `advance(state, any action, True)`
        runs it. Its physics is the scene at rest, its observation zeros; nothing is stepped."""
        scene = scenes.canonical(scene)
        shapes, physics = self.observation_shapes, self.physics
        sw = SwipeResult(
            data=physics.initial_data(physics.scene_model(scene), scene),
            obs=Observation(depth=jnp.zeros(shapes["depth"], jnp.float32),
                            ft=jnp.zeros(shapes["ft"], jnp.float32)),
            end_pose=jnp.zeros(3, physics.float_dtype), diverged=jnp.bool_(False))
        zero = jnp.int32(0)
        return EnvState(scene=scene, swipe=sw, key=key,
                        property_noise=self._noise(property_noise), attempts=zero,
                        successes=zero, diverged=zero, stacks_done=zero)

    def _attempt(self, state: EnvState, action):
        """The attempt from the post-swipe state, and the scene it leaves for the next one."""
        grid = self.cfg.grid
        action_si = grid.physical(grid.snap(action, jnp), jnp)
        scene, sw = state.scene, state.swipe
        out = attempt(self.physics, self.physics.scene_model(scene), sw.data, scene, sw.end_pose,
                      action_si, sw.diverged)
        k_next, k_swipe, k_carry = jax.random.split(state.key, 3)
        nxt, done = scenes.next_scene(self.cfg.scenes, self.n_sheets, scene, out.sheets_moved,
                                      k_next, state.property_noise)
        return out, nxt, done, k_swipe, k_carry

    @staticmethod
    def _counts(state: EnvState, out, done, restart):
        """(attempts, successes, diverged, stacks done) after the attempt `out`, before the next
        swipe; a restart starts them from zero (its empty outcome adds nothing)."""
        kept = lambda count: jnp.where(restart, 0, count)
        return (kept(state.attempts + 1), kept(state.successes) + out.reward.astype(jnp.int32),
                kept(state.diverged) + out.diverged.astype(jnp.int32),
                kept(state.stacks_done) + done.astype(jnp.int32))

    def _swiped(self, scene: SceneParams, k_swipe, k_carry, property_noise, counts) -> EnvState:
        """Swipe `scene`; counts = (attempts, successes, diverged, stacks done) before it."""
        sw = swipe(self.physics, self.physics.scene_model(scene), scene, k_swipe)
        attempts, successes, diverged, stacks_done = counts
        return EnvState(scene=scene, swipe=sw, key=k_carry, property_noise=property_noise,
                        attempts=attempts, successes=successes,
                        diverged=diverged + sw.diverged.astype(jnp.int32),
                        stacks_done=stacks_done)

    @staticmethod
    def _info(state: EnvState, out, done) -> StepInfo:
        return StepInfo(reward=out.reward, sheets_moved=out.sheets_moved, mode=out.mode,
                        diverged=out.diverged, duration_s=out.duration_s, stack_done=done,
                        page=state.scene.page, scenario=state.scene.scenario)

    # --- batches ----------------------------------------------------------------------------
    def sized(self, batch: int) -> "PaperStackEnv":
        """This environment for programs that step `batch` environments in one call: MuJoCo
        Warp allocates contacts for a whole call, so its buffers are sized to the batch (the
        other backends need no size)."""
        warp = self.cfg.sim.warp
        if self.cfg.sim.backend != "warp" or warp.max_batch == batch:
            return self
        sim = dataclasses.replace(self.cfg.sim, warp=dataclasses.replace(warp, max_batch=batch))
        return PaperStackEnv(dataclasses.replace(self.cfg, sim=sim))

    def check_batch(self, batch: int) -> None:
        """Refuse, before anything compiles, a batch the backend cannot step."""
        sim = self.cfg.sim
        if sim.backend == "warp" and batch > sim.warp.max_batch:
            raise ValueError(f"batch {batch} exceeds sim field 'warp.max_batch' "
                             f"({sim.warp.max_batch}): MuJoCo Warp allocates contacts for it")

    def batch_reset(self, key: jax.Array, batch: int, property_noise=None) -> EnvState:
        self.check_batch(batch)
        keys = jax.random.split(key, batch)
        return jax.vmap(lambda k: self.reset(k, property_noise))(keys)

    def batch_reset_to(self, scenes_: SceneParams, key: jax.Array,
                       property_noise=None) -> EnvState:
        self.check_batch(jax.tree.leaves(scenes_)[0].shape[0])
        return _per_scene(lambda s, k: self.reset_to(s, k, property_noise), scenes_, key)

    def batch_step(self, state: EnvState, action: jax.Array) -> tuple[EnvState, StepInfo]:
        self.check_batch(state.attempts.shape[0])
        return jax.vmap(self.step)(state, action)

    def batch_advance(self, state: EnvState, action: jax.Array,
                      restart) -> tuple[EnvState, StepInfo]:
        if jnp.ndim(restart) != 0:
            raise ValueError("'restart' must be a single bool shared by the whole batch, "
                             f"got shape {jnp.shape(restart)}")
        self.check_batch(state.attempts.shape[0])
        return jax.vmap(lambda s, a: self.advance(s, a, restart))(state, action)

    def batch_unswiped(self, scenes_: SceneParams, key: jax.Array,
                       property_noise=None) -> EnvState:
        self.check_batch(jax.tree.leaves(scenes_)[0].shape[0])
        return _per_scene(lambda s, k: self.unswiped(s, k, property_noise), scenes_, key)


def _per_scene(fn, scenes_: SceneParams, key: jax.Array):
    """fn(scene, key) over a batch of scenes, each with its own key split from `key`."""
    n = jax.tree.leaves(scenes_)[0].shape[0]
    return jax.vmap(fn)(scenes_, jax.random.split(key, n))


def jitted_reset_and_step(env: PaperStackEnv):
    """Batch `reset_to(scenes, key)` and `step(state, action)` sharing one compiled program,
    `batch_advance` (returned third): the swipe is compiled once instead of in each of two."""
    advance = jax.jit(env.batch_advance)
    unswiped = jax.jit(env.batch_unswiped)

    def reset_to(scenes_: SceneParams, key: jax.Array, property_noise=None) -> EnvState:
        state = unswiped(scenes_, key, property_noise)
        no_action = jnp.zeros(state.attempts.shape + (actions_lib.ACTION_DIM,), jnp.float32)
        return advance(state, no_action, True)[0]

    def step(state: EnvState, action) -> tuple[EnvState, StepInfo]:
        return advance(state, action, False)

    return reset_to, step, advance
