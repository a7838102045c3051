"""Throughput of the environment (complete swipe + attempt) on a backend, and of C MuJoCo
stepping the same attempt's physics on every CPU core.

    python bench/env_throughput.py --json [--backend jax|warp|c] [--batch 4096] [--iters 3]
        [--set sim.geometry.n_links=8]

Prints one JSON line: device, batch, physics_steps_per_s, attempts_per_s, compile_s, and
c_mujoco_steps_per_s for the same MJCF in C MuJoCo on all CPU cores (`mujoco.rollout`).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from common import ALL_SCENES, add_sim_flags, settings, sim_config  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--batch", type=int, default=4096)
    ap.add_argument("--iters", type=int, default=3, help="timed batched steps after compile")
    ap.add_argument("--c-batch", type=int, default=None, help="C MuJoCo attempts (default 8/core)")
    ap.add_argument("--skip-c", action="store_true")
    add_sim_flags(ap)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.batch < 1 or args.iters < 1:
        ap.error("--batch and --iters must be positive")
    sim_cfg = sim_config(args, args.batch)

    import jax
    import jax.numpy as jnp

    from flipbot_jax.env.env import EnvConfig, PaperStackEnv
    from flipbot_jax.env.scenes import SceneDistribution

    env = PaperStackEnv(EnvConfig(sim=sim_cfg, scenes=SceneDistribution(**ALL_SCENES)))
    steps_per_attempt = sim_cfg.motion.attempt_steps
    reset = jax.jit(lambda k: env.batch_reset(k, args.batch))
    step = jax.jit(env.batch_step)
    t0 = time.time()
    state = jax.block_until_ready(reset(jax.random.PRNGKey(0)))
    reset_s = time.time() - t0
    actions = jax.random.uniform(jax.random.PRNGKey(1), (args.batch, 4), minval=-1, maxval=1)
    t0 = time.time()
    compiled = step.lower(state, actions).compile()
    compile_s = time.time() - t0 + reset_s
    state, info = jax.block_until_ready(compiled(state, actions))  # warm
    t0 = time.time()
    diverged = 0
    for i in range(args.iters):
        actions = jax.random.uniform(jax.random.PRNGKey(2 + i), (args.batch, 4), minval=-1,
                                     maxval=1)
        state, info = compiled(state, actions)
        diverged += int(jnp.sum(info.diverged))
    jax.block_until_ready(state)
    wall = time.time() - t0
    attempts = args.batch * args.iters
    out = {"device": str(jax.devices()[0].device_kind), "batch": args.batch,
           **settings(sim_cfg), "physics_steps_per_attempt": steps_per_attempt,
           "attempts_per_s": attempts / wall,
           "physics_steps_per_s": attempts * steps_per_attempt / wall, "compile_s": compile_s,
           "diverged_fraction": diverged / attempts,
           "success_rate_random_actions": float(jnp.mean(info.reward))}
    print(json.dumps(out), file=sys.stderr, flush=True)  # the figures so far, before C's
    if not args.skip_c:
        out.update(c_mujoco_throughput(sim_cfg, args.c_batch))
        out["over_c"] = out["physics_steps_per_s"] / out["c_mujoco_steps_per_s"]
    print(json.dumps(out) if args.json else json.dumps(out, indent=1))


def c_mujoco_throughput(sim_cfg, batch=None):
    """Steps/s of one attempt's physics (settle, swipe, act to a known surface) in C MuJoCo on
    every core (float64, `mujoco.rollout`)."""
    import dataclasses

    import jax
    import mujoco
    from mujoco import rollout

    from flipbot_jax.papers import PRINTER
    from flipbot_jax.physics import motion
    from flipbot_jax.physics.c_backend import CPhysics
    from flipbot_jax.physics.scene import nominal_scene

    ncpu = os.cpu_count() or 1
    c = CPhysics(dataclasses.replace(sim_cfg, backend="c"), threads=ncpu)
    batch = batch or 8 * ncpu
    scene = nominal_scene("book", PRINTER, 0.0)
    scenes = jax.tree.map(lambda x: np.asarray(x)[None], scene)
    (m,) = c.models(scenes)
    state = c._initial_states(scenes)[0]
    ctrls = motion.whole_attempt_controls(
        c.mapper.surface_height(scene), sim_cfg.geometry.pad_radius_m, np.zeros(2),
        np.array([0.0, -0.001, 0.0, 1.0]), sim_cfg.motion)[None].repeat(batch, 0)
    states = state[None].repeat(batch, 0)
    datas = [mujoco.MjData(m) for _ in range(ncpu)]
    rollout.rollout([m] * 2, datas, states[:2], ctrls[:2])  # warm the pool
    t0 = time.time()
    rollout.rollout([m] * batch, datas, states, ctrls)
    wall = time.time() - t0
    return {"c_mujoco_steps_per_s": batch * ctrls.shape[1] / wall, "c_mujoco_threads": ncpu,
            "c_mujoco_solver_iterations": int(m.opt.iterations)}


if __name__ == "__main__":
    main()
