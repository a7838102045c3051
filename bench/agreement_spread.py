"""How far does the MJX-against-C agreement of the landscape move when the robot's z calibration
moves by a fraction of a micrometre? Both physics, every closing grid action, once per offset.

    python bench/agreement_spread.py --json [--z-offsets-um=-0.1,0,0.1] [landscape flags]
    python bench/agreement_spread.py --json --impl warp --scenario book --paper printer
    python bench/agreement_spread.py --json --c-only [--geometry '{"contact_timeconst_s": 0.004}']

The offset is the scene's `pad_offset_m[1]` (the gripper's calibration error in z, a traced
scene parameter), so the whole swipe and attempt sit that much higher in both physics and one
compiled program serves every offset. Any flag of bench/action_landscape.py is passed on
(`--closed-only` always).

Prints, for each offset, the agreement (same none / one / several) and both physics' counts;
`agreement` as min / mean / max over the offsets; `self_agreement`: each physics against
itself, pairwise over the offsets (how much of the grid such a small shift decides in C's
float64 itself); and `median_outcome_agreement`: the agreement of each action's median outcome
over the offsets (none < one < several), an estimate less swayed by the actions whose
outcome a sub-micrometre shift decides; `unsettled_actions`, those whose outcome is not the
same at every offset, in each physics; and of the middle offset's disagreements, how many are
unsettled in either physics. `runs` holds each offset's outcomes (sheets moved, action order
of `action_values`).

`--c-only` runs C MuJoCo alone (seconds an offset) and prints its self agreement and unsettled
actions: how sharp a model's band edges are, for comparing models (the landscape's
`--geometry`, `--physics-config`, `--motion` overrides) before any MJX run.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

MAX_OFFSET_UM = 1000.0
# bench/action_landscape.py flags that mean nothing for one scene run in both physics
UNUSED_LANDSCAPE_FLAGS = ("--physics", "--table", "--pages", "--plot", "--contact-check", "--x64")
# and those that mean nothing when C runs alone (--c-only)
MJX_ONLY_FLAGS = ("--impl", "--warp-determinism", "--warp-graph-mode", "--warp-graph-cache",
                  "--swipe-program", "--iterations", "--ls-iterations", "--repeats")


def parse_offsets(text: str) -> list[float]:
    """'-0.1,0,0.1' -> offsets in um, sorted: an odd number (>= 3) of distinct finite values
    within 1000 um (an odd count gives each action a median outcome)."""
    try:
        offsets = [float(v) for v in text.split(",")]
    except ValueError:
        raise ValueError(f"--z-offsets-um takes comma-separated numbers, got {text!r}") from None
    if len(offsets) < 3 or len(offsets) % 2 == 0:
        raise ValueError(f"--z-offsets-um needs an odd number (>= 3) of offsets, got {text!r}")
    if len(set(offsets)) != len(offsets):
        raise ValueError(f"--z-offsets-um repeats an offset: {text!r}")
    if not all(np.isfinite(v) and abs(v) <= MAX_OFFSET_UM for v in offsets):
        raise ValueError(f"--z-offsets-um must be finite and within {MAX_OFFSET_UM:g} um, "
                         f"got {text!r}")
    return sorted(offsets)


def pairwise_agreement(classes: list[np.ndarray]) -> dict:
    pairs = [float((a == b).mean()) for a, b in itertools.combinations(classes, 2)]
    return {"min": min(pairs), "mean": float(np.mean(pairs))}


def unsettled(classes: list[np.ndarray]) -> np.ndarray:
    """Actions whose outcome is not the same at every offset."""
    stacked = np.stack(classes)
    return (stacked != stacked[:1]).any(axis=0)


def self_spread(classes: list[np.ndarray]) -> dict:
    """One physics against itself over the offsets: pairwise agreement and unsettled actions."""
    return {"self_agreement": pairwise_agreement(classes),
            "unsettled_actions": int(unsettled(classes).sum())}


def spread(classes_mjx: list[np.ndarray], classes_c: list[np.ndarray]) -> dict:
    """The figures of the module docstring from each offset's outcome classes (the middle
    offset's run is the one whose disagreements are broken down)."""
    per = [float((m == c).mean()) for m, c in zip(classes_mjx, classes_c)]
    med_mjx = np.median(np.stack(classes_mjx), axis=0)
    med_c = np.median(np.stack(classes_c), axis=0)
    middle = len(classes_c) // 2
    parted = classes_mjx[middle] != classes_c[middle]
    unsettled_mjx, unsettled_c = unsettled(classes_mjx), unsettled(classes_c)
    either = unsettled_mjx | unsettled_c
    return {"agreement": {"min": min(per), "mean": float(np.mean(per)), "max": max(per)},
            "self_agreement": {"mjx": pairwise_agreement(classes_mjx),
                               "c": pairwise_agreement(classes_c)},
            "median_outcome_agreement": float((med_mjx == med_c).mean()),
            "per_offset_agreement": per,
            "unsettled_actions": {"mjx": int(unsettled_mjx.sum()), "c": int(unsettled_c.sum()),
                                  "either": int(either.sum())},
            "middle_offset_disagreements": {"all": int(parted.sum()),
                                            "unsettled_in_either": int((parted & either).sum())}}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0], add_help=False)
    ap.add_argument("--z-offsets-um", default="-0.1,0,0.1")
    ap.add_argument("--c-only", action="store_true")
    ap.add_argument("-h", "--help", action="store_true")
    args, rest = ap.parse_known_args(argv)
    if args.help:
        print(__doc__)
        return
    try:
        offsets = parse_offsets(args.z_offsets_um)
    except ValueError as e:
        ap.error(str(e))
    unused = sorted({a.split("=")[0] for a in rest} & set(UNUSED_LANDSCAPE_FLAGS))
    if unused:
        ap.error(f"{', '.join(unused)}: not used here (both physics run on one scene)")
    unused = sorted({a.split("=")[0] for a in rest} & set(MJX_ONLY_FLAGS))
    if args.c_only and unused:
        ap.error(f"{', '.join(unused)}: not used with --c-only (C MuJoCo runs alone)")

    import action_landscape as landscape
    from arglists import impl_config
    from flipbot_jax.papers import load_paper
    from flipbot_jax.scene import nominal_scene

    opts = landscape.parse_args(["--closed-only", *rest])   # the closing actions always
    grid, values = landscape.grid_actions(opts)
    sim_cfg = impl_config(landscape.make_sim_config(opts), opts, len(values) * opts.repeats)
    base = nominal_scene(opts.scenario, load_paper(opts.paper), opts.tilt, page=opts.page)
    actions = grid.physical(values)
    runs, classes_mjx, classes_c = [], [], []
    for um in offsets:
        scene = base.replace(pad_offset_m=base.pad_offset_m + [0.0, um * 1e-6])
        c = landscape.landscape_c(sim_cfg, scene, actions, opts.c_iterations,
                                  opts.c_ls_iterations, solver=opts.c_solver)
        classes_c.append(landscape.outcome_class(c["moved"]))
        run = {"z_offset_um": um, "c_counts": landscape.summarise(values, c["moved"])[0],
               "c_diverged": c["diverged"], "c_wall_s": round(c["wall_s"], 2),
               "c_moved": c["moved"].tolist()}
        if args.c_only:
            progress = f"C {run['c_counts']}"
        else:
            m = landscape.landscape_mjx(sim_cfg, scene, actions, opts.repeats)
            classes_mjx.append(landscape.outcome_class(m["moved"]))
            run.update({"agreement": float((classes_mjx[-1] == classes_c[-1]).mean()),
                        "mjx_counts": landscape.summarise(values, m["moved"])[0],
                        "mjx_identical_in_batch": m["identical"],
                        "mjx_diverged": m["diverged"], "mjx_wall_s": round(m["wall_s"], 2),
                        "mjx_moved": m["moved"].tolist()})
            progress = f"agreement {run['agreement']:.4f}"
        runs.append(run)
        print(f"z offset {um:+g} um: {progress}", file=sys.stderr, flush=True)
    out = {"scenario": opts.scenario, "paper": opts.paper, "tilt": opts.tilt,
           "page": opts.page, "n_actions": len(values), "z_offsets_um": offsets, "runs": runs,
           "action_values": values.tolist()}
    settings = landscape.solver_settings(opts)
    if args.c_only:   # C's own figures and settings alone
        own = self_spread(classes_c)
        out.update({"self_agreement": {"c": own["self_agreement"]},
                    "unsettled_actions": {"c": own["unsettled_actions"]},
                    "settings": {k: v for k, v in settings.items()
                                 if not k.startswith(("mjx_", "warp_"))}})
    else:
        out.update({**spread(classes_mjx, classes_c), "device": m["device"],
                    "settings": settings})
    print(json.dumps(out) if opts.json else json.dumps(out, indent=1))

if __name__ == "__main__":
    main()
