"""Where the time of one batched environment step goes: its parts compiled and timed apart.

    python bench/env_breakdown.py --json [--backend jax] [--batch 4096] [--parts swipe,attempt]

At one batch size, each part is its own jitted program over the batch, timed after a warm call:
  depth    the depth crop's ray cast alone, on the post-swipe states;
  swipe    settle, look (the ray cast), touch, rub, sense: the swipe of a reset;
  settle   the swipe's settle alone (its rollout from rest, the F/T mean of its tare window);
  touch    the swipe's touch alone (its rollout from the settled state, to the surface its look
           planned; both computed before the timing);
  attempt  move, push, close, hold from the post-swipe states, and the count;
  step     the whole environment step, attempt then the next swipe (bench/env_throughput.py).
Prints one JSON line per part as it finishes (device, batch, part, seconds per call, physics
steps per call and per second), so that a run cut short keeps what it measured.

For a kernel-level account (bench/kernel_account.py) one more call of each part can be traced
with JAX's profiler (`--trace DIR`: DIR/PART, a Perfetto trace of every kernel, Warp's too) or
bracketed by the CUDA profiler's start and stop (`--profile-range`, for
`ncu --profile-from-start off`).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from common import ALL_SCENES, add_sim_flags, settings, sim_config  # noqa: E402

PARTS = ("depth", "swipe", "settle", "touch", "attempt", "step")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--batch", type=int, default=4096)
    ap.add_argument("--parts", default=",".join(PARTS), help=f"comma-separated, of {PARTS}")
    ap.add_argument("--repeats", type=int, default=1, help="timed calls after the warm one")
    add_sim_flags(ap)
    ap.add_argument("--trace", default=None, metavar="DIR",
                    help="trace one more call of each part with jax.profiler into DIR/PART")
    ap.add_argument("--profile-range", action="store_true",
                    help="bracket one more call of each part by cuProfilerStart / Stop (ncu)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    parts = [p for p in args.parts.split(",") if p]
    unknown = [p for p in parts if p not in PARTS]
    if unknown or not parts:
        raise SystemExit(f"--parts: unknown {unknown or 'empty list'}; expected some of {PARTS}")
    if args.batch < 1 or args.repeats < 1:
        raise SystemExit("--batch and --repeats must be positive")
    sim_cfg = sim_config(args, args.batch)

    import jax

    from flipbot_jax.env.env import EnvConfig, PaperStackEnv
    from flipbot_jax.env.scenes import SceneDistribution
    from flipbot_jax.env.swipe import look
    from flipbot_jax.physics import motion

    env = PaperStackEnv(EnvConfig(sim=sim_cfg, scenes=SceneDistribution(**ALL_SCENES)))
    physics, mo = env.physics, sim_cfg.motion
    state = jax.block_until_ready(jax.jit(lambda k: env.batch_reset(k, args.batch))(
        jax.random.PRNGKey(0)))
    actions = jax.random.uniform(jax.random.PRNGKey(1), (args.batch, 4), minval=-1, maxval=1)
    keys = jax.random.split(jax.random.PRNGKey(3), args.batch)
    settle_ctrls = motion.settle_controls(mo, jax.numpy, physics.float_dtype)

    def settled(sc):
        m = physics.scene_model(sc)
        return physics.rollout(m, physics.initial_data(m, sc), settle_ctrls,
                               ft_window=mo.tare_window(), drag_steps=())

    def depth(s):
        return jax.vmap(lambda sc, sw: physics.depth_image(physics.scene_model(sc), sw.data))(
            s.scene, s.swipe)

    def swipe(s):
        return env.batch_reset_to(s.scene, jax.random.PRNGKey(3))

    def settle(s):
        return jax.vmap(settled)(s.scene)

    def touch_inputs(s):   # the settled state and the touch its look planned
        def one(sc, key):
            d = settled(sc).data
            return d, look(physics, physics.scene_model(sc), sc, d, key).touch
        return jax.vmap(one)(s.scene, keys)

    def touch(s, d, ctrls):
        return jax.vmap(lambda sc, d, c: physics.rollout(
            physics.scene_model(sc), d, c, ft_window=mo.ft_window(), drag_steps=()))(
            s.scene, d, ctrls)

    def attempt(s, a):   # the outcome only: the next scene it also draws is left out
        return jax.vmap(lambda si, ai: env._attempt(si, ai)[0])(s, a)

    touch_args = ((state, *jax.block_until_ready(jax.jit(touch_inputs)(state)))
                  if "touch" in parts else None)
    programs = {"depth": (depth, (state,), 0),
                "swipe": (swipe, (state,), mo.settle_steps + mo.swipe_steps),
                "settle": (settle, (state,), mo.settle_steps),
                "touch": (touch, touch_args, mo.swipe_steps),
                "attempt": (attempt, (state, actions), mo.act_steps),
                "step": (env.batch_step, (state, actions), mo.attempt_steps)}
    cuda = ctypes.CDLL("libcuda.so.1") if args.profile_range else None
    for part in parts:
        fn, fn_args, steps = programs[part]
        t0 = time.time()
        compiled = jax.jit(fn).lower(*fn_args).compile()
        compile_s = time.time() - t0
        jax.block_until_ready(compiled(*fn_args))   # warm
        t0 = time.time()
        for _ in range(args.repeats):
            out = compiled(*fn_args)
        jax.block_until_ready(out)
        call_s = (time.time() - t0) / args.repeats
        row = {"device": str(jax.devices()[0].device_kind), "batch": args.batch, "part": part,
               **settings(sim_cfg), "call_s": call_s, "compile_s": compile_s,
               "physics_steps": steps,
               "physics_steps_per_s": args.batch * steps / call_s if steps else None}
        print(json.dumps(row) if args.json else json.dumps(row, indent=1), flush=True)
        if args.trace:
            with jax.profiler.trace(os.path.join(args.trace, part), create_perfetto_trace=True):
                jax.block_until_ready(compiled(*fn_args))
        if cuda:   # the CUDA driver's profiler range: ncu profiles this call only
            cuda.cuProfilerStart()
            jax.block_until_ready(compiled(*fn_args))
            cuda.cuProfilerStop()


if __name__ == "__main__":
    main()
