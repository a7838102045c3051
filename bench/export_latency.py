"""Latency of the exported NumPy policy's `act` on one CPU core.

    python bench/export_latency.py --json [--export EXPORT_DIR] [--n 5000]

Without --export, a freshly initialised policy is exported to a temporary folder first.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def fresh_export(folder: str) -> str:
    import jax

    from flipbot_jax.agents.sac.learner import SAC, SACConfig
    from flipbot_jax.export.export import export_policy
    from flipbot_jax.training.config import PRESETS

    sac = SAC(SACConfig(), (60, 60))
    state = sac.init(jax.random.PRNGKey(0), 64)
    export_policy(sac, state, PRESETS["cpu"], os.path.join(folder, "policy"))
    return os.path.join(folder, "policy")


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--export", default=None)
    ap.add_argument("--n", type=int, default=5000)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    except (AttributeError, OSError):
        pass
    folder = args.export or fresh_export(tempfile.mkdtemp())
    sys.path.insert(0, folder)
    import flipbot_policy

    policy = flipbot_policy.Policy.load(folder)
    rng = np.random.default_rng(0)
    depth = 0.24 + 0.001 * rng.standard_normal((args.n, 60, 60))
    ft = 0.1 * rng.standard_normal((args.n, 6))
    for i in range(100):
        policy.act(depth[i], ft[i])
    times = np.empty(args.n)
    for i in range(args.n):
        t = time.perf_counter()
        policy.act(depth[i], ft[i])
        times[i] = time.perf_counter() - t
    out = {"median_us": float(np.median(times) * 1e6), "p99_us": float(np.percentile(times, 99) * 1e6),
           "n": args.n, "export": args.export or "fresh", "threads": "1 core (affinity)"}
    print(json.dumps(out) if args.json else json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
