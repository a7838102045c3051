"""How much of the grid's outcome depends on the solver setting, or on a press a few
micrometres deeper? C MuJoCo (float64) against itself at two settings, every closing grid
action from one post-swipe state.

    python bench/solver_sensitivity.py --json [--scenario book --paper printer --tilt 0]
        [--settings 100,50 8,8] [--press-shift-um 1]

`--press-shift-um S` moves the second run's press depth (the action's z) by S micrometres
(negative: deeper), so that `--settings 100,50 100,50 --press-shift-um 1` gives how many
outcomes a 1 um change of the press changes in C itself.

Prints `agreement` (same none / one / several at both settings), and for the disagreeing
actions how many have the top or second sheet's drag within 2 mm of the separation threshold
(`near_threshold`) and how many changed a drag by more than 2 mm (`jumped`: the outcome flips
because the motion itself differs, not because a value sits on the threshold). This bounds the
MJX-against-C agreement that any MJX setting can reach on the model.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="book")
    ap.add_argument("--paper", default="printer")
    ap.add_argument("--tilt", type=float, default=0.0)
    ap.add_argument("--settings", nargs=2, default=["100,50", "8,8"],
                    help="two 'iterations,line-search' settings")
    ap.add_argument("--press-shift-um", type=float, default=0.0,
                    help="the second run presses this many micrometres higher (negative: deeper)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    try:
        settings = [tuple(int(v) for v in s.split(",")) for s in args.settings]
        if any(len(s) != 2 or min(s) < 1 for s in settings):
            raise ValueError
    except ValueError:
        ap.error("--settings takes two 'iterations,line-search' pairs of positive integers")
    if not np.isfinite(args.press_shift_um) or abs(args.press_shift_um) > 1000:
        ap.error(f"--press-shift-um must be finite and within 1000 um, got {args.press_shift_um}")

    import action_landscape as landscape
    from flipbot_jax.papers import load_paper
    from flipbot_jax.scene import nominal_scene

    opts = landscape.parse_args(["--closed-only"])
    sim_cfg = landscape.make_sim_config(opts)
    grid, values = landscape.grid_actions(opts)
    scene = nominal_scene(args.scenario, load_paper(args.paper), args.tilt)
    actions = grid.physical(values)
    shifted = actions + np.array([0.0, args.press_shift_um * 1e-6, 0.0, 0.0])
    runs = []
    for (iterations, ls), acts in zip(settings, (actions, shifted)):
        r = landscape.landscape_c(sim_cfg, scene, acts, iterations, ls)
        runs.append(dict(moved=landscape.outcome_class(r["moved"]), drag=r["final_drag_m"][:, :2],
                         wall_s=r["wall_s"]))
    a, b = runs
    differ = a["moved"] != b["moved"]
    threshold = sim_cfg.motion.drag_threshold_m
    near = (np.abs(np.stack([a["drag"], b["drag"]]) - threshold) < 0.002).any(axis=(0, 2))
    jumped = (np.abs(a["drag"] - b["drag"]) > 0.002).any(axis=1)
    result = dict(scenario=args.scenario, paper=args.paper, tilt=args.tilt,
                  settings=[list(s) for s in settings], press_shift_um=args.press_shift_um,
                  n_actions=int(len(values)),
                  agreement=float(1 - differ.mean()), disagreeing=int(differ.sum()),
                  near_threshold=int((differ & near).sum()),
                  jumped=int((differ & jumped).sum()),
                  jumped_not_near=int((differ & jumped & ~near).sum()),
                  wall_s=[round(r["wall_s"], 1) for r in runs])
    print(json.dumps(result) if args.json else json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
