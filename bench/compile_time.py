"""Tracing and XLA compilation time of the environment's reset and step on a backend.

    python bench/compile_time.py --json [--backend jax] [--batch 4] [--motion short|default]

Prints one JSON line: device, batch, motion, and for `reset` (settle + swipe), `step`
(attempt + the next swipe) and `advance` (both in one program, as the table and the
environment tests compile them) the seconds to trace and lower (`trace_s`) and to compile
(`compile_s`). `--motion short` is the phase lengths of the environment tests.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from common import add_sim_flags, settings, sim_config  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--batch", type=int, default=4)
    ap.add_argument("--motion", choices=("short", "default"), default="short")
    add_sim_flags(ap)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.batch < 1:
        ap.error("--batch must be a positive integer")
    sim_cfg = sim_config(args, args.batch)

    import jax
    import jax.numpy as jnp

    from flipbot_jax.env import env as env_lib
    from flipbot_jax.physics import motion

    if args.motion == "short":
        sim_cfg = dataclasses.replace(sim_cfg, motion=motion.SHORT_MOTION)
    env = env_lib.PaperStackEnv(env_lib.EnvConfig(sim=sim_cfg))
    key = jax.random.PRNGKey(0)
    out = {"device": str(jax.devices()[0].device_kind), "batch": args.batch,
           "motion": args.motion, **settings(sim_cfg)}

    def timed(name, fn, *fn_args):
        t0 = time.perf_counter()
        lowered = jax.jit(fn).lower(*fn_args)
        t1 = time.perf_counter()
        compiled = lowered.compile()
        t2 = time.perf_counter()
        out[f"{name}_trace_s"], out[f"{name}_compile_s"] = t1 - t0, t2 - t1
        print(f"{name}: trace {t1 - t0:.1f} s, compile {t2 - t1:.1f} s", file=sys.stderr,
              flush=True)
        return compiled

    reset = timed("reset", lambda k: env.batch_reset(k, args.batch), key)
    state = jax.block_until_ready(reset(key))
    actions = jnp.zeros((args.batch, 4))
    timed("step", env.batch_step, state, actions)
    out["reset_and_step_s"] = sum(out[f"{n}_{p}_s"] for n in ("reset", "step")
                                  for p in ("trace", "compile"))
    unswiped = jax.jit(env.batch_unswiped)(state.scene, key)
    timed("advance", env.batch_advance, unswiped, actions, True)
    out["advance_s"] = out["advance_trace_s"] + out["advance_compile_s"]
    print(json.dumps(out) if args.json else json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
