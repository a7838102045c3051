"""Which single fixed action is best over whole books? A three-stage search on C MuJoCo.

    python bench/fixed_action_search.py --states 8 --top 40 --final 3 --json

Stage 1 screens every closing grid action from states drawn as the book protocol draws its
attempts: pages spread over the book, the gripper calibration offset and the sensor noise of
one attempt (evaluation.run_protocol's distribution), on each of the nine book scenes (3 papers
x 0 / 30 / 60 deg). One swipe per state, then every action from it; an action's score is the
share of those states it singulates. Stage 2 runs the `--top` actions of stage 1 through the
whole book protocol (2 stacks a scene, seed 0), all of them as lanes of one batch, so with other
noise draws than eval.py's; `--plausible SR` takes instead every action whose stage-1 count
does not rule out, at `--alpha`, a success rate of SR. Stage 3 reruns the `--final` best of
stage 2 one scene at a time exactly as

    python eval.py --fixed-action=X,Z,THETA,1 --no-flexflip --scenario book --batch 2 --seed 0

does (the same function, seed and lanes: the rows are those eval.py prints). `--exclude`
(and `--exclude-run`, an earlier run's JSON) leaves out of stage 2 actions whose protocol rows
are known; `--reference` adds known ones to
stage 2, to show how far its draws move a nine-book mean; `--screen` reuses an earlier run's
stage 1. Every state and every protocol row
is appended to `--out` as it finishes. The JSON gives stage 1's ranking, stage 2's nine-book
means and their rank correlation with stage 1, and stage 3's means.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

PAPERS = ("printer", "coated", "plastic")
TILTS = (0.0, 30.0, 60.0)


def action_list(text: str, flag: str) -> list[tuple[float, ...]]:
    """'-6,-4,1,1;6,-4,0,1' -> [(-6, -4, 1, 1), (6, -4, 0, 1)]; SystemExit naming `flag`."""
    out = []
    for part in filter(None, (p.strip() for p in text.split(";"))):
        try:
            values = tuple(float(v) for v in part.split(","))
        except ValueError:
            raise SystemExit(f"{flag}: {part!r} is not four numbers X,Z,THETA,CLOSE")
        if len(values) != 4:
            raise SystemExit(f"{flag}: {part!r} is not four numbers X,Z,THETA,CLOSE")
        out.append(values)
    return out


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--states", type=int, default=5, help="stage-1 states per book scene")
    ap.add_argument("--top", type=int, default=10, help="stage-1 best through the protocol")
    ap.add_argument("--plausible", type=float, default=None, metavar="SR",
                    help="instead of --top: every action that stage 1 does not rule out, at "
                         "--alpha, from a success rate of SR or more (binomial)")
    ap.add_argument("--alpha", type=float, default=0.01)
    ap.add_argument("--screen", default=None,
                    help="the JSON of an earlier run: reuse its stage 1 (same --states)")
    ap.add_argument("--exclude", default="", help="'X,Z,THETA,CLOSE;...' known: not rerun")
    ap.add_argument("--exclude-run", action="append", default=[], metavar="JSON",
                    help="an earlier run's JSON: its stage-2 actions are not rerun")
    ap.add_argument("--reference", default="",
                    help="'X,Z,THETA,CLOSE;...' known ones added to stage 2")
    ap.add_argument("--final", type=int, default=3,
                    help="stage 2's best rerun exactly as eval.py runs them")
    ap.add_argument("--seed", type=int, default=0, help="stage 1's draws (stage 2: eval's 0)")
    ap.add_argument("--out", default="runs/fixed_search.jsonl")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.states < 1 or args.top < 0 or args.final < 0:
        raise SystemExit("--states must be >= 1, --top and --final >= 0")
    if args.plausible is not None and not (0 < args.plausible < 1 and 0 < args.alpha < 1):
        raise SystemExit("--plausible and --alpha must lie in (0, 1)")
    args.exclude = action_list(args.exclude, "--exclude")
    for path in args.exclude_run:
        try:
            with open(path) as f:
                args.exclude += [tuple(float(v) for v in a) for a, *_ in json.load(f)["stage2"]]
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise SystemExit(f"--exclude-run {path}: not a fixed_action_search JSON ({err})")
    args.reference = action_list(args.reference, "--reference")
    return args


def stage1_states(states: int, seed: int, n_dynamic: int):
    """(paper, tilt, scene) for each state: pages evenly over the flipped part of the book, a
    calibration offset and sensor noise as the protocol draws them."""
    from flipbot_jax.evaluation import attempt_scene
    from flipbot_jax.papers import load_paper
    from flipbot_jax.scene import DEFAULT_PAGES

    rng = np.random.default_rng(seed)
    usable = DEFAULT_PAGES["book"] - n_dynamic
    pages = np.linspace(0, usable - 1, states).round().astype(int)
    out = []
    for paper in PAPERS:
        for tilt in TILTS:
            for page in pages:
                scene = attempt_scene("book", load_paper(paper), tilt, page, rng)
                out.append((paper, tilt, int(page), scene))
    return out, rng


def action_key(values) -> str:
    """(-6, -4, 1, 1) -> '-6,-4,1,1', as `--exclude` and the JSON's `stage1_score_of` spell it."""
    return ",".join(f"{float(v):g}" for v in values)


