"""Evaluate policies on the paper's protocols in simulation (C MuJoCo or MJX physics).

    python eval.py --checkpoint OUT --no-prop-checkpoint OUT_NO_PROP   # the whole table
    python eval.py --policy EXPORT_DIR --physics c          # the exported NumPy policy
    python eval.py --checkpoint OUT --scenario book --paper printer --tilt 0 --json
    python eval.py --policy EXPORT_DIR --paper my_paper.json --tilt 45

Methods: flexflip (the non-learning baseline, always run unless --no-flexflip),
flipbot_no_prop (--no-prop-checkpoint), flipbot (--checkpoint), exported (--policy), fixed
(--fixed-action). Prints rows {scenario, paper, tilt, method, sr, sr_low, sr_high, pph,
attempts} (95% Wilson interval; PPH = successful flips per hour of simulated robot time plus
measured inference) and writes OUT_DIR/table.md (laid out like the paper's Table III),
table.csv and table.png (grouped bars). Each scene's row is appended to
OUT_DIR/rows_so_far.jsonl as it finishes (removed once the table is written), so a run that
dies keeps what it finished.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--policy", default=None, help="an export folder (NumPy policy)")
    ap.add_argument("--checkpoint", default=None, help="a training run folder: method flipbot")
    ap.add_argument("--no-prop-checkpoint", default=None,
                    help="a run trained with --no-prop: method flipbot_no_prop")
    ap.add_argument("--no-flexflip", action="store_true", help="leave out the Flex&Flip baseline")
    ap.add_argument("--out", default="runs/eval", help="folder for table.md, table.csv, table.png")
    ap.add_argument("--fixed-action", default=None, metavar="X,Z,THETA,CLOSE",
                    help="also evaluate one fixed grid action (mm, mm, deg, 0/1) as method 'fixed'")
    ap.add_argument("--physics", action="append", choices=("c", "mjx"), default=None,
                    help="physics of the evaluation loop: c (C MuJoCo float64, no JAX in the "
                         "loop; default) and/or mjx (every scene as lanes of one batch: for a "
                         "GPU); give twice for both side by side")
    ap.add_argument("--scenario", action="append", default=None)
    ap.add_argument("--paper", action="append", default=None, help="name or JSON paper file")
    ap.add_argument("--tilt", action="append", type=float, default=None)
    ap.add_argument("--single-attempts", type=int, default=100,
                    help="attempts on the lone sheet per scene, shared over the --batch copies")
    ap.add_argument("--batch", type=int, default=4, help="stacks evaluated in parallel per scene")
    ap.add_argument("--segments", type=int, default=1,
                    help="flip each book or box as this many contiguous page ranges side by "
                         "side (the simulated stack is rebuilt from its page index at every "
                         "attempt, so this changes the lanes, not the protocol; shortens the "
                         "longest lane on a GPU); the single scene's attempts are shared over "
                         "--batch x --segments copies")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--c-one-batch", action="store_true",
                    help="C physics: every scene of every method as lanes of one batch (at "
                         "most 512 attempts per rollout call) instead of one scene at a time; "
                         "faster where a scene has fewer lanes than the machine has cores; the "
                         "same protocol with other noise draws (still the same for the same "
                         "seed)")
    ap.add_argument("--solver-iterations", type=int, default=None,
                    help="Newton iterations of the physics (default: the model's, 16)")
    ap.add_argument("--ls-iterations", type=int, default=None,
                    help="line-search iterations of the physics (default: the model's, 10)")
    ap.add_argument("--physics-variant", default="default",
                    help="the simulator's physics: a name in flipbot_jax.sim.PHYSICS_VARIANTS "
                         "(default; capsule_contacts, the sheets touching the beds with their "
                         "capsules, the model before the contact points; ft_contact, a swipe "
                         "whose F/T tells the papers apart; thin_capsules, the stack before the "
                         "beds; coulomb, near-Coulomb friction; cg, the conjugate-gradient "
                         "solver); README")
    ap.add_argument("--pad-offset-mm", type=float, default=None,
                    help="gripper calibration / surface-height error per attempt, x and z "
                         "(1 sigma, mm; default: training's, 0.3)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    from flipbot_jax.papers import load_paper
    from flipbot_jax.scene import scenario_index, validate_tilt

    try:
        if args.no_flexflip and not (args.policy or args.checkpoint or args.fixed_action
                                     or args.no_prop_checkpoint):
            raise ValueError("nothing to evaluate: give --checkpoint, --no-prop-checkpoint, "
                             "--policy or --fixed-action, or drop --no-flexflip")
        if args.batch < 1 or args.single_attempts < 1:
            raise ValueError("--batch and --single-attempts must be >= 1")
        for flag, v in (("--solver-iterations", args.solver_iterations),
                        ("--ls-iterations", args.ls_iterations)):
            if v is not None and v < 1:
                raise ValueError(f"{flag} must be >= 1")
        offset = {}   # the protocols' default unless given
        if args.pad_offset_mm is not None:
            if not 0.0 <= args.pad_offset_mm <= 5.0:   # (false for nan too)
                raise ValueError(f"--pad-offset-mm must be in [0, 5], got {args.pad_offset_mm}")
            offset["pad_offset_std"] = args.pad_offset_mm * 1e-3
        scenarios = args.scenario or ["book", "box", "single"]
        for s in scenarios:
            scenario_index(s)
        from flipbot_jax.evaluation import protocol_lanes
        from flipbot_jax.sim import physics_variant

        try:
            sim_cfg = physics_variant(args.physics_variant)
        except ValueError as err:
            raise ValueError(f"--physics-variant: {err}") from None
        sim_cfg = sim_cfg.with_solver(args.solver_iterations, args.ls_iterations)
        for s in scenarios:   # names --segments if a stack has fewer pages than ranges
            try:
                protocol_lanes(s, args.batch, args.segments, args.single_attempts,
                               sim_cfg.geometry.n_sheets)
            except ValueError as err:
                raise ValueError(f"--segments: {err}") from None
        papers = [load_paper(p) for p in (args.paper or ["printer", "coated", "plastic"])]
        tilts = [validate_tilt(t) for t in (args.tilt or [0.0, 30.0, 60.0])]
        methods = method_policies(args)
    except ValueError as err:
        print(f"eval.py: error: {err}", file=sys.stderr)
        return 2

    from tqdm import tqdm

    from flipbot_jax.cmujoco import CSimulator
    from flipbot_jax.evaluation import run_protocols_c

    physics = args.physics or ["c"]
    jobs = [(m, s, p, t, ph) for m in methods for s in scenarios for p in papers for t in tilts
            for ph in physics]
    rows: list = [None] * len(jobs)
    bar = tqdm(total=len(jobs), desc="scenes", disable=args.json)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    so_far = out / "rows_so_far.jsonl"   # each finished scene at once: kept if the run dies
    so_far.write_text("")
    t_start = time.time()

    def record(i, row):
        rows[i] = row
        done = sum(r is not None for r in rows)
        with so_far.open("a") as f:
            f.write(json.dumps(row) + "\n")
        bar.update(1)
        if args.json:   # the bar is off: progress on stderr
            print(f"eval.py: {done}/{len(jobs)} scenes done, {time.time() - t_start:.0f} s",
                  file=sys.stderr, flush=True)

    def protocol_job(i):   # (method, policy, scenario, paper, tilt), as the runners take it
        (name, make_policy), scenario, paper, tilt, _ = jobs[i]
        return name, make_policy(paper), scenario, paper, tilt

    mjx_jobs = [i for i, job in enumerate(jobs) if job[4] == "mjx"]
    if mjx_jobs:   # every MJX scene as lanes of one batch: one compiled step serves them all
        from flipbot_jax.evaluation import run_protocols_mjx

        def finished(k, res):
            record(mjx_jobs[k], res.row() | {"physics": "mjx"})

        run_protocols_mjx([protocol_job(i) for i in mjx_jobs], args.seed,
                          args.single_attempts, args.batch,
                          sim_cfg=sim_cfg, on_done=finished, segments=args.segments, **offset)
    c_jobs = [i for i, job in enumerate(jobs) if job[4] == "c"]
    # one batch of every C scene, or one scene at a time (the draws of RESULTS.md's tables)
    batches = [c_jobs] if args.c_one_batch else [[i] for i in c_jobs]
    csim = CSimulator(sim_cfg) if c_jobs else None
    for group in filter(None, batches):
        run_protocols_c(csim, [protocol_job(i) for i in group], args.seed, args.single_attempts,
                        args.batch, segments=args.segments, **offset,
                        on_done=lambda k, res: record(group[k], res.row() | {"physics": "c"}))
    bar.close()
    from flipbot_jax.table import write_all

    paths = write_all(rows, out)
    so_far.unlink()
    if args.json:
        print(json.dumps(rows))
    else:
        for r in rows:
            print(f"{r['method']:9s} {r['physics']:3s} {r['scenario']:7s} {r['paper']:8s} {r['tilt']:4.0f}  "
                  f"SR {100 * r['sr']:5.1f}% [{100 * r['sr_low']:.0f}, {100 * r['sr_high']:.0f}]"
                  f"  PPH {r['pph']:5.0f}  ({r['attempts']} attempts)")
        print(f"table: {paths['markdown']}, {paths['csv']}, {paths['chart']}")
    return 0


def method_policies(args) -> list:
    """(name, paper -> batch policy) of each method that `args` names, in the table's order.
    Reads args.no_flexflip, no_prop_checkpoint, checkpoint, policy, fixed_action and
    physics_variant (None: no check of the variant a run was trained on)."""
    methods = []
    if not args.no_flexflip:
        from flipbot_jax.flexflip import flexflip_policy

        methods.append(("flexflip", flexflip_policy))
    if args.no_prop_checkpoint:
        methods.append(("flipbot_no_prop", _any_paper(
            jax_policy(Path(args.no_prop_checkpoint), expect_no_prop=True,
                       physics_variant=args.physics_variant))))
    if args.checkpoint:
        methods.append(("flipbot", _any_paper(
            jax_policy(Path(args.checkpoint), physics_variant=args.physics_variant))))
    if args.policy:
        methods.append(("exported", _any_paper(numpy_policy(Path(args.policy)))))
    if args.fixed_action:
        methods.append(("fixed", _any_paper(fixed_policy(args.fixed_action))))
    return methods


def _any_paper(policy):
    """A method whose policy does not depend on the paper (it reads the sensors)."""
    return lambda paper: policy


def fixed_policy(text: str):
    """The same grid action for every observation."""
    import numpy as np

    from flipbot_jax.actions import ActionGrid

    try:
        values = np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise ValueError(f"--fixed-action must be four numbers X,Z,THETA,CLOSE, got {text!r}") from None
    if values.shape != (4,):
        raise ValueError(f"--fixed-action must be four numbers X,Z,THETA,CLOSE, got {text!r}")
    grid = ActionGrid()
    snapped = grid.snap(grid.to_unit(values))
    if not np.allclose(snapped, values):
        raise ValueError(f"--fixed-action {text} is not on the action grid {grid.axes()}")
    return lambda depth, ft: np.broadcast_to(values, (len(depth), 4))


def numpy_policy(folder: Path):
    """The exported module, loaded from its folder; returns a batch policy in grid values."""
    import importlib.util

    import numpy as np

    spec = importlib.util.spec_from_file_location("flipbot_policy", folder / "flipbot_policy.py")
    if spec is None or not (folder / "flipbot_policy.py").exists():
        raise ValueError(f"{folder} holds no flipbot_policy.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["flipbot_policy"] = mod
    spec.loader.exec_module(mod)
    try:
        policy = mod.Policy.load(folder)
    except mod.PolicyError as err:
        raise ValueError(str(err)) from None

    def act(depth, ft):
        out = []
        for d, f in zip(depth, ft):
            a = policy.act(d, f)
            out.append([a.x_mm, a.z_mm, a.theta_deg, float(a.close)])
        return np.array(out)

    return act


def jax_policy(run: Path, expect_no_prop: bool = False, physics_variant: str | None = None):
    """The deterministic policy of a run's newest checkpoint (exported afresh: the same
    weights and arithmetic as the JAX policy, checked by the export parity test). Warns when
    the run was trained on another physics variant than `physics_variant`."""
    import tempfile

    from flipbot_jax import checkpoint as ckpt_lib
    from flipbot_jax.export import export_checkpoint

    meta, _ = ckpt_lib.read_meta(run / "checkpoints")
    no_prop = bool(meta["config"].get("sac", {}).get("no_prop", False))
    if expect_no_prop and not no_prop:
        raise ValueError(f"--no-prop-checkpoint {run} was not trained with --no-prop")
    if not expect_no_prop and no_prop:
        raise ValueError(f"--checkpoint {run} was trained with --no-prop: "
                         "pass it as --no-prop-checkpoint")
    trained_on = meta["config"].get("physics_variant", "default")
    if physics_variant is not None and trained_on != physics_variant:
        print(f"eval.py: warning: {run} was trained on physics variant {trained_on!r}, "
              f"evaluated on {physics_variant!r}", file=sys.stderr)

    folder = Path(tempfile.mkdtemp()) / "policy"
    export_checkpoint(run / "checkpoints", folder)
    return numpy_policy(folder)


if __name__ == "__main__":
    sys.exit(main())
