"""Every action of the grid from the same post-swipe state: how many sheets does each take, on a
backend and on the reference (C MuJoCo float64 at 100 / 50 solver iterations), and do they agree?

    python bench/action_landscape.py --closed-only --json             # book / printer / 0 deg
    python bench/action_landscape.py --backend warp --set sim.warp.determinism=order --json
    python bench/action_landscape.py --backend c --reference none --table --json   # 9 scenes
    python bench/action_landscape.py --z-offsets-um=-0.2,-0.1,0,0.1,0.2 --json      # spread

The outcome of each action comes from the simulated physics. `counts` tallies none / one /
several (dropped counts as none), `counts_by_z` the same for each press depth of the grid,
`best_action` is the grid action that singulates with the largest margin (the centre of the
widest one-sheet band in z). With a reference, `agreement` is the share of actions with the
same none / one / several, and `disagreements` lists the others.

`--z-offsets-um` moves the gripper's z calibration (the scene's traced `pad_offset_m[1]`) by
each offset and runs both physics at each: `agreement` min / mean / max over the offsets,
`self_agreement` of each physics against itself, pairwise (how much of the grid such a shift
decides in C's float64 itself), `median_outcome_agreement` (of each action's median outcome
over the offsets), `unsettled_actions` (not the same at every offset) and how many of the
middle offset's disagreements sit on such actions.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from common import add_sim_flags, int_list, settings, sim_config  # noqa: E402

MAX_OFFSET_UM = 1000.0


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="book")
    ap.add_argument("--paper", default="printer")
    ap.add_argument("--tilt", type=float, default=0.0)
    ap.add_argument("--page", type=int, default=0)
    add_sim_flags(ap)
    ap.add_argument("--reference", choices=("c", "none"), default="c",
                    help="the physics compared against: C MuJoCo float64 (default) or none")
    ap.add_argument("--reference-solver", default="100,50", metavar="ITER,LS",
                    help="the reference's Newton and line-search iterations (default 100,50)")
    ap.add_argument("--closed-only", action="store_true",
                    help="only actions that close the gripper (open ones take nothing)")
    ap.add_argument("--coarse", action="store_true", help="x 3 x z 13 x theta 2 (quick look)")
    ap.add_argument("--z-mm", default=None,
                    help="LOW,HIGH press depths of the grid in mm, 1 mm apart (default: the "
                         "paper's -6,6)")
    ap.add_argument("--repeats", type=int, default=1,
                    help="copies of each action in the batch (checks identical outcomes)")
    ap.add_argument("--table", action="store_true",
                    help="every paper x tilt of the book (9 scenes), at --pages")
    ap.add_argument("--pages", default=None, help="with --table: comma-separated pages")
    ap.add_argument("--plot", default=None,
                    help="with --table: PNG of none / one / several against press depth")
    ap.add_argument("--z-offsets-um", default=None,
                    help="an odd number (>= 3) of z calibration offsets (um): the spread")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.plot and not args.table:
        ap.error("--plot needs --table")
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")
    if args.z_mm is not None:
        try:
            lo, hi = (int(v) for v in args.z_mm.split(","))
            if lo > hi:
                raise ValueError
        except ValueError:
            ap.error(f"--z-mm takes LOW,HIGH integers (mm) with LOW <= HIGH, got {args.z_mm!r}")
        args.z_mm = (lo, hi)
    solver = int_list(args.reference_solver, "--reference-solver", 1)
    if len(solver) != 2:
        ap.error(f"--reference-solver takes ITER,LS, got {args.reference_solver!r}")
    args.reference_solver = tuple(solver)
    if args.z_offsets_um is not None:
        if args.table or args.reference == "none":
            ap.error("--z-offsets-um runs one scene against the reference")
        try:
            args.z_offsets_um = parse_offsets(args.z_offsets_um)
        except ValueError as err:
            ap.error(str(err))
    return args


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


def grid_actions(args):
    from flipbot_jax.env.actions import ActionGrid

    z = {} if args.z_mm is None else dict(z_mm=tuple(float(v) for v in args.z_mm),
                                          z_steps=args.z_mm[1] - args.z_mm[0] + 1)
    grid = ActionGrid(x_steps=3, theta_steps=2, **z) if args.coarse else ActionGrid(**z)
    return grid, grid.all_values(closed_only=args.closed_only)


def reference_config(sim_cfg, args):
    from flipbot_jax.physics.mjcf import SolverConfig

    it, ls = args.reference_solver
    return dataclasses.replace(sim_cfg, backend="c", solver=SolverConfig(
        timestep_s=sim_cfg.solver.timestep_s, iterations=it, ls_iterations=ls))


def landscape(physics, scene, actions_si, repeats: int = 1) -> dict:
    """One swipe, then every action (each `repeats` times) from the state it left."""
    import jax

    from flipbot_jax.env.landscape import every_action

    t0 = time.time()
    sw, out = every_action(physics, scene, np.repeat(actions_si, repeats, axis=0))
    moved = np.asarray(out.sheets_moved).reshape(len(actions_si), repeats)
    return dict(moved=moved[:, 0], ft=np.asarray(sw.obs.ft).tolist(), wall_s=time.time() - t0,
                identical_fraction=float((moved == moved[:, :1]).all(axis=1).mean()),
                diverged=int(np.asarray(out.diverged).sum()) + int(sw.diverged),
                device=str(jax.devices()[0].device_kind))


def outcome_class(moved) -> np.ndarray:
    """Each action's outcome as compared between runs: 0 none (dropped counts as none), 1 one,
    2 several."""
    return np.clip(np.asarray(moved), 0, 2)


def counts(moved) -> dict:
    c = outcome_class(moved)
    return {"none": int((c == 0).sum()), "one": int((c == 1).sum()), "several": int((c == 2).sum())}


def counts_by_z(values, moved):
    """{z in mm: [none, one, several]} over the grid's other coordinates."""
    c = outcome_class(moved)
    return {f"{z:g}": [int(((values[:, 1] == z) & (c == k)).sum()) for k in range(3)]
            for z in sorted(set(values[:, 1].tolist()))}


