"""Flipbot's zero-shot gap on the books over training runs and evaluation seeds (C MuJoCo):

    python bench/zero_shot_seeds.py runs/seed0 runs/seed1 runs/seed2 --eval-seeds 6 --json

For each run folder (trained on printer paper only) and each evaluation seed 0..N-1, the book
protocol on every paper and tilt, scene by scene, as `eval.py --checkpoint RUN --no-flexflip
--scenario book --batch B --seed S` runs it (the same rows). The gap of one (run, seed) is
the issue's: the largest printer SR minus an unseen paper's SR at the same tilt (points).
Prints one JSON object: per run the SR of every (paper, tilt) per seed, their mean and
standard deviation, each seed's gap, the gap of the means, and how many seeds keep it within
`--limit`; and over all runs the same counts. A progress line per (run, seed) on stderr.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", help="training run folders (method flipbot)")
    ap.add_argument("--eval-seeds", type=int, default=6, help="evaluation seeds 0..N-1")
    ap.add_argument("--paper", action="append", default=None,
                    help="papers (default printer, coated, plastic); printer is always added")
    ap.add_argument("--tilt", action="append", type=float, default=None)
    ap.add_argument("--batch", type=int, default=2, help="as eval.py's --batch")
    ap.add_argument("--limit", type=float, default=15.0, help="the allowed gap (points)")
    ap.add_argument("--json", action="store_true", help="(the output is always JSON)")
    args = ap.parse_args(argv)

    from eval import jax_policy
    from flipbot_jax.papers import load_paper
    from flipbot_jax.scene import validate_tilt
    from flipbot_jax.table import largest_zero_shot_gap

    try:
        if args.eval_seeds < 1 or args.batch < 1:
            raise ValueError("--eval-seeds and --batch must be >= 1")
        papers = [load_paper(p) for p in ["printer"] + (args.paper or ["coated", "plastic"])]
        if not {p.name for p in papers} - {"printer"}:
            raise ValueError("--paper: give at least one paper other than printer")
        tilts = [validate_tilt(t) for t in (args.tilt or [0.0, 30.0, 60.0])]
        policies = {run: jax_policy(Path(run)) for run in args.runs}
    except (ValueError, FileNotFoundError) as err:
        print(f"zero_shot_seeds.py: error: {err}", file=sys.stderr)
        return 2

    from flipbot_jax.cmujoco import CSimulator
    from flipbot_jax.evaluation import run_protocols_c
    from flipbot_jax.sim import physics_variant

    csim = CSimulator(physics_variant("default").with_solver(None, None))   # eval.py's default
    t0 = time.time()
    report, all_gaps = {}, []
    for run, policy in policies.items():
        per_seed, gaps = [], []
        for seed in range(args.eval_seeds):
            sr = {}
            for paper in papers:
                for tilt in tilts:   # one scene at a time: eval.py's draws
                    (res,) = run_protocols_c(csim, [("flipbot", policy, "book", paper, tilt)],
                                             seed, batch=args.batch)
                    sr[(paper.name, tilt)] = 100 * res.row()["sr"]
            per_seed.append(sr)
            gaps.append(largest_zero_shot_gap(sr))
            print(f"zero_shot_seeds.py: {run} seed {seed}: largest gap "
                  f"{gaps[-1]['points']:.1f} points, {time.time() - t0:.0f} s",
                  file=sys.stderr, flush=True)
        keys = list(per_seed[0])
        mean = {k: statistics.fmean(s[k] for s in per_seed) for k in keys}
        all_gaps += [g["points"] for g in gaps]
        report[run] = dict(
            sr={f"{p}@{t:g}": [round(s[(p, t)], 2) for s in per_seed] for p, t in keys},
            sr_mean={f"{p}@{t:g}": round(mean[(p, t)], 2) for p, t in keys},
            sr_sd={f"{p}@{t:g}": round(statistics.stdev(s[(p, t)] for s in per_seed), 2)
                   if len(per_seed) > 1 else 0.0 for p, t in keys},
            gap_per_seed=[round(g["points"], 2) for g in gaps],
            gap_of_means=largest_zero_shot_gap(mean),
            seeds_within_limit=sum(g["points"] <= args.limit for g in gaps))
    print(json.dumps(dict(
        limit=args.limit, eval_seeds=args.eval_seeds, batch=args.batch, runs=report,
        runs_whose_mean_gap_is_within_limit=sum(r["gap_of_means"]["points"] <= args.limit
                                                for r in report.values()),
        pairs_within_limit=sum(g <= args.limit for g in all_gaps), pairs=len(all_gaps),
        wall_s=round(time.time() - t0, 1))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
