"""A batched sweep against one run of as many environments, measured side by side in one process.

    python bench/sweep_speed.py --json [--preset gpu] [--members 64] [--set num_envs=256 ...]

Trains a group of `--members` members that differ in learning rate (a traced value: one
compiled program), then one run with members x num_envs environments and otherwise the same
config. Prints the wall-clock of each (compile included), the seconds per iteration after the
first, and the attempts per second after the first iteration, learning included:
`attempts_ratio` = the sweep's / the single run's (target on one accelerator: >= 0.9).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def timed_group(members, sweep):
    marks = []
    t0 = time.time()

    def mark(*_):   # each iteration's end, also on stderr: a run cut short still tells
        marks.append(time.time())
        print(f"sweep_speed: {len(members)} member(s), iteration {len(marks)} at "
              f"{marks[-1] - t0:.1f} s", file=sys.stderr, flush=True)

    sweep.train_group(sweep.group_trainer(members), members, mark)
    total = time.time() - t0
    steady = (marks[-1] - marks[0]) / (len(marks) - 1) if len(marks) > 1 else None
    attempts = len(members) * members[0].cfg.num_envs
    return dict(members=len(members), num_envs=members[0].cfg.num_envs, total_s=total,
                first_iteration_s=marks[0] - t0, steady_iteration_s=steady,
                attempts_per_s=attempts / steady if steady else None)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--preset", default="gpu")
    ap.add_argument("--members", type=int, default=64)
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.members < 1:
        ap.error("--members must be >= 1")

    import jax
    import numpy as np

    from flipbot_jax import config_io
    from flipbot_jax.training import config, sweep

    try:
        base = config.with_overrides(config.PRESETS[args.preset], config_io.parse_set(args.set))
    except (KeyError, ValueError) as err:
        raise SystemExit(f"error: {err}") from None
    rates = np.geomspace(3e-4, 1e-2, args.members) if args.members > 1 else [
        base.sac.learning_rate]
    spec = sweep.SweepSpec(base, (("sac.learning_rate", tuple(float(r) for r in rates)),), (0,))
    (group,) = spec.groups()
    many = timed_group(group, sweep)
    wide = dataclasses.replace(base, num_envs=args.members * base.num_envs,
                               learning_starts=args.members * base.learning_starts)
    single = timed_group([sweep.Member(0, "", 0, wide)], sweep)
    result = dict(device=jax.devices()[0].device_kind, devices=jax.device_count(),
                  preset=args.preset, backend=base.sim.backend, iterations=base.iterations,
                  sweep=many, single=single,
                  attempts_ratio=(many["attempts_per_s"] / single["attempts_per_s"]
                                  if single["attempts_per_s"] and many["attempts_per_s"]
                                  else None))
    print(json.dumps(result) if args.json else json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
