"""Every action of the grid from the same post-swipe state: how many sheets does each take?

    python bench/action_landscape.py --scenario book --paper printer --tilt 0 --json
    python bench/action_landscape.py --physics both --json      # adds 'agreement'
    python bench/action_landscape.py --table --json             # best action per paper x tilt
    python bench/action_landscape.py --table --physics c --closed-only --pages 0,25,50 \
        --c-iterations 16 --c-ls-iterations 10 --json           # every action over 27 states
    python bench/action_landscape.py --physics c --closed-only --z-mm=-16,-5 --json   # deeper

With C MuJoCo the JSON also gives `second_sheet_drag_by_z_mm`, how far the sheet under the top
one followed the finger at each press depth (mean over the other coordinates).

The outcome of each action comes from the simulated physics (MJX and/or C MuJoCo); `counts`
tallies none / one / several (dropped counts as none), `counts_by_z` the same for each press
depth of the grid, `best_action` is the grid action that singulates with the largest margin (the
centre of the widest one-sheet band in z).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from arglists import add_impl_flags, impl_config, int_list, with_overrides  # noqa: E402


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="book")
    ap.add_argument("--paper", default="printer")
    ap.add_argument("--tilt", type=float, default=0.0)
    ap.add_argument("--page", type=int, default=0)
    ap.add_argument("--physics", choices=("mjx", "c", "both"), default="mjx")
    ap.add_argument("--x64", action="store_true", help="MJX in float64")
    ap.add_argument("--iterations", type=int, default=None, help="solver iterations (MJX)")
    ap.add_argument("--ls-iterations", type=int, default=None)
    ap.add_argument("--c-iterations", type=int, default=100)
    ap.add_argument("--c-ls-iterations", type=int, default=50)
    ap.add_argument("--c-solver", default="Newton",
                    help="C MuJoCo's constraint solver (the reference; Newton or CG, "
                         "flipbot_jax.mjcf.SOLVERS), whatever the model's "
                         "(`--geometry '{\"solver\": \"CG\"}'` sets MJX's)")
    ap.add_argument("--closed-only", action="store_true",
                    help="only actions that close the gripper (open ones take nothing)")
    ap.add_argument("--coarse", action="store_true", help="x 3 x z 13 x theta 2 (quick look)")
    ap.add_argument("--z-mm", default=None,
                    help="LOW,HIGH press depths of the grid in mm, 1 mm apart (default: the "
                         "paper's -6,6); e.g. --z-mm=-16,-5 presses deeper than the paper did")
    ap.add_argument("--repeats", type=int, default=1,
                    help="copies of each action in the batch (checks identical outcomes)")
    ap.add_argument("--physics-variant", default="default",
                    help="a name in flipbot_jax.sim.PHYSICS_VARIANTS (flipbot_jax.sim.physics_variant); the JSON "
                         "overrides below apply on top of it")
    ap.add_argument("--geometry", default="{}",
                    help="JSON overrides of StackGeometry fields, e.g. '{\"solimp\": \"0.9 0.95 0.001 0.5 2\"}'")
    ap.add_argument("--physics-config", default="{}", help="JSON overrides of PhysicsConfig")
    ap.add_argument("--motion", default="{}", help="JSON overrides of MotionConfig")
    ap.add_argument("--camera", default="{}", help="JSON overrides of the DepthCamera")
    ap.add_argument("--table", action="store_true",
                    help="best action for each paper x tilt of the book (9 combinations)")
    ap.add_argument("--pages", default=None,
                    help="with --table: comma-separated pages, each scene at each (a screen "
                         "of every action over whole books' states)")
    add_impl_flags(ap)
    ap.add_argument("--contact-check", action="store_true",
                    help="C MuJoCo: also step each action one step at a time and count, per "
                         "outcome, the attempts in which two sheets' capsules crossed "
                         "(`crossed_by_outcome`; CSimulator.crossed_sheet_contacts)")
    ap.add_argument("--plot", default=None,
                    help="with --table: PNG of none / one / several against press depth, one "
                         "panel per paper x tilt")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.contact_check and args.physics == "mjx":
        ap.error("--contact-check steps C MuJoCo: use --physics c or both")
    if args.plot and not args.table:
        ap.error("--plot needs --table")
    if args.z_mm is not None:
        try:
            lo, hi = (int(v) for v in args.z_mm.split(","))
            if lo > hi:
                raise ValueError
        except ValueError:
            ap.error(f"--z-mm takes LOW,HIGH integers (mm) with LOW <= HIGH, got {args.z_mm!r}")
        args.z_mm = (lo, hi)
    return args


def make_sim_config(args):
    from flipbot_jax.sim import physics_variant

    return with_overrides(physics_variant(args.physics_variant), geometry=args.geometry,
                          physics=args.physics_config, motion=args.motion,
                          camera=args.camera).with_solver(args.iterations, args.ls_iterations)


def grid_actions(args):
    from flipbot_jax.actions import ActionGrid

    z = {} if args.z_mm is None else dict(z_mm=tuple(float(v) for v in args.z_mm),
                                          z_steps=args.z_mm[1] - args.z_mm[0] + 1)
    grid = ActionGrid(x_steps=3, theta_steps=2, **z) if args.coarse else ActionGrid(**z)
    values = grid.all_values(closed_only=args.closed_only)
    return grid, values


_COMPILED = {}


def _mjx_runner(sim_cfg):
    """One compiled program per simulator config: the scene is traced, so it serves them all."""
    if sim_cfg in _COMPILED:
        return _COMPILED[sim_cfg]
    import jax

    from flipbot_jax import attempt as attempt_lib
    from flipbot_jax import swipe as swipe_lib
    from flipbot_jax.sim import Simulator

    sim = Simulator(sim_cfg)

    @jax.jit
    def run(p, acts, key):
        m = sim.scene_model(p)
        sw = swipe_lib.swipe(sim, m, p, key)
        out = jax.vmap(lambda a: attempt_lib.attempt(sim, m, sw.data, p, sw.end_pose, a))(acts)
        return sw.obs.ft, out

    _COMPILED[sim_cfg] = run
    return run


def landscape_mjx(sim_cfg, scene, actions_si, repeats, key_seed=0):
    import jax
    import jax.numpy as jnp

    run = _mjx_runner(sim_cfg)
    p = jax.tree.map(jnp.asarray, scene)
    acts = jnp.asarray(np.repeat(actions_si, repeats, axis=0))
    t0 = time.time()
    ft, out = run(p, acts, jax.random.PRNGKey(key_seed))
    jax.block_until_ready(out)
    wall = time.time() - t0
    moved = np.asarray(out.sheets_moved).reshape(len(actions_si), repeats)
    modes = np.asarray(out.mode).reshape(len(actions_si), repeats)
    return dict(moved=moved[:, 0], modes=modes[:, 0], ft=np.asarray(ft).tolist(), wall_s=wall,
                identical=bool((moved == moved[:, :1]).all()),
                identical_fraction=float((moved == moved[:, :1]).all(axis=1).mean()),
                diverged=int(np.asarray(out.diverged).sum()), device=str(jax.devices()[0]))


def landscape_c(sim_cfg, scene, actions_si, iterations, ls_iterations, contact_check=False,
                solver="Newton"):
    from flipbot_jax.cmujoco import CSimulator

    c = CSimulator(sim_cfg.with_solver(solver=solver), solver_iterations=iterations,
                   ls_iterations=ls_iterations)
    t0 = time.time()
    out, obs = c.every_action(scene, actions_si, np.random.default_rng(0))
    r = dict(moved=np.asarray(out.sheets_moved), modes=np.asarray(out.mode),
             final_drag_m=np.asarray(out.final_drag_m),
             ft=obs["ft"][0].tolist(), wall_s=time.time() - t0,
             diverged=int(np.asarray(out.diverged).sum()))
    if contact_check:
        models, states, _, ends, _ = c.swipe([scene], np.random.default_rng(0))
        r["crossed"] = np.array([c.crossed_sheet_contacts(models[0], states[0], ends[0], a) > 0
                                 for a in actions_si])
    return r


def crossed_by_outcome(moved, crossed):
    """{outcome: [attempts, of which with crossed sheet capsules]}."""
    return {name: [int(mask.sum()), int((mask & crossed).sum())]
            for name, mask in outcome_masks(moved)}


def outcome_class(moved) -> np.ndarray:
    """Each action's outcome as compared between runs: 0 none (dropped counts as none), 1 one,
    2 several."""
    return np.clip(np.asarray(moved), 0, 2)


def outcome_masks(moved):
    """(name, mask) for none / one / several (dropped counts as none)."""
    return (("none", moved == 0), ("one", moved == 1), ("several", moved >= 2))


def summarise(values, moved):
    counts = {name: int(mask.sum()) for name, mask in outcome_masks(moved)}
    return counts, best_action(values, moved)


def counts_by_z(values, moved):
    """{z in mm: [none, one, several]} over the grid's other coordinates."""
    return {f"{z:g}": [int(((values[:, 1] == z) & mask).sum()) for _, mask in outcome_masks(moved)]
            for z in sorted(set(values[:, 1].tolist()))}


