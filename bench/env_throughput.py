"""Throughput of the MJX environment (complete swipe + attempt) and of C MuJoCo on the CPU.

    python bench/env_throughput.py --json [--batch 4096] [--iters 3] [--x64]
        [--geometry '{"n_links": 8}']

Prints one JSON line: device, batch, physics_steps_per_s, attempts_per_s, compile_s, and
c_mujoco_steps_per_s for the same MJCF in C MuJoCo on all CPU cores (`mujoco.rollout`); on
Warp also the CUDA graphs it captured per timed step (bench/warp_graphs.py).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from arglists import add_impl_flags, impl_config, with_overrides  # noqa: E402
from warp_graphs import count_warp_captures, warp_graphs_kept  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=4096)
    ap.add_argument("--iters", type=int, default=3, help="timed batched steps after compile")
    ap.add_argument("--x64", action="store_true")
    ap.add_argument("--iterations", type=int, default=None)
    ap.add_argument("--ls-iterations", type=int, default=None)
    ap.add_argument("--c-batch", type=int, default=None, help="C MuJoCo attempts (default 8/core)")
    ap.add_argument("--skip-c", action="store_true")
    ap.add_argument("--physics-variant", default="default", help="a name in flipbot_jax.sim.PHYSICS_VARIANTS (default, ft_contact, ...)")
    ap.add_argument("--geometry", default="{}",
                    help="JSON overrides of the variant's StackGeometry, e.g. '{\"n_links\": 8}'")
    add_impl_flags(ap)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    import jax

    if args.x64:
        jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp

    from flipbot_jax.env import EnvConfig, PaperStackEnv, SceneDistribution
    from flipbot_jax.sim import physics_variant

    sim_cfg = with_overrides(physics_variant(args.physics_variant), geometry=args.geometry)
    sim_cfg = sim_cfg.with_solver(args.iterations, args.ls_iterations)
    sim_cfg = impl_config(sim_cfg, args, args.batch)
    scenes = SceneDistribution(scenarios=("book", "box", "single"),
                               papers=("printer", "coated", "plastic"),
                               tilts_deg=(0.0, 30.0, 60.0))
    env = PaperStackEnv(EnvConfig(sim=sim_cfg, scenes=scenes))
    steps_per_attempt = sim_cfg.motion.attempt_steps

    reset = jax.jit(lambda k: env.batch_reset(k, args.batch))
    step = jax.jit(env.batch_step)
    key = jax.random.PRNGKey(0)
    t0 = time.time()
    state = jax.block_until_ready(reset(key))
    reset_s = time.time() - t0
    actions = jax.random.uniform(jax.random.PRNGKey(1), (args.batch, 4), minval=-1, maxval=1)
    t0 = time.time()
    compiled = step.lower(state, actions).compile()
    compile_s = time.time() - t0 + reset_s
    state, info = jax.block_until_ready(compiled(state, actions))  # warm
    captures = count_warp_captures() if args.impl == "warp" else None
    t0 = time.time()
    diverged = 0
    for i in range(args.iters):
        actions = jax.random.uniform(jax.random.PRNGKey(2 + i), (args.batch, 4), minval=-1, maxval=1)
        state, info = compiled(state, actions)
        diverged += int(jnp.sum(info.diverged))
    jax.block_until_ready(state)
    wall = time.time() - t0
    attempts = args.batch * args.iters
    out = {
        "device": str(jax.devices()[0].device_kind),
        "batch": args.batch,
        "precision": "float64" if args.x64 else "float32",
        "solver_iterations": sim_cfg.geometry.solver_iterations,
        "ls_iterations": sim_cfg.geometry.ls_iterations,
        "physics_variant": args.physics_variant,
        "geometry_overrides": json.loads(args.geometry),
        "impl": args.impl,
        "warp_determinism": args.warp_determinism,
        "warp_graph_mode": sim_cfg.warp_graph_mode,
        "warp_graph_cache": sim_cfg.warp_graph_cache,
        "swipe_in_two_rollouts": sim_cfg.swipe_in_two_rollouts,
        # CUDA graphs Warp captured per timed step (each records a physics step's launches)
        "warp_graph_captures_per_step": captures["n"] / args.iters if captures else None,
        "warp_graphs_kept": warp_graphs_kept() if captures else None,
        "physics_steps_per_attempt": steps_per_attempt,
        "attempts_per_s": attempts / wall,
        "physics_steps_per_s": attempts * steps_per_attempt / wall,
        "compile_s": compile_s,
        "diverged_fraction": diverged / attempts,
        "success_rate_random_actions": float(jnp.mean(info.reward)),
    }
    print(json.dumps(out), file=sys.stderr, flush=True)  # the MJX figures, before the C run
    if not args.skip_c:
        out.update(c_mujoco_throughput(sim_cfg, args.c_batch))
        out["mjx_over_c"] = out["physics_steps_per_s"] / out["c_mujoco_steps_per_s"]
    print(json.dumps(out) if args.json else json.dumps(out, indent=1))


def c_mujoco_throughput(sim_cfg, batch=None):
    """Steps/s of the same attempt's physics in C MuJoCo on every core (float64)."""
    from flipbot_jax import schedule
    from flipbot_jax.cmujoco import CSimulator
    from flipbot_jax.papers import PRINTER
    from flipbot_jax.scene import nominal_scene

    ncpu = os.cpu_count() or 1
    c = CSimulator(sim_cfg, nthread=ncpu)
    batch = batch or 8 * ncpu
    scene = nominal_scene("book", PRINTER, 0.0)
    m = c.scene_model(scene)
    state = c.initial_state(m)
    motion = sim_cfg.motion
    ctrls = schedule.whole_attempt_controls(
        c.mapper.surface_height(scene), sim_cfg.geometry.pad_radius_m, np.zeros(2),
        np.array([0.0, -0.001, 0.0, 1.0]), motion)[None].repeat(batch, 0)
    states = state[None].repeat(batch, 0)
    c.rollout([m] * 2, states[:2], ctrls[:2])  # warm the pool
    t0 = time.time()
    c.rollout([m] * batch, states, ctrls)
    wall = time.time() - t0
    return {"c_mujoco_steps_per_s": batch * ctrls.shape[1] / wall, "c_mujoco_threads": ncpu,
            "c_mujoco_solver_iterations": int(m.opt.iterations)}


if __name__ == "__main__":
    main()
