"""Cost of a batched sweep against one member, measured side by side in one process.

    python bench/sweep_speed.py --json [--preset gpu] [--members 32] [--set KEY=VALUE ...]

Trains one member, then a group of `--members` members that differ in learning rate (a traced
value: one compiled program), with the same config. Prints device, members, the wall-clock
of each (compile included, and per iteration after the first), and `ratio` = sweep wall-clock
/ single-member wall-clock (target on one accelerator: <= 2).
"""

from __future__ import annotations

import argparse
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
    return dict(total_s=total, first_iteration_s=marks[0] - t0, steady_iteration_s=steady)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="gpu")
    ap.add_argument("--members", type=int, default=32)
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.members < 1:
        ap.error("--members must be >= 1")

    import jax
    import numpy as np

    from flipbot_jax import config_io
    from flipbot_jax.training import config, sweep

    base = config.with_overrides(config.PRESETS[args.preset], config_io.parse_set(args.set))
    rates = np.geomspace(3e-4, 1e-2, args.members) if args.members > 1 else [base.sac.learning_rate]
    spec = sweep.SweepSpec(base, (("sac.learning_rate", tuple(float(r) for r in rates)),), (0,))
    (group,) = spec.groups()
    single = timed_group(group[:1], sweep)
    many = timed_group(group, sweep)
    result = dict(device=jax.devices()[0].device_kind, devices=jax.device_count(),
                  preset=args.preset, backend=base.sim.backend, num_envs=base.num_envs,
                  iterations=base.iterations, members=args.members,
                  single=single, sweep=many, ratio=many["total_s"] / single["total_s"],
                  steady_ratio=(many["steady_iteration_s"] / single["steady_iteration_s"]
                                if single["steady_iteration_s"] else None))
    print(json.dumps(result) if args.json else json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
