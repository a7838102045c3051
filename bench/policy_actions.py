"""Which action does an exported policy choose, page by page, on nominal books?

    python bench/policy_actions.py --export runs/cpu/export --papers printer,plastic --json

For each paper x tilt x page of the nominal scene (no randomisation, no sensor noise), the
post-swipe observation comes from C MuJoCo and the action from the exported NumPy policy (the
module that runs on the robot). Each JSON row names the export, paper, tilt, page, the height of
the stack under the page (mm), what the policy reads (the depth crop's mean, mm, and fx, fz, N)
and the action (x mm, z mm, theta deg, close). It shows what the policy keys its press on.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--export", action="append", required=True,
                    help="an export folder (flipbot_policy.py, weights.npz); may repeat")
    ap.add_argument("--scenario", default="book")
    ap.add_argument("--papers", default="printer,coated,plastic",
                    help="comma-separated names or paper JSON files")
    ap.add_argument("--tilts", default="0,30,60", help="comma-separated degrees")
    ap.add_argument("--pages", default="0,10,20,30,40,50", help="comma-separated page indices")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="one JSON list instead of a table")
    args = ap.parse_args(argv)
    try:
        args.tilts = [float(t) for t in args.tilts.split(",")]
        args.pages = [int(p) for p in args.pages.split(",")]
    except ValueError as err:
        ap.error(f"--tilts / --pages: {err}")
    return args


def load_policy(folder: str):
    """The exported module's Policy, loaded as the robot loads it (examples/robot_loop.py)."""
    from examples.robot_loop import load_policy as robot_load_policy

    if not os.path.isfile(os.path.join(folder, "flipbot_policy.py")):
        raise ValueError(f"--export {folder}: no flipbot_policy.py there")
    try:
        return robot_load_policy(Path(folder))
    except ValueError as err:          # the module's PolicyError is a ValueError
        raise ValueError(f"--export {folder}: {err}") from None


def main(argv=None) -> int:
    args = parse_args(argv)
    import jax

    from flipbot_jax import cenv, env as env_lib, papers, scene

    try:
        policies = {folder: load_policy(folder) for folder in args.export}
        paper_list = [papers.load_paper(p) for p in args.papers.split(",")]
        specs = [(paper, tilt, page) for paper in paper_list for tilt in args.tilts
                 for page in args.pages]
        scenes = [scene.nominal_scene(args.scenario, paper, tilt, page)
                  for paper, tilt, page in specs]
    except ValueError as err:
        print(f"policy_actions.py: error: {err}", file=sys.stderr)
        return 2
    env = cenv.CPaperStackEnv(env_lib.EnvConfig())
    state = env.reset_to(scene.stack_scenes(scenes), jax.random.PRNGKey(args.seed))
    rows = []
    for i, ((paper, tilt, page), sc) in enumerate(zip(specs, scenes)):
        height_mm = (int(sc.n_pages) - page) * paper.thickness_mm   # this page and those below
        depth_mm = round(1e3 * float(state.obs["depth"][i].mean()), 3)
        fx, fz = (round(float(state.obs["ft"][i][c]), 3) for c in (0, 2))
        for folder, policy in policies.items():
            a = policy.act(state.obs["depth"][i], state.obs["ft"][i])
            rows.append(dict(export=folder, paper=paper.name, tilt=tilt, page=page,
                             stack_height_mm=round(height_mm, 2), mean_depth_mm=depth_mm,
                             fx_n=fx, fz_n=fz,
                             action=[a.x_mm, a.z_mm, a.theta_deg, int(a.close)]))
    if args.json:
        print(json.dumps(rows))
    else:
        print("export | paper | tilt | page | stack mm | mean depth mm | fx, fz N | "
              "x, z, theta, close")
        for r in rows:
            print(f"{r['export']} | {r['paper']} | {r['tilt']:g} | {r['page']} | "
                  f"{r['stack_height_mm']} | {r['mean_depth_mm']} | {r['fx_n']}, {r['fz_n']} | "
                  f"{r['action']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
