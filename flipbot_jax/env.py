"""The vectorised paper-stack environment: reset / step as pure functions of explicit state.

One step is one attempt: the action is executed from the post-swipe state of the current
page, sheets are counted from the simulated state, the stack advances (pages flipped, sheets
taken out), and the swipe of the next attempt produces the next observation. A book or box
that is done (fewer sheets left than the dynamic top layers) is replaced by a fresh one.
`vmap` is applied here, in the `batch_*` methods, and nowhere else. `advance` is `reset_to`
and `step` in one function, so that a caller that needs both compiles the swipe once.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from flipbot_jax import actions as actions_lib
from flipbot_jax import outcome
from flipbot_jax.attempt import attempt
from flipbot_jax.papers import Paper, load_paper
from flipbot_jax.scene import (DEFAULT_PAGES, PAPER_NUMERIC, SceneParams, paper_std,
                               scenario_index, validate_tilt)
from flipbot_jax.sim import SimConfig, Simulator
from flipbot_jax.swipe import Observation, SwipeResult, swipe


@dataclasses.dataclass(frozen=True)
class SceneDistribution:
    """Which scenes an environment draws, and how much they are randomised."""

    scenarios: tuple[str, ...] = ("book",)
    papers: tuple[str, ...] = ("printer",)   # names or JSON paper files
    tilts_deg: tuple[float, ...] = (0.0,)
    tilt_jitter_deg: float = 1.0
    property_noise: float = 1.0              # multiples of Table II's standard deviations
    # the paper's weight: thickness and grammage scaled together by a factor drawn uniformly
    # from this range for each stack (the same material sold in lighter and heavier sheets)
    weight_range: tuple[float, float] = (1.0, 1.0)
    pad_offset_std_m: float = 0.0003         # gripper calibration error per attempt
    ft_noise_std: float = 0.002              # N (torques: a tenth, in N*m)
    depth_noise_std_m: float = 0.0003
    n_pages: int | None = None               # default: 60 book, 40 box, 1 single

    def __post_init__(self):
        if not self.scenarios or not self.papers or not self.tilts_deg:
            raise ValueError("scene distribution fields 'scenarios', 'papers' and 'tilts_deg' "
                             "must not be empty")
        for s in self.scenarios:
            scenario_index(s)
        for t in self.tilts_deg:
            validate_tilt(t)
        for p in self.papers:
            load_paper(p)
        for name in ("tilt_jitter_deg", "property_noise", "pad_offset_std_m", "ft_noise_std",
                     "depth_noise_std_m"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"scene distribution field '{name}' must be >= 0, got {v!r}")
        w = self.weight_range
        if (not isinstance(w, (tuple, list)) or len(w) != 2
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in w)
                or not 0.2 <= w[0] <= w[1] <= 5.0):
            raise ValueError("scene distribution field 'weight_range' must be two numbers "
                             f"lo <= hi in [0.2, 5], got {w!r}")
        object.__setattr__(self, "weight_range", (float(w[0]), float(w[1])))
        if self.n_pages is not None and (not isinstance(self.n_pages, int) or self.n_pages < 5):
            raise ValueError("scene distribution field 'n_pages' must be an integer >= 5")

    def paper_objects(self) -> list[Paper]:
        return [load_paper(p) for p in self.papers]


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
        self.sim = Simulator(cfg.sim)
        dist = cfg.scenes
        papers = dist.paper_objects()
        self._papers = {f: jnp.asarray([getattr(p, f) for p in papers]) for f in PAPER_NUMERIC}
        self._paper_std = {f: jnp.asarray([paper_std(p)[f] for p in papers]) for f in PAPER_NUMERIC}
        self._scenarios = jnp.asarray([scenario_index(s) for s in dist.scenarios])
        self._tilts = jnp.deg2rad(jnp.asarray(dist.tilts_deg, dtype=float))
        pages = [dist.n_pages or DEFAULT_PAGES[s] for s in dist.scenarios]
        self._pages = jnp.asarray(pages)
        self.n_sheets = cfg.sim.geometry.n_sheets

    @property
    def observation_shapes(self) -> dict[str, tuple]:
        r = self.cfg.sim.camera.resolution
        return {"depth": (r, r), "ft": (6,)}

    # --- scenes ------------------------------------------------------------------------------
    def sample_scene(self, key: jax.Array, property_noise=None) -> SceneParams:
        """A fresh stack drawn from the distribution, at its first page.

        `property_noise` (traced; default the distribution's) scales the paper randomisation,
        so that a sweep over the randomisation width shares one compiled program.
        """
        dist = self.cfg.scenes
        width = dist.property_noise if property_noise is None else property_noise
        k_s, k_p, k_t, k_j, k_n, k_o = jax.random.split(key, 6)
        si = jax.random.randint(k_s, (), 0, len(dist.scenarios))
        pi = jax.random.randint(k_p, (), 0, len(dist.papers))
        ti = jax.random.randint(k_t, (), 0, len(dist.tilts_deg))
        noise = jax.random.normal(k_n, (len(PAPER_NUMERIC),))
        props = {f: self._papers[f][pi] * (1.0 + width * self._paper_std[f][pi]
                                           * jnp.clip(noise[i], -2.0, 2.0))
                 for i, f in enumerate(PAPER_NUMERIC)}
        if dist.weight_range != (1.0, 1.0):    # the default draws no key, as before
            lo, hi = dist.weight_range
            weight = jax.random.uniform(jax.random.fold_in(key, 1), (), minval=lo, maxval=hi)
            props["thickness_mm"] = props["thickness_mm"] * weight
            props["density_gsm"] = props["density_gsm"] * weight
        tilt = self._tilts[ti] + jnp.deg2rad(dist.tilt_jitter_deg) * jax.random.normal(k_j)
        tilt = jnp.clip(tilt, 0.0, jnp.deg2rad(75.0))
        return SceneParams(
            scenario=self._scenarios[si], **props, tilt_rad=tilt,
            n_pages=self._pages[si], page=jnp.int32(0),
            pad_offset_m=dist.pad_offset_std_m * jax.random.normal(k_o, (2,)),
            ft_noise_std=jnp.float32(dist.ft_noise_std),
            depth_noise_std_m=jnp.float32(dist.depth_noise_std_m))

    def next_scene(self, scene: SceneParams, moved, key: jax.Array, property_noise=None):
        """The stack after an attempt that took `moved` sheets; a finished stack is replaced."""
        k_new, k_off = jax.random.split(key)
        single = scene.scenario == 2
        page = jnp.where(single, scene.page, scene.page + moved)
        done = (~single) & (scene.n_pages - page <= self.n_sheets)
        cont = scene.replace(
            page=page.astype(scene.page.dtype),
            pad_offset_m=self.cfg.scenes.pad_offset_std_m * jax.random.normal(k_off, (2,)))
        fresh = self.sample_scene(k_new, property_noise)
        nxt = jax.tree.map(lambda a, b: jnp.where(done, a, b), fresh, cont)
        return nxt, done

    # --- reset / step -------------------------------------------------------------------
    def reset_to(self, scene: SceneParams, key: jax.Array) -> EnvState:
        """Start at a given scene: settle and swipe."""
        k_swipe, k_carry = jax.random.split(key)
        zero = jnp.int32(0)
        return self._swiped(scene, k_swipe, k_carry, (zero, zero, zero, zero))

    def reset(self, key: jax.Array, property_noise=None) -> EnvState:
        k_scene, k_rest = jax.random.split(key)
        return self.reset_to(self.sample_scene(k_scene, property_noise), k_rest)

    def step(self, state: EnvState, action: jax.Array,
             property_noise=None) -> tuple[EnvState, StepInfo]:
        """One attempt with action in [-1, 1]^4, then the swipe of the next attempt."""
        out, nxt, done, k_swipe, k_carry = self._attempt(state, action, property_noise)
        counts = self._counts(state, out, done, restart=False)
        return self._swiped(nxt, k_swipe, k_carry, counts), self._info(state, out, done)

    def advance(self, state: EnvState, action: jax.Array, restart,
                property_noise=None) -> tuple[EnvState, StepInfo]:
        """`step`, or, where the traced bool `restart` is true, `reset_to(state.scene,
        state.key)`: one compiled program for both (`batch_advance` shares `restart` over the
        batch, so the attempt is a real conditional, skipped on a restart). The swipe comes
        after the branch and is compiled once; with `reset_to` and `step` jitted apart it is
        compiled in each. `unswiped` gives the state to restart from; a restart's info says
        no attempt: mode 'none', nothing moved, no reward."""
        attempted = jax.eval_shape(lambda: self._attempt(state, action, property_noise))

        def restart_here():
            k_swipe, k_carry = jax.random.split(state.key)
            like = lambda x, s: jnp.broadcast_to(jnp.asarray(x, s.dtype), s.shape)
            none = jax.tree.map(lambda s: jnp.zeros(s.shape, s.dtype), attempted[0])
            none = none.replace(mode=jnp.asarray(outcome.NONE, none.mode.dtype))  # not SUCCESS
            return jax.tree.map(like, (none, state.scene, False, k_swipe, k_carry), attempted)

        out, nxt, done, k_swipe, k_carry = jax.lax.cond(
            restart, restart_here, lambda: self._attempt(state, action, property_noise))
        counts = self._counts(state, out, done, restart)
        return self._swiped(nxt, k_swipe, k_carry, counts), self._info(state, out, done)

    def unswiped(self, scene: SceneParams, key: jax.Array) -> EnvState:
        """A state at `scene` whose swipe has not run: `advance(state, any action, True)`
        runs it. Its physics is the scene at rest, its observation zeros; nothing is stepped."""
        shapes = self.observation_shapes
        sw = SwipeResult(
            data=self.sim.initial_data(self.sim.scene_model(scene), scene),
            obs=Observation(depth=jnp.zeros(shapes["depth"], jnp.float32),
                            ft=jnp.zeros(shapes["ft"], jnp.float32)),
            end_pose=jnp.zeros(3, jnp.float32), diverged=jnp.bool_(False))
        zero = jnp.int32(0)
        return EnvState(scene=scene, swipe=sw, key=key, attempts=zero, successes=zero,
                        diverged=zero, stacks_done=zero)

    def _attempt(self, state: EnvState, action, property_noise):
        """The attempt from the post-swipe state, and the scene it leaves for the next one."""
        grid = self.cfg.grid
        action_si = grid.physical(grid.snap(action, jnp), jnp)
        scene, sw = state.scene, state.swipe
        out = attempt(self.sim, self.sim.scene_model(scene), sw.data, scene, sw.end_pose,
                      action_si, sw.diverged)
        k_next, k_swipe, k_carry = jax.random.split(state.key, 3)
        nxt, done = self.next_scene(scene, out.sheets_moved, k_next, property_noise)
        return out, nxt, done, k_swipe, k_carry

    @staticmethod
    def _counts(state: EnvState, out, done, restart):
        """(attempts, successes, diverged, stacks done) after the attempt `out`, before the next
        swipe; a restart starts them from zero (its empty outcome adds nothing)."""
        kept = lambda count: jnp.where(restart, 0, count)
        return (kept(state.attempts + 1), kept(state.successes) + out.reward.astype(jnp.int32),
                kept(state.diverged) + out.diverged.astype(jnp.int32),
                kept(state.stacks_done) + done.astype(jnp.int32))

    def _swiped(self, scene: SceneParams, k_swipe, k_carry, counts) -> EnvState:
        """Swipe `scene`; counts = (attempts, successes, diverged, stacks done) before it."""
        sw = swipe(self.sim, self.sim.scene_model(scene), scene, k_swipe)
        attempts, successes, diverged, stacks_done = counts
        return EnvState(scene=scene, swipe=sw, key=k_carry, attempts=attempts,
                        successes=successes, diverged=diverged + sw.diverged.astype(jnp.int32),
                        stacks_done=stacks_done)

    @staticmethod
    def _info(state: EnvState, out, done) -> StepInfo:
        return StepInfo(reward=out.reward, sheets_moved=out.sheets_moved, mode=out.mode,
                        diverged=out.diverged, duration_s=out.duration_s, stack_done=done,
                        page=state.scene.page, scenario=state.scene.scenario)

    def observe(self, state: EnvState) -> Observation:
        return state.swipe.obs

    # --- batches ----------------------------------------------------------------------------
    def _check_batch(self, batch: int):
        sim = self.cfg.sim
        if sim.impl == "warp" and batch > sim.warp_max_batch:
            raise ValueError(f"batch {batch} exceeds sim field 'warp_max_batch' "
                             f"({sim.warp_max_batch}): MuJoCo Warp allocates contacts for it")

    def batch_reset(self, key: jax.Array, batch: int, property_noise=None) -> EnvState:
        self._check_batch(batch)
        keys = jax.random.split(key, batch)
        return jax.vmap(lambda k: self.reset(k, property_noise))(keys)

    def batch_reset_to(self, scenes: SceneParams, key: jax.Array) -> EnvState:
        self._check_batch(jax.tree.leaves(scenes)[0].shape[0])
        return _per_scene(self.reset_to, scenes, key)

    def batch_step(self, state: EnvState, action: jax.Array,
                   property_noise=None) -> tuple[EnvState, StepInfo]:
        self._check_batch(state.attempts.shape[0])
        return jax.vmap(lambda s, a: self.step(s, a, property_noise))(state, action)

    def batch_advance(self, state: EnvState, action: jax.Array, restart,
                      property_noise=None) -> tuple[EnvState, StepInfo]:
        if jnp.ndim(restart) != 0:
            raise ValueError("'restart' must be a single bool shared by the whole batch, "
                             f"got shape {jnp.shape(restart)}")
        self._check_batch(state.attempts.shape[0])
        return jax.vmap(lambda s, a: self.advance(s, a, restart, property_noise))(state, action)

    def batch_unswiped(self, scenes: SceneParams, key: jax.Array) -> EnvState:
        self._check_batch(jax.tree.leaves(scenes)[0].shape[0])
        return _per_scene(self.unswiped, scenes, key)


def _per_scene(fn, scenes: SceneParams, key: jax.Array):
    """fn(scene, key) over a batch of scenes, each with its own key split from `key`."""
    n = jax.tree.leaves(scenes)[0].shape[0]
    return jax.vmap(fn)(scenes, jax.random.split(key, n))


def jitted_reset_and_step(env: PaperStackEnv):
    """Batch `reset_to(scenes, key)` and `step(state, action)` sharing one compiled program,
    `batch_advance` (returned third): the swipe is compiled once instead of in each of two."""
    advance = jax.jit(env.batch_advance)
    unswiped = jax.jit(env.batch_unswiped)

    def reset_to(scenes: SceneParams, key: jax.Array) -> EnvState:
        state = unswiped(scenes, key)
        no_action = jnp.zeros(state.attempts.shape + (actions_lib.ACTION_DIM,), jnp.float32)
        return advance(state, no_action, True)[0]

    def step(state: EnvState, action) -> tuple[EnvState, StepInfo]:
        return advance(state, action, False)

    return reset_to, step, advance