def binomial_cdf(k: int, n: int, p: float) -> float:
    return sum(math.comb(n, i) * p**i * (1 - p)**(n - i) for i in range(k + 1))


def spearman(a, b) -> float | None:
    ra = np.argsort(np.argsort(a)).astype(float)
    rb = np.argsort(np.argsort(b)).astype(float)
    return float(np.corrcoef(ra, rb)[0, 1]) if len(a) > 2 else None


def main(argv=None) -> int:
    args = parse_args(argv)
    from flipbot_jax.actions import ActionGrid
    from flipbot_jax.cmujoco import CSimulator
    from flipbot_jax.evaluation import run_protocol, run_protocols_c
    from flipbot_jax.papers import load_paper
    from flipbot_jax.sim import physics_variant
    from eval import fixed_policy

    sim_cfg = physics_variant("default").with_solver(None, None)   # eval.py's physics
    csim = CSimulator(sim_cfg)
    grid = ActionGrid()
    values = grid.all_values(closed_only=True)
    for a in args.exclude + args.reference:
        if not (values == np.array(a)).all(axis=1).any():
            raise SystemExit(f"action {a} is not a closing action of the grid {grid.axes()}")
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    log = open(args.out, "a")
    t0 = time.time()

    def note(entry):
        log.write(json.dumps(entry) + "\n")
        log.flush()

    states, rng = stage1_states(args.states, args.seed, sim_cfg.geometry.n_sheets)
    ones = np.zeros(len(values))
    actions_si = grid.physical(values)
    n = len(values)
    if args.screen:   # an earlier run's stage 1
        with open(args.screen) as f:
            earlier = json.load(f)
        if earlier.get("seed", args.seed) != args.seed:
            raise SystemExit(f"--screen {args.screen} drew its states with --seed "
                             f"{earlier['seed']}, not {args.seed}")
        if earlier.get("stage1_states") != len(states):
            raise SystemExit(f"--screen {args.screen} screened {earlier.get('stage1_states')} "
                             f"states, not {len(states)} (--states {args.states})")
        ones = np.array([earlier["stage1_score_of"][action_key(row)] for row in values]) \
            * len(states)
        states_to_run = []
    else:
        states_to_run = states
    for i, (paper, tilt, page, scene) in enumerate(states_to_run):
        out, _ = csim.every_action(scene, actions_si, rng)
        one = (np.asarray(out.mode) == 0) & ~np.asarray(out.diverged)
        ones += one
        note({"stage": 1, "paper": paper, "tilt": tilt, "page": page,
              "pad_offset_mm": (np.asarray(scene.pad_offset_m) * 1e3).round(3).tolist(),
              "singulated": int(one.sum())})
        print(f"stage 1: state {i + 1}/{len(states)} ({paper} {tilt:.0f} page {page}): "
              f"{int(one.sum())} of {n} actions singulate, {time.time() - t0:.0f} s",
              file=sys.stderr, flush=True)
    score = ones / len(states)
    order = np.argsort(-score, kind="stable")
    excluded = {tuple(a) for a in args.exclude}
    chosen = [tuple(values[i].tolist()) for i in order
              if tuple(values[i].tolist()) not in excluded]
    if args.plausible is None:
        chosen = chosen[:args.top]
    else:
        count = {tuple(values[i].tolist()): int(round(ones[i])) for i in range(n)}
        chosen = [a for a in chosen
                  if binomial_cdf(count[a], len(states), args.plausible) >= args.alpha]
    chosen += [a for a in map(tuple, args.reference) if a not in chosen]   # draws' spread

    scenes = [(load_paper(paper), tilt) for paper in PAPERS for tilt in TILTS]

    def fixed(a):   # eval.py's --fixed-action policy
        return fixed_policy(action_key(a))

    # stage 2: every chosen action's nine books as lanes of one batch (other draws than eval's)
    print(f"stage 2: {len(chosen)} actions through the protocol", file=sys.stderr, flush=True)
    jobs = [("fixed", fixed(a), "book", paper, tilt) for a in chosen for paper, tilt in scenes]
    finished = []

    def progress(j, res):
        finished.append(j)
        print(f"stage 2: {len(finished)}/{len(jobs)} books done, {time.time() - t0:.0f} s",
              file=sys.stderr, flush=True)

    results = run_protocols_c(csim, jobs, seed=0, batch=2, on_done=progress)
    protocol = {}
    for k, a in enumerate(chosen):
        rows = [r.row() for r in results[9 * k:9 * k + 9]]
        protocol[a] = float(np.mean([r["sr"] for r in rows]))
        note({"stage": 2, "action": list(a), "mean_sr": protocol[a], "rows": rows})
    print(f"stage 2: {len(chosen)} actions through the protocol, {time.time() - t0:.0f} s",
          file=sys.stderr, flush=True)
    # stage 3: the best of stage 2 exactly as eval.py runs them, one scene at a time
    final = {}
    best = sorted(protocol, key=protocol.get, reverse=True)[:args.final]
    for a in best:
        rows = [run_protocol(csim, fixed(a), "fixed", "book", paper, tilt, 0, 100, 2).row()
                for paper, tilt in scenes]
        final[a] = float(np.mean([r["sr"] for r in rows]))
        note({"stage": 3, "action": list(a), "mean_sr": final[a], "rows": rows})
        print(f"stage 3: {a} nine-book mean {100 * final[a]:.1f}%, {time.time() - t0:.0f} s",
              file=sys.stderr, flush=True)
    log.close()
    index = {tuple(v.tolist()): i for i, v in enumerate(values)}
    ran = list(protocol)
    result = {
        "seed": args.seed, "states_per_scene": args.states, "plausible": args.plausible,
        "alpha": args.alpha, "stage1_states": len(states), "n_actions": n,
        "stage1_top": [[values[i].tolist(), float(score[i])] for i in order[:40]],
        "stage1_score_of": {action_key(values[i]): float(score[i]) for i in range(n)},
        "stage2": [[list(a), protocol[a], float(score[index[a]])] for a in ran],
        "stage2_rank_correlation": spearman([score[index[a]] for a in ran],
                                            [protocol[a] for a in ran]),
        "stage3": [[list(a), final[a]] for a in final],
        "best_through_protocol": list(max(final, key=final.get)) if final else None,
        "excluded": [list(a) for a in args.exclude],
        "wall_s": round(time.time() - t0, 1),
    }
    print(json.dumps(result) if args.json else json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
