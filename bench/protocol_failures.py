"""Where does a method fail in one scene's protocol, and how? (C MuJoCo)

    python bench/protocol_failures.py --checkpoint runs/cpu_pts --scenario book --paper coated
    python bench/protocol_failures.py --no-prop-checkpoint runs/cpu_pts_no_prop --scenario box
    python bench/protocol_failures.py --flexflip --scenario box --paper printer --tilt 60 --json

Runs the scene's protocol as `eval.py --physics c` does (same seed, batch and page ranges, so
the same success rate as its row) and records every attempt: the page, the action chosen and
the outcome read from the simulated state (success, none, several, dropped, diverged). Prints
the failure modes, the failures by page range, and the actions the method chose most often
with each one's outcomes, so that a row's losses can be told apart: a bad action chosen on
some pages, or a good action that sometimes fails under the scene's randomisation.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    who = ap.add_mutually_exclusive_group(required=True)
    who.add_argument("--checkpoint", help="a training run folder (its newest checkpoint)")
    who.add_argument("--no-prop-checkpoint", help="a run trained with --no-prop")
    who.add_argument("--export", help="an export folder (flipbot_policy.py, weights.npz)")
    who.add_argument("--flexflip", action="store_true", help="the Flex&Flip baseline")
    who.add_argument("--fixed-action", metavar="X,Z,THETA,CLOSE", help="one fixed grid action")
    ap.add_argument("--scenario", default="book")
    ap.add_argument("--paper", default="printer", help="name or JSON paper file")
    ap.add_argument("--tilt", type=float, default=0.0)
    ap.add_argument("--batch", type=int, default=2, help="as eval.py's --batch")
    ap.add_argument("--segments", type=int, default=1, help="as eval.py's --segments")
    ap.add_argument("--single-attempts", type=int, default=100, help="as eval.py's")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--page-bin", type=int, default=10, help="pages per range in the summary")
    ap.add_argument("--top", type=int, default=8, help="most chosen actions to list")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    for name in ("batch", "segments", "single_attempts", "page_bin", "top"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be at least 1")
    return args


def method_policy(args, paper):
    """(name, batch policy in grid values) of the one method the arguments name, as eval.py
    builds it."""
    from eval import method_policies

    [(name, by_paper)] = method_policies(argparse.Namespace(
        no_flexflip=not args.flexflip, no_prop_checkpoint=args.no_prop_checkpoint,
        checkpoint=args.checkpoint, policy=args.export, fixed_action=args.fixed_action,
        physics_variant=None))
    return name, by_paper(paper)


def summarise(records, page_bin: int, top: int) -> dict:
    """records: (page, action tuple, mode name) of every attempt."""
    modes = collections.Counter(m for _, _, m in records)
    by_page = collections.defaultdict(collections.Counter)   # keyed by a range's first page
    by_action = collections.defaultdict(collections.Counter)
    for page, action, mode in records:
        by_page[page // page_bin * page_bin][mode] += 1
        by_action[action][mode] += 1
    chosen = sorted(by_action.items(), key=lambda kv: -sum(kv[1].values()))[:top]
    return {
        "attempts": len(records),
        "modes": dict(modes),
        "by_pages": {f"{lo}-{lo + page_bin - 1}": dict(c) for lo, c in sorted(by_page.items())},
        "most_chosen_actions": [{"action": list(a), "outcomes": dict(c)} for a, c in chosen],
        "distinct_actions": len(by_action),
    }


def main(argv=None) -> int:
    args = parse_args(argv)
    from flipbot_jax.cmujoco import CSimulator
    from flipbot_jax.evaluation import run_protocols_c
    from flipbot_jax.outcome import MODES
    from flipbot_jax.papers import load_paper
    from flipbot_jax.scene import validate_tilt
    from flipbot_jax.sim import SimConfig

    try:
        paper = load_paper(args.paper)
        tilt = validate_tilt(args.tilt)
        name, policy = method_policy(args, paper)
    except ValueError as err:
        print(f"protocol_failures.py: error: {err}", file=sys.stderr)
        return 2
    records = []

    def on_attempt(_jobs, pages, values, out):
        for page, v, mode in zip(pages, values, out.mode):
            records.append((int(page), tuple(round(float(x), 3) for x in v), MODES[int(mode)]))

    csim = CSimulator(SimConfig())
    [result] = run_protocols_c(csim, [(name, policy, args.scenario, paper, tilt)], args.seed,
                               args.single_attempts, args.batch, segments=args.segments,
                               on_attempt=on_attempt)
    report = {"method": name, "scenario": args.scenario, "paper": paper.name, "tilt": tilt,
              "seed": args.seed, "batch": args.batch, "segments": args.segments,
              "sr": result.sr} | summarise(records, args.page_bin, args.top)
    if args.json:
        print(json.dumps(report))
        return 0
    print(f"{name} on {args.scenario} / {paper.name} / {tilt:g} deg: SR {100 * report['sr']:.1f}% "
          f"of {report['attempts']} attempts; modes {report['modes']}")
    for pages, modes in report["by_pages"].items():
        print(f"  pages {pages:>7s}: {modes}")
    print(f"  {report['distinct_actions']} distinct actions; most chosen (x mm, z mm, theta deg, close):")
    for a in report["most_chosen_actions"]:
        print(f"    {a['action']}: {a['outcomes']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
