"""The vectorised paper-stack environment: reset / step as pure functions of explicit state.

One step is one attempt: the action is executed from the post-swipe state of the current
page, sheets are counted from the simulated state, the stack advances (pages flipped, sheets
taken out), and the swipe of the next attempt produces the next observation. A book or box
that is done (fewer sheets left than the dynamic top layers) is replaced by a fresh one.
`vmap` is applied here, in `batch_reset` / `batch_step`, and nowhere else.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from flipbot_jax import actions as actions_lib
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
        k_swipe, k_next = jax.random.split(key)
        sw = swipe(self.sim, self.sim.scene_model(scene), scene, k_swipe)
        zero = jnp.int32(0)
        return EnvState(scene=scene, swipe=sw, key=k_next, attempts=zero, successes=zero,
                        diverged=sw.diverged.astype(jnp.int32), stacks_done=zero)

    def reset(self, key: jax.Array, property_noise=None) -> EnvState:
        k_scene, k_rest = jax.random.split(key)
        return self.reset_to(self.sample_scene(k_scene, property_noise), k_rest)

    def step(self, state: EnvState, action: jax.Array,
             property_noise=None) -> tuple[EnvState, StepInfo]:
        """One attempt with action in [-1, 1]^4, then the swipe of the next attempt."""
        grid = self.cfg.grid
        action_si = grid.physical(grid.snap(action, jnp), jnp)
        scene, sw = state.scene, state.swipe
        out = attempt(self.sim, self.sim.scene_model(scene), sw.data, scene, sw.end_pose,
                      action_si, sw.diverged)
        k_next, k_swipe, k_carry = jax.random.split(state.key, 3)
        nxt, done = self.next_scene(scene, out.sheets_moved, k_next, property_noise)
        new_sw = swipe(self.sim, self.sim.scene_model(nxt), nxt, k_swipe)
        reward = out.reward
        info = StepInfo(reward=reward, sheets_moved=out.sheets_moved, mode=out.mode,
                        diverged=out.diverged, duration_s=out.duration_s, stack_done=done,
                        page=scene.page, scenario=scene.scenario)
        new_state = EnvState(
            scene=nxt, swipe=new_sw, key=k_carry, attempts=state.attempts + 1,
            successes=state.successes + reward.astype(jnp.int32),
            diverged=state.diverged + new_sw.diverged.astype(jnp.int32)
            + out.diverged.astype(jnp.int32),
            stacks_done=state.stacks_done + done.astype(jnp.int32))
        return new_state, info

    def observe(self, state: EnvState) -> Observation:
        return state.swipe.obs

    # --- batches ----------------------------------------------------------------------------
    def batch_reset(self, key: jax.Array, batch: int, property_noise=None) -> EnvState:
        keys = jax.random.split(key, batch)
        return jax.vmap(lambda k: self.reset(k, property_noise))(keys)

    def batch_reset_to(self, scenes: SceneParams, key: jax.Array) -> EnvState:
        n = jax.tree.leaves(scenes)[0].shape[0]
        return jax.vmap(self.reset_to)(scenes, jax.random.split(key, n))

    def batch_step(self, state: EnvState, action: jax.Array,
                   property_noise=None) -> tuple[EnvState, StepInfo]:
        return jax.vmap(lambda s, a: self.step(s, a, property_noise))(state, action)
