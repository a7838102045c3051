"""MJX physics alone (no ray cast, no learner): steps/s against batch size.

    python bench/physics_scaling.py --json --batches 4096,16384,32768 [--steps 790]

For each batch size, every environment draws one of the 27 scenes and runs the controls of a
whole attempt (settle, swipe to the surface height the model knows, a random action), the same
controls the C MuJoCo figure of `bench/env_throughput.py` steps. Prints one JSON line per batch
size: device, batch, steps, physics_steps_per_s, compile_s, and XLA_FLAGS as set. How the cost
of a batched step grows with the batch tells whether the GPU is busy or waiting on launches.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from arglists import add_impl_flags, impl_config, int_list  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--batches", default="4096", help="comma-separated batch sizes")
    ap.add_argument("--steps", type=int, default=None,
                    help="physics steps per rollout (default: a whole attempt)")
    ap.add_argument("--repeats", type=int, default=2, help="timed rollouts after the warm one")
    ap.add_argument("--iterations", type=int, default=None, help="Newton iterations")
    ap.add_argument("--ls-iterations", type=int, default=None, help="line-search steps")
    ap.add_argument("--physics-variant", default="default", help="a name in flipbot_jax.sim.PHYSICS_VARIANTS (default, ft_contact, ...)")
    add_impl_flags(ap)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    batches = int_list(args.batches, "--batches", 1)

    from flipbot_jax.env import EnvConfig, PaperStackEnv, SceneDistribution
    from flipbot_jax.sim import physics_variant

    scenes = SceneDistribution(scenarios=("book", "box", "single"),
                               papers=("printer", "coated", "plastic"),
                               tilts_deg=(0.0, 30.0, 60.0))
    sim_cfg = physics_variant(args.physics_variant).with_solver(args.iterations,
                                                                args.ls_iterations)
    attempt_steps = sim_cfg.motion.attempt_steps
    n_steps = args.steps or attempt_steps
    if not 1 <= n_steps <= attempt_steps:
        raise SystemExit(f"--steps must be in [1, {attempt_steps}] (one attempt)")
    for batch in batches:
        # Warp's contact buffers are sized for the batch (warp_max_batch): one env per batch
        env = PaperStackEnv(EnvConfig(sim=impl_config(sim_cfg, args, batch), scenes=scenes))
        measure(env, batch, n_steps, args)


def whole_attempt_physics(env, p, action, n_steps: int):
    """The first n_steps physics steps of an attempt's controls (settle, swipe to the surface
    the model knows, the action in [-1, 1]^4) from scene p at rest, no ray cast; returns a
    scalar of the final state, so that nothing is left out of the program."""
    import jax.numpy as jnp

    from flipbot_jax import schedule

    sim, grid = env.sim, env.cfg.grid
    m = sim.scene_model(p)
    ctrls = schedule.whole_attempt_controls(
        sim.mapper.surface_height(p, jnp), env.cfg.sim.geometry.pad_radius_m, p.pad_offset_m,
        grid.physical(grid.snap(action, jnp), jnp), env.cfg.sim.motion, jnp)[:n_steps]
    run = sim.rollout(m, sim.initial_data(m, p), ctrls)
    return jnp.sum(run.drag[-1]) + jnp.sum(run.data.qpos)


def measure(env, batch, n_steps, args):
    """Compile and time `args.repeats` batched rollouts of `n_steps`; print one JSON row."""
    import jax

    def one(key):
        k_scene, k_act = jax.random.split(key)
        action = jax.random.uniform(k_act, (4,), minval=-1, maxval=1)
        return whole_attempt_physics(env, env.sample_scene(k_scene), action, n_steps)

    run = jax.jit(lambda key, n: jax.vmap(one)(jax.random.split(key, n)), static_argnums=1)
    t0 = time.time()
    compiled = run.lower(jax.random.PRNGKey(0), batch).compile()
    compile_s = time.time() - t0
    jax.block_until_ready(compiled(jax.random.PRNGKey(1)))  # warm
    t0 = time.time()
    for i in range(args.repeats):
        out = compiled(jax.random.PRNGKey(2 + i))
    jax.block_until_ready(out)
    wall = (time.time() - t0) / args.repeats
    row = {"device": str(jax.devices()[0].device_kind), "batch": batch, "steps": n_steps,
           "physics_steps_per_s": batch * n_steps / wall,
           "batched_step_ms": 1e3 * wall / n_steps, "compile_s": compile_s,
           "solver_iterations": env.cfg.sim.geometry.solver_iterations,
           "ls_iterations": env.cfg.sim.geometry.ls_iterations,
           "physics_variant": args.physics_variant, "impl": args.impl,
           "warp_determinism": args.warp_determinism,
           "xla_flags": os.environ.get("XLA_FLAGS", "")}
    print(json.dumps(row) if args.json else json.dumps(row, indent=1), flush=True)


if __name__ == "__main__":
    main()