def second_sheet_drag_by_z(values, final_drag_m):
    """{z in mm: mean final drag of the second sheet (mm)} over the grid's other coordinates:
    how far the sheet under the top one followed the finger, separated (> the drag threshold)
    or not."""
    drag = np.asarray(final_drag_m)[:, 1] * 1e3
    return {f"{z:g}": round(float(drag[values[:, 1] == z].mean()), 2)
            for z in sorted(set(values[:, 1].tolist()))}


def best_action(values, moved):
    """Grid action inside the widest one-sheet band along z (ties: the smallest |x|, theta)."""
    best, best_key = None, None
    keys = {tuple(v[[0, 2, 3]]) for v in values}
    for x, th, close in sorted(keys):
        sel = (values[:, 0] == x) & (values[:, 2] == th) & (values[:, 3] == close)
        z, ok = values[sel, 1], moved[sel] == 1
        order = np.argsort(z)
        z, ok = z[order], ok[order]
        run_start, run = None, 0
        for i in range(len(z) + 1):
            if i < len(z) and ok[i]:
                run_start = i if run == 0 else run_start
                run += 1
            else:
                if run:
                    mid = z[run_start + (run - 1) // 2]
                    key = (run, -abs(x), -th)
                    if best_key is None or key > best_key:
                        best_key, best = key, [float(x), float(mid), float(th), float(close)]
                run = 0
    return best


def one_landscape(args, scenario, paper, tilt):
    from flipbot_jax.papers import load_paper
    from flipbot_jax.scene import nominal_scene

    grid, values = grid_actions(args)
    sim_cfg = impl_config(make_sim_config(args), args, len(values) * args.repeats)
    scene = nominal_scene(scenario, load_paper(paper), tilt, page=args.page)
    actions_si = grid.physical(values)
    result = {"scenario": scenario, "paper": paper, "tilt": tilt, "page": args.page,
              "n_actions": len(values)}
    runs = {}
    if args.physics in ("mjx", "both"):
        runs["mjx"] = landscape_mjx(sim_cfg, scene, actions_si, args.repeats)
    if args.physics in ("c", "both"):
        runs["c"] = landscape_c(sim_cfg, scene, actions_si, args.c_iterations,
                                args.c_ls_iterations, args.contact_check, args.c_solver)
    for name, r in runs.items():
        counts, best = summarise(values, r["moved"])
        entry = {"counts": counts, "counts_by_z": counts_by_z(values, r["moved"]),
                 "best_action": best, "wall_s": round(r["wall_s"], 2),
                 "diverged": r["diverged"], "ft_after_swipe": r["ft"]}
        if "final_drag_m" in r:
            entry["second_sheet_drag_by_z_mm"] = second_sheet_drag_by_z(values, r["final_drag_m"])
        if "crossed" in r:
            entry["crossed_by_outcome"] = crossed_by_outcome(r["moved"], r["crossed"])
        if "identical" in r:
            entry["identical_in_batch"] = r["identical"]
            entry["identical_fraction"] = r["identical_fraction"]   # of actions, over repeats
            entry["device"] = r["device"]
        result[name] = entry
    main = runs.get("mjx") or runs["c"]
    result["counts"] = result["mjx" if "mjx" in runs else "c"]["counts"]
    result["counts_by_z"] = result["mjx" if "mjx" in runs else "c"]["counts_by_z"]
    result["best_action"] = result["mjx" if "mjx" in runs else "c"]["best_action"]
    if len(runs) == 2:
        mjx_moved, c_moved = runs["mjx"]["moved"], runs["c"]["moved"]
        same = outcome_class(mjx_moved) == outcome_class(c_moved)
        result["agreement"] = float(same.mean())
        result["agreement_exact_count"] = float((mjx_moved == c_moved).mean())
        result["disagreements"] = [{"action": values[i].tolist(),   # grid values (mm, deg, close)
                                    "mjx": int(mjx_moved[i]), "c": int(c_moved[i])}
                                   for i in np.nonzero(~same)[0]]
    result["moved"] = main["moved"].tolist()
    result["action_values"] = values.tolist()
    return result


def plot_depth_profiles(rows, path):
    """One panel per table row: how many (x, theta) columns take none / one / several at each z."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    papers = sorted({r["paper"] for r in rows}, key=[r["paper"] for r in rows].index)
    tilts = sorted({r["tilt"] for r in rows})
    fig, axes = plt.subplots(len(papers), len(tilts), figsize=(3.2 * len(tilts),
                             2.4 * len(papers)), sharex=True, sharey=True, squeeze=False)
    for r in rows:
        ax = axes[papers.index(r["paper"])][tilts.index(r["tilt"])]
        z = np.array([float(k) for k in r["counts_by_z"]])
        c = np.array(list(r["counts_by_z"].values()))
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


def solver_settings(args) -> dict:
    g = make_sim_config(args).geometry
    return {"mjx_precision": "float64" if args.x64 else "float32",
            "mjx_solver": g.solver, "c_solver": args.c_solver,
            "mjx_iterations": g.solver_iterations, "mjx_ls_iterations": g.ls_iterations,
            "mjx_impl": args.impl,
            "warp_determinism": args.warp_determinism,
            "c_iterations": args.c_iterations, "c_ls_iterations": args.c_ls_iterations,
            "timestep_s": g.timestep_s}


def main(argv=None):
    args = parse_args(argv)
    if args.x64:
        import jax

        jax.config.update("jax_enable_x64", True)
    if args.table:
        rows, ones = [], []
        pages = int_list(args.pages, "--pages", 0) if args.pages else [args.page]
        for paper in ("printer", "coated", "plastic"):
            for tilt in (0.0, 30.0, 60.0):
                for page in pages:
                    args.page = page
                    r = one_landscape(args, "book", paper, tilt)
                    ones.append(np.array(r["moved"]) == 1)
                    rows.append({k: r[k] for k in ("paper", "tilt", "page", "counts",
                                                   "counts_by_z", "best_action")}
                                | ({"agreement": r["agreement"]} if "agreement" in r else {})
                                | {k: r["c"][k] for k in ("second_sheet_drag_by_z_mm",
                                                          "crossed_by_outcome")
                                   if k in r.get("c", {})})
                    print(f"{paper:8s} {tilt:4.0f} page {page:3d}  {r['counts']}  "
                          f"best {r['best_action']}", file=sys.stderr, flush=True)
        bests = {tuple(r["best_action"]) if r["best_action"] else None for r in rows}
        mean_one = np.mean(ones, axis=0)
        values = np.array(r["action_values"])
        out = {"table": rows, "distinct_best_actions": len(bests),
               "best_fixed_action_overall": values[int(np.argmax(mean_one))].tolist(),
               "best_fixed_action_mean_success": float(mean_one.max()),
               "single_action_best_everywhere": len(bests) == 1,
               "pages": pages,
               "top_fixed_actions": [[values[i].tolist(), float(mean_one[i])]
                                     for i in np.argsort(-mean_one, kind="stable")[:25]],
               "settings": solver_settings(args)}
        if args.plot:
            plot_depth_profiles(rows, args.plot)
            out["plot"] = args.plot
    else:
        out = one_landscape(args, args.scenario, args.paper, args.tilt)
        out["settings"] = solver_settings(args)
    if args.json:
        print(json.dumps(out))
    else:
        print(json.dumps({k: v for k, v in out.items() if k not in ("moved", "action_values")},
                         indent=1))


if __name__ == "__main__":
    main()
