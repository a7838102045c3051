"""How does the fit's residual vary with the friction alone, at the true other properties?

    python studies/calibration_friction_profile.py --paper examples/papers/kraft.json --seed 0

Simulates `--swipes` swipes of the paper (book, 0 deg, the nuisance on or, with
`--no-nuisance`, off), then replays them on candidates that differ from the true paper only in
their static and kinetic friction (scaled together), each swipe's press offset chosen from a
grid for the smallest whitened residual of that swipe. Prints one JSON object: per friction
scale the residual's sum of squares and rms (sensor sigmas) and the replayed fx / fz mean.
A minimum away from scale 1 says the residual itself, not the optimiser, moves the fit.

Finding (2-core CPU): on kraft (seed 0) the replays' mean fx / fz stayed 0.81-0.83 for
static friction 0.42-0.72 while the sum of squares bottomed near 0.57 (truth 0.60); on tracing
paper fx / fz rose from 0.11 to 0.48 over 0.175-0.30. A grippy paper's friction is read from
the residual's shape, not from a slope at one point: `calibrate fit` profiles it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from flipbot_jax import calibrate  # noqa: E402
from flipbot_jax.calibrate.fit import Replay, load_swipes  # noqa: E402
from flipbot_jax.env.nuisance import NONE, Nuisance  # noqa: E402
from flipbot_jax.papers import load_paper  # noqa: E402
from flipbot_jax.physics.config import SimConfig  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--paper", required=True)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--swipes", type=int, default=20)
    ap.add_argument("--scales", type=float, nargs="+",
                    default=[0.7, 0.8, 0.85, 0.9, 0.95, 1.0, 1.05, 1.1, 1.2])
    ap.add_argument("--offsets-mm", type=float, nargs=3, default=[-1.0, 1.0, 0.1],
                    metavar=("LO", "HI", "STEP"))
    ap.add_argument("--no-nuisance", action="store_true")
    args = ap.parse_args(argv)
    truth = load_paper(args.paper)
    sim_cfg = SimConfig(backend="c")
    nuisance = NONE if args.no_nuisance else Nuisance()
    with tempfile.TemporaryDirectory() as tmp:
        logs = calibrate.simulate(args.paper, "book", 0.0, args.swipes, args.seed, Path(tmp),
                                  nuisance=nuisance)
        swipes = load_swipes([logs], sim_cfg, Nuisance().ft_noise_std)
    replay = Replay(swipes, sim_cfg)
    lo, hi, step = args.offsets_mm
    offsets = np.arange(lo, hi + step / 2, step) * 1e-3
    n = len(swipes.page)
    rows = []
    for s in args.scales:
        cand = dataclasses.replace(truth, static_friction=s * truth.static_friction,
                                   kinetic_friction=s * truth.kinetic_friction)
        ft = replay([cand] * len(offsets), np.repeat(offsets[:, None], n, axis=1))  # (O, n, 2)
        r2 = (((ft - swipes.ft) / swipes.sigma) ** 2).sum(-1)                       # (O, n)
        best = r2.argmin(0)
        chosen = ft[best, np.arange(n)]
        rows.append(dict(scale=s, static_friction=s * truth.static_friction,
                         sum_sq=float(r2.min(0).sum()),
                         rms_sigma=float(np.sqrt(r2.min(0).sum() / (2 * n))),
                         offsets_at_bound=int(np.sum((best == 0) | (best == len(offsets) - 1))),
                         replayed_fx_over_fz=float(np.mean(chosen[:, 0] / chosen[:, 1])),
                         logged_fx_over_fz=float(np.mean(swipes.ft[:, 0] / swipes.ft[:, 1]))))
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    print(json.dumps(dict(paper=truth.name, seed=args.seed, swipes=n,
                          nuisance=not args.no_nuisance, profile=rows)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
