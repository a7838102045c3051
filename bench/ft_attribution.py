"""A trained policy's losses off its training paper: does it mis-read its sensors, or is it the action?

    python bench/ft_attribution.py --checkpoint runs/cpu --paper coated --tilts 0,30,60 --json

For each tilt the book protocol (eval.py's, C MuJoCo) runs with the same seed on the training
paper (printer) as it is, recording every observation the policy reads, then on `--paper`:
as it is (`as_is`); with each F/T replaced by one drawn from the printer run's recordings, its
depth its own (`printer_ft`); with each F/T drawn from its own run's recordings (the control:
the same values, no longer tied to the attempt; `own_ft_shuffled`); with each depth crop drawn
from the printer run's, its F/T its own (`printer_depth`); and with both drawn from one printer
observation (`printer_obs`: the policy sees printer paper, the physics is `--paper`'s). If
`printer_ft` gives back the printer success rate and the control does not, the paper's F/T is
what the policy mis-reads; `printer_depth` asks the same of the depth crop.
One JSON row per tilt and variant: eval.py's row (scenario, paper, tilt, method, sr, sr_low,
sr_high, pph, attempts) with `variant`, `mean_action` (x mm, z mm, theta deg, close) and
`mean_ft` (the mean of the six F/T channels the paper gave; `as_is` rows only).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


class Recorder:
    """A policy wrapper keeping what the policy read and chose."""

    def __init__(self, policy):
        self.policy, self.depth, self.ft, self.actions = policy, [], [], []

    def __call__(self, depth, ft):
        self.depth.append(np.array(depth, dtype=np.float32))
        self.ft.append(np.array(ft, dtype=np.float64))
        self.actions.append(np.asarray(self.policy(depth, ft), dtype=np.float64))
        return self.actions[-1]

    def pool(self) -> tuple[np.ndarray, np.ndarray]:
        """Every depth crop and F/T row read, in order."""
        return np.concatenate(self.depth), np.concatenate(self.ft)


def substituted(policy, pool, rng: np.random.Generator, depth: bool, ft: bool):
    """The policy reading, in place of its depth and / or F/T, those of one observation drawn
    from `pool` (depth crops, F/T rows) for each attempt."""
    def act(own_depth, own_ft):
        i = rng.integers(len(pool[0]), size=len(own_ft))
        return policy(pool[0][i] if depth else own_depth, pool[1][i] if ft else own_ft)
    return act


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--checkpoint", required=True, help="a run folder (its checkpoints/)")
    ap.add_argument("--paper", default="coated", help="a paper name or a paper JSON file")
    ap.add_argument("--scenario", default="book", choices=["book", "box"])
    ap.add_argument("--tilts", default="0,30,60", help="comma-separated degrees")
    ap.add_argument("--batch", type=int, default=2, help="stacks per protocol (eval.py's)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    from eval import jax_policy
    from flipbot_jax.cmujoco import CSimulator
    from flipbot_jax.evaluation import run_protocol
    from flipbot_jax.papers import PRINTER, load_paper
    from flipbot_jax.scene import validate_tilt
    from flipbot_jax.sim import SimConfig

    try:
        tilts = [validate_tilt(float(t)) for t in args.tilts.split(",")]
        paper = load_paper(args.paper)
        policy = jax_policy(Path(args.checkpoint))
    except ValueError as err:
        ap.error(str(err))
    csim = CSimulator(SimConfig())
    rows, t0 = [], time.time()

    def run(name, pol, tilt, p) -> Recorder:
        """One protocol; its row, and what the policy read there."""
        rec = Recorder(pol)
        res = run_protocol(csim, rec, "flipbot", args.scenario, p, tilt, args.seed,
                           batch=args.batch)
        rows.append(res.row() | dict(
            variant=name, mean_action=np.concatenate(rec.actions).mean(0).round(3).tolist(),
            mean_ft=rec.pool()[1].mean(0).round(4).tolist() if name == "as_is" else None))
        print(f"ft_attribution: tilt {tilt:g} {p.name} {name}: {100 * res.sr:.1f}% "
              f"({res.attempts} attempts, {time.time() - t0:.0f} s)", file=sys.stderr, flush=True)
        return rec

    for tilt in tilts:
        printer = run("as_is", policy, tilt, PRINTER).pool()
        own = run("as_is", policy, tilt, paper).pool()
        rng = np.random.default_rng(args.seed)
        for name, pool, depth, ft in (("printer_ft", printer, False, True),
                                      ("own_ft_shuffled", own, False, True),
                                      ("printer_depth", printer, True, False),
                                      ("printer_obs", printer, True, True)):
            run(name, substituted(policy, pool, rng, depth, ft), tilt, paper)
    if args.json:
        print(json.dumps(rows))
    else:
        for r in rows:
            print(f"{r['tilt']:4g} {r['paper']:8s} {r['variant']:16s} {100 * r['sr']:5.1f}% "
                  f"[{100 * r['sr_low']:.0f}, {100 * r['sr_high']:.0f}] ({r['attempts']}) "
                  f"mean action {r['mean_action']}" +
                  ("" if r["mean_ft"] is None else f", mean F/T {r['mean_ft']}"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
