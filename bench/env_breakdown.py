"""Where the time of one batched environment step goes: its parts compiled and timed apart.

    python bench/env_breakdown.py --json [--batch 4096] [--parts depth,swipe,attempt,physics,step]

At one batch size, each part is its own jitted program over the batch, timed after a warm call:
  depth    the depth crop's ray cast alone, on the post-swipe states;
  swipe    settle, look (the ray cast), touch, rub, sense: the swipe of a reset, laid out as
           `--swipe-program` says (two rollouts around the look, or one scan with the look a
           conditional inside it: SimConfig.swipe_program);
  swipe_state  the same, returning the physics state and the observation, not the whole data;
  settle / settle_data  the swipe's settle alone (its rollout from rest), returning a number
           made of every step's F/T reading and the final qpos, or the whole data;
  settle_ft_mean  the settle returning the F/T mean over its tare window, summed in the
           scan's carry (as the swipe does since 2026-12-22), and the final qpos;
  touch / touch_data    the swipe's touch alone (its rollout from the settled state, to the
           surface its look planned; both computed before the timing), the same two ways;
  attempt  move, push, close, hold from the post-swipe states, and the count;
  physics  the same number of physics steps as swipe + attempt, one scan, no ray cast
           (what bench/physics_scaling.py times);
  step     the whole environment step, attempt then the next swipe (bench/env_throughput.py).
Prints one JSON line per part as it finishes (device, batch, part, seconds per call, physics
steps per call and per second), so that a run cut short keeps what it measured. On Warp each
line also counts the CUDA graphs Warp captured per timed call: in its default GPU mode Warp
replays a captured graph only for the buffer addresses it was captured with, and capturing
again re-records every launch of a step from Python; `--warp-graph-cache N` lets each Warp
call site keep N graphs (default Warp's own 32; flipbot_jax.sim.SimConfig.warp_graph_cache).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from arglists import add_impl_flags, impl_config  # noqa: E402
from warp_graphs import count_warp_captures, warp_graphs_kept  # noqa: E402

PARTS = ("depth", "swipe", "swipe_state", "settle", "settle_data", "settle_ft_mean", "touch",
         "touch_data", "attempt", "physics", "step")


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=4096)
    ap.add_argument("--parts", default=",".join(PARTS), help=f"comma-separated, of {PARTS}")
    ap.add_argument("--repeats", type=int, default=1, help="timed calls after the warm one")
    add_impl_flags(ap)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    parts = [p for p in args.parts.split(",") if p]
    unknown = [p for p in parts if p not in PARTS]
    if unknown or not parts:
        raise SystemExit(f"--parts: unknown {unknown or 'empty list'}; expected some of {PARTS}")
    if args.batch < 1 or args.repeats < 1:
        raise SystemExit("--batch and --repeats must be positive")

    import jax
    import jax.numpy as jnp

    from flipbot_jax import schedule
    from flipbot_jax.env import EnvConfig, PaperStackEnv, SceneDistribution
    from flipbot_jax.sim import SimConfig
    from flipbot_jax.swipe import look
    from physics_scaling import whole_attempt_physics

    scenes = SceneDistribution(scenarios=("book", "box", "single"),
                               papers=("printer", "coated", "plastic"),
                               tilts_deg=(0.0, 30.0, 60.0))
    sim_cfg = impl_config(SimConfig(), args, args.batch)
    env = PaperStackEnv(EnvConfig(sim=sim_cfg, scenes=scenes))
    sim, motion = env.sim, sim_cfg.motion

    state = jax.block_until_ready(jax.jit(lambda k: env.batch_reset(k, args.batch))(
        jax.random.PRNGKey(0)))
    actions = jax.random.uniform(jax.random.PRNGKey(1), (args.batch, 4), minval=-1, maxval=1)

    def depth(s):
        return jax.vmap(lambda sc, sw: sim.depth_image(sim.scene_model(sc), sw.data))(
            s.scene, s.swipe)

    def swipe(s):
        return env.batch_reset_to(s.scene, jax.random.PRNGKey(3))

    def swipe_state(s):
        sw = swipe(s).swipe
        d = sw.data
        return d.qpos, d.qvel, d.act, d.qacc_warmstart, sw.obs, sw.end_pose, sw.diverged

    def settled(sc, ft_window=None):
        m = sim.scene_model(sc)
        return sim.rollout(m, sim.initial_data(m, sc), schedule.settle_controls(motion, jnp),
                           ft_window=ft_window)

    def summary(run):   # a number that keeps the rollout's F/T and final state in the program
        return jnp.sum(run.ft) + jnp.sum(run.data.qpos)

    def settle(s):
        return jax.vmap(lambda sc: summary(settled(sc)))(s.scene)

    def settle_ft_mean(s):
        return jax.vmap(lambda sc: summary(settled(sc, motion.tare_window())))(s.scene)

    def settle_data(s):
        return jax.vmap(lambda sc: settled(sc).data)(s.scene)

    def touch_inputs(s):   # the settled state and the touch its look planned
        def one(sc, key):
            d = settled(sc).data
            return d, look(sim, sim.scene_model(sc), sc, d, key)[1]
        return jax.vmap(one)(s.scene, jax.random.split(jax.random.PRNGKey(3), args.batch))

    def touched(sc, d, ctrls):
        return sim.rollout(sim.scene_model(sc), d, ctrls)

    def touch(s, d, ctrls):
        return jax.vmap(lambda *a: summary(touched(*a)))(s.scene, d, ctrls)

    def touch_data(s, d, ctrls):
        return jax.vmap(lambda *a: touched(*a).data)(s.scene, d, ctrls)

    def attempts(s, a):   # the outcome only: the next scene it also draws is left out
        return jax.vmap(lambda si, ai: env._attempt(si, ai, None)[0])(s, a)

    def physics(s, a):
        n = motion.attempt_steps
        return jax.vmap(lambda sc, ai: whole_attempt_physics(env, sc, ai, n))(s.scene, a)

    touch_args = ((state, *jax.block_until_ready(jax.jit(touch_inputs)(state)))
                  if {"touch", "touch_data"} & set(parts) else None)
    programs = {"depth": (depth, (state,), 0),
                "swipe": (swipe, (state,), motion.settle_steps + motion.swipe_steps),
                "swipe_state": (swipe_state, (state,), motion.settle_steps + motion.swipe_steps),
                "settle": (settle, (state,), motion.settle_steps),
                "settle_data": (settle_data, (state,), motion.settle_steps),
                "settle_ft_mean": (settle_ft_mean, (state,), motion.settle_steps),
                "touch": (touch, touch_args, motion.swipe_steps),
                "touch_data": (touch_data, touch_args, motion.swipe_steps),
                "attempt": (attempts, (state, actions), motion.act_steps),
                "physics": (physics, (state, actions), motion.attempt_steps),
                "step": (env.batch_step, (state, actions), motion.attempt_steps)}
    captures = count_warp_captures() if args.impl == "warp" else None
    for part in parts:
        fn, fn_args, steps = programs[part]
        t0 = time.time()
        compiled = jax.jit(fn).lower(*fn_args).compile()
        compile_s = time.time() - t0
        jax.block_until_ready(compiled(*fn_args))   # warm
        captured_before = captures["n"] if captures else 0
        t0 = time.time()
        for _ in range(args.repeats):
            out = compiled(*fn_args)
        jax.block_until_ready(out)
        call_s = (time.time() - t0) / args.repeats
        row = {"device": str(jax.devices()[0].device_kind), "batch": args.batch, "part": part,
               "impl": args.impl, "warp_determinism": args.warp_determinism,
               "warp_graph_mode": sim_cfg.warp_graph_mode,
               "warp_graph_cache": sim_cfg.warp_graph_cache,
               "swipe_in_two_rollouts": sim_cfg.swipe_in_two_rollouts,
               "warp_graph_captures_per_call": (
                   (captures["n"] - captured_before) / args.repeats if captures else None),
               "warp_graphs_kept": warp_graphs_kept() if captures else None,
               "call_s": call_s, "compile_s": compile_s, "physics_steps": steps,
               "physics_steps_per_s": args.batch * steps / call_s if steps else None}
        print(json.dumps(row) if args.json else json.dumps(row, indent=1), flush=True)


if __name__ == "__main__":
    main()