def best_action(values, moved):
    """Grid action inside the widest one-sheet band along z (ties: the smallest |x|, theta)."""
    best, best_key = None, None
    for x, th, close in sorted({tuple(v[[0, 2, 3]]) for v in values}):
        sel = (values[:, 0] == x) & (values[:, 2] == th) & (values[:, 3] == close)
        order = np.argsort(values[sel, 1])
        z, ok = values[sel, 1][order], (moved[sel] == 1)[order]
        run_start, run = None, 0
        for i in range(len(z) + 1):
            if i < len(z) and ok[i]:
                run_start = i if run == 0 else run_start
                run += 1
            else:
                if run:
                    key = (run, -abs(x), -th)
                    if best_key is None or key > best_key:
                        best_key = key
                        best = [float(x), float(z[run_start + (run - 1) // 2]), float(th),
                                float(close)]
                run = 0
    return best


def pairwise_agreement(classes: list[np.ndarray]) -> dict:
    pairs = [float((a == b).mean()) for a, b in itertools.combinations(classes, 2)]
    return {"min": min(pairs), "mean": float(np.mean(pairs))}


def unsettled(classes: list[np.ndarray]) -> np.ndarray:
    """Actions whose outcome is not the same at every offset."""
    stacked = np.stack(classes)
    return (stacked != stacked[:1]).any(axis=0)


def spread(classes_mjx: list[np.ndarray], classes_c: list[np.ndarray]) -> dict:
    """The spread's figures (module docstring) from each offset's outcome classes; the middle
    offset's disagreements are broken down."""
    per = [float((m == c).mean()) for m, c in zip(classes_mjx, classes_c)]
    med_mjx = np.median(np.stack(classes_mjx), axis=0)
    med_c = np.median(np.stack(classes_c), axis=0)
    middle = len(classes_c) // 2
    parted = classes_mjx[middle] != classes_c[middle]
    unsettled_mjx, unsettled_c = unsettled(classes_mjx), unsettled(classes_c)
    either = unsettled_mjx | unsettled_c
    return {"agreement": {"min": min(per), "mean": float(np.mean(per)), "max": max(per)},
            "self_agreement": {"backend": pairwise_agreement(classes_mjx),
                               "reference": pairwise_agreement(classes_c)},
            "median_outcome_agreement": float((med_mjx == med_c).mean()),
            "per_offset_agreement": per,
            "unsettled_actions": {"backend": int(unsettled_mjx.sum()),
                                  "reference": int(unsettled_c.sum()),
                                  "either": int(either.sum())},
            "middle_offset_disagreements": {"all": int(parted.sum()),
                                            "unsettled_in_either": int((parted & either).sum())}}


def one_scene(args, physics, reference, scenario, paper, tilt, page) -> dict:
    from flipbot_jax.papers import load_paper
    from flipbot_jax.physics.scene import nominal_scene

    grid, values = grid_actions(args)
    scene = nominal_scene(scenario, load_paper(paper), tilt, page=page)
    actions = grid.physical(values)
    runs = {"backend": landscape(physics, scene, actions, args.repeats)}
    if reference is not None:
        runs["reference"] = landscape(reference, scene, actions)
    out = {"scenario": scenario, "paper": paper, "tilt": tilt, "page": page,
           "n_actions": len(values)}
    for name, r in runs.items():
        out[name] = {"counts": counts(r["moved"]), "counts_by_z": counts_by_z(values, r["moved"]),
                     "best_action": best_action(values, r["moved"]),
                     "wall_s": round(r["wall_s"], 2), "diverged": r["diverged"],
                     "identical_fraction": r["identical_fraction"], "ft_after_swipe": r["ft"],
                     "device": r["device"]}
    if reference is not None:
        a, b = runs["backend"]["moved"], runs["reference"]["moved"]
        same = outcome_class(a) == outcome_class(b)
        out["agreement"] = float(same.mean())
        out["disagreements"] = [{"action": values[i].tolist(), "backend": int(a[i]),
                                 "reference": int(b[i])} for i in np.nonzero(~same)[0]]
    out["moved"] = {k: r["moved"].tolist() for k, r in runs.items()}
    out["action_values"] = values.tolist()
    return out


def offsets_spread(args, physics, reference) -> dict:
    from flipbot_jax.papers import load_paper
    from flipbot_jax.physics.scene import nominal_scene

    grid, values = grid_actions(args)
    base = nominal_scene(args.scenario, load_paper(args.paper), args.tilt, page=args.page)
    classes = {"backend": [], "reference": []}
    runs = []
    for um in args.z_offsets_um:
        scene = base.replace(pad_offset_m=base.pad_offset_m + [0.0, um * 1e-6])
        r = {"z_offset_um": um}
        for name, phys in (("backend", physics), ("reference", reference)):
            got = landscape(phys, scene, grid.physical(values),
                            args.repeats if name == "backend" else 1)
            classes[name].append(outcome_class(got["moved"]))
            r[f"{name}_counts"] = counts(got["moved"])
            r[f"{name}_moved"] = got["moved"].tolist()
        r["agreement"] = float((classes["backend"][-1] == classes["reference"][-1]).mean())
        runs.append(r)
        print(f"z offset {um:+g} um: agreement {r['agreement']:.4f}", file=sys.stderr, flush=True)
    return {"scenario": args.scenario, "paper": args.paper, "tilt": args.tilt, "page": args.page,
            "n_actions": len(values), "z_offsets_um": args.z_offsets_um, "runs": runs,
            **spread(classes["backend"], classes["reference"]),
            "action_values": values.tolist()}


def plot_depth_profiles(rows, path):
    """One panel per table row: how many (x, theta) columns take none / one / several at each z."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    papers = list(dict.fromkeys(r["paper"] for r in rows))
    tilts = sorted({r["tilt"] for r in rows})
    fig, axes = plt.subplots(len(papers), len(tilts), figsize=(3.2 * len(tilts),
                             2.4 * len(papers)), sharex=True, sharey=True, squeeze=False)
    for r in rows:
        ax = axes[papers.index(r["paper"])][tilts.index(r["tilt"])]
        by_z = r["backend"]["counts_by_z"]
        z = np.array([float(k) for k in by_z])
        c = np.array(list(by_z.values()))
        bottom = np.zeros(len(z))
        for i, (label, colour) in enumerate((("none", "0.75"), ("one", "tab:green"),
                                             ("several", "tab:red"))):
            ax.bar(z, c[:, i], bottom=bottom, width=0.9, color=colour, label=label)
            bottom += c[:, i]
        ax.set_title(f"{r['paper']}, {r['tilt']:g} deg, page {r['page']}", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("press depth z (mm)")
    for row in axes:
        row[0].set_ylabel("grid columns")
    axes[0][0].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    args = parse_args(argv)
    _, values = grid_actions(args)
    sim_cfg = sim_config(args, len(values) * args.repeats)

    from flipbot_jax.physics.backend import make_physics

    physics = make_physics(sim_cfg)
    reference = (None if args.reference == "none"
                 else make_physics(reference_config(sim_cfg, args)))
    info = {"settings": settings(sim_cfg),
            "reference_settings": None if reference is None else settings(reference.cfg)}
    if args.z_offsets_um is not None:
        out = offsets_spread(args, physics, reference) | info
    elif args.table:
        pages = int_list(args.pages, "--pages", 0) if args.pages else [args.page]
        rows = []
        for paper in ("printer", "coated", "plastic"):
            for tilt in (0.0, 30.0, 60.0):
                for page in pages:
                    r = one_scene(args, physics, reference, "book", paper, tilt, page)
                    rows.append({k: v for k, v in r.items()
                                 if k not in ("moved", "action_values", "disagreements")})
                    print(f"{paper:8s} {tilt:4.0f} page {page:3d}  {r['backend']['counts']}"
                          f"  best {r['backend']['best_action']}", file=sys.stderr, flush=True)
        best = {tuple(r["backend"]["best_action"] or ()) for r in rows}
        out = {"table": rows, "distinct_best_actions": len(best), "pages": pages} | info
        if args.plot:
            plot_depth_profiles(rows, args.plot)
            out["plot"] = args.plot
    else:
        out = one_scene(args, physics, reference, args.scenario, args.paper, args.tilt,
                        args.page) | info
    if args.json:
        print(json.dumps(out))
    else:
        print(json.dumps({k: v for k, v in out.items() if k not in ("moved", "action_values")},
                         indent=1))


if __name__ == "__main__":
    main()
