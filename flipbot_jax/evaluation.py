"""Evaluation protocols on C MuJoCo with any policy callable (no JAX in the loop).

A policy is `act(depth (n, r, r), ft (n, 6)) -> (n, 4)` grid values (mm, mm, deg, close).
Protocols (the paper's): book = flip every page from the first to the last, box = take sheets
out until the box is empty, single = a fixed number of attempts on a lone sheet. A stack is
"empty" when only the dynamic top layers are left. Success = strictly one sheet.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from flipbot_jax.cmujoco import CSimulator
from flipbot_jax.papers import Paper
from flipbot_jax.scene import DEFAULT_PAGES, nominal_scene


@dataclasses.dataclass
class SceneResult:
    scenario: str
    paper: str
    tilt: float
    method: str
    attempts: int
    successes: int
    robot_s: float
    inference_s: float

    @property
    def sr(self) -> float:
        return self.successes / max(self.attempts, 1)

    def wilson(self, z: float = 1.96) -> tuple[float, float]:
        n, p = self.attempts, self.sr
        if n == 0:
            return 0.0, 1.0
        den = 1 + z**2 / n
        centre = (p + z**2 / (2 * n)) / den
        half = z * math.sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / den
        return max(0.0, centre - half), min(1.0, centre + half)

    @property
    def pph(self) -> float:
        return self.successes / ((self.robot_s + self.inference_s) / 3600.0)

    def row(self) -> dict:
        lo, hi = self.wilson()
        return dict(scenario=self.scenario, paper=self.paper, tilt=self.tilt, method=self.method,
                    sr=self.sr, sr_low=lo, sr_high=hi, pph=self.pph, attempts=self.attempts)


def run_protocol(csim: CSimulator, policy, method: str, scenario: str, paper: Paper,
                 tilt: float, seed: int, single_attempts: int = 100, batch: int = 1,
                 ft_noise: float = 0.002, depth_noise: float = 3e-4) -> SceneResult:
    """Run one scene's protocol with `batch` stacks in parallel (each runs the whole protocol)."""
    rng = np.random.default_rng(seed)
    n_pages = DEFAULT_PAGES[scenario]
    k = csim.cfg.geometry.n_sheets
    pages = np.zeros(batch, dtype=int)
    attempts = np.zeros(batch, dtype=int)
    done = np.zeros(batch, dtype=bool)
    successes, robot_s, infer_s = 0, 0.0, 0.0
    limit = single_attempts if scenario == "single" else 4 * n_pages
    while not done.all():
        live = np.nonzero(~done)[0]
        # nominal paper, sensor noise and a gripper calibration error per attempt
        scenes = [nominal_scene(scenario, paper, tilt, page=int(pages[i]), ft_noise_std=ft_noise,
                                depth_noise_std_m=depth_noise).replace(
                                    pad_offset_m=3e-4 * rng.standard_normal(2))
                  for i in live]
        models, states, obs, ends, div = csim.swipe(scenes, rng)
        t = time.perf_counter()
        values = np.asarray(policy(obs["depth"], obs["ft"]), dtype=np.float64)
        infer_s += time.perf_counter() - t
        si = values * np.array([1e-3, 1e-3, np.pi / 180, 1.0])
        out = csim.attempt(models, scenes, states, ends, si)
        moved = np.where(div, 0, out.sheets_moved)
        successes += int(((out.mode == 0) & ~div).sum())
        robot_s += float(out.duration_s.sum())
        for j, i in enumerate(live):
            attempts[i] += 1
            if scenario != "single":
                pages[i] += moved[j]
            if (scenario == "single" and attempts[i] >= single_attempts) or \
               (scenario != "single" and n_pages - pages[i] <= k) or attempts[i] >= limit:
                done[i] = True
    return SceneResult(scenario, paper.name, tilt, method, int(attempts.sum()), successes,
                       robot_s, infer_s)


def run_protocol_mjx(policy, method: str, scenario: str, paper_name: str, tilt: float, seed: int,
                     single_attempts: int = 100, batch: int = 4, sim_cfg=None,
                     _cache: dict = {}) -> SceneResult:
    """The same protocol with MJX physics (JAX env); the policy still gets NumPy arrays."""
    import jax

    from flipbot_jax.env import EnvConfig, PaperStackEnv, SceneDistribution
    from flipbot_jax.sim import SimConfig

    sim_cfg = sim_cfg or SimConfig()
    dist = SceneDistribution(scenarios=(scenario,), papers=(paper_name,), tilts_deg=(tilt,),
                             tilt_jitter_deg=0.0, property_noise=0.0)
    env = PaperStackEnv(EnvConfig(sim=sim_cfg, scenes=dist))
    key = (sim_cfg, batch)
    if key not in _cache:   # scenes are traced: one compiled reset / step per batch size
        _cache[key] = (jax.jit(env.batch_reset_to), jax.jit(env.batch_step))
    reset_to, step = _cache[key]
    k = jax.random.PRNGKey(seed)
    k_scene, k_reset = jax.random.split(k)
    scenes = jax.vmap(env.sample_scene)(jax.random.split(k_scene, batch))
    state = reset_to(scenes, k_reset)
    n_pages = DEFAULT_PAGES[scenario]
    limit = single_attempts if scenario == "single" else 4 * n_pages
    live = np.ones(batch, bool)
    attempts, successes, robot_s, infer_s = np.zeros(batch, int), 0, 0.0, 0.0
    while live.any():
        obs = jax.device_get(state.swipe.obs)
        t = time.perf_counter()
        values = np.asarray(policy(np.asarray(obs.depth), np.asarray(obs.ft)), dtype=np.float64)
        infer_s += time.perf_counter() - t
        action = np.asarray(env.cfg.grid.to_unit(values))
        state, info = step(state, action)
        info = jax.device_get(info)
        successes += int((np.asarray(info.reward) * live).sum())
        robot_s += float((np.asarray(info.duration_s) * live).sum())
        attempts += live
        finished = np.asarray(info.stack_done) | (attempts >= limit)
        live &= ~finished
    return SceneResult(scenario, paper_name, tilt, method, int(attempts.sum()), successes,
                       robot_s, infer_s)
