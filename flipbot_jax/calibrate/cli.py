"""`python -m flipbot_jax.calibrate simulate | fit`: argument parsing and the files a fit writes."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path


def write_fit(result: dict, out: Path) -> dict:
    """The fitted paper JSON at `out` and its report beside it (OUT_STEM.report.json / .png /
    .html); each file is written whole (a temporary, then renamed), so a failed fit leaves
    nothing half-written."""
    from flipbot_jax.calibrate import report

    out = Path(out)
    stem = out.with_suffix("")
    files = dict(paper=out, json=Path(f"{stem}.report.json"), png=Path(f"{stem}.report.png"),
                 html=Path(f"{stem}.report.html"))
    texts = dict(paper=json.dumps(result["paper"] | dict(calibration=result["calibration"]),
                                  indent=1) + "\n",
                 json=json.dumps(result["report"], indent=1) + "\n")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = {k: v.with_name(".tmp-" + v.name) for k, v in files.items()}
    try:
        for k in texts:
            tmp[k].write_text(texts[k])
        report.chart(result, tmp["png"])
        tmp["html"].write_text(report.html(result, files["png"].name))
        for k in files:
            os.replace(tmp[k], files[k])
    finally:
        for path in tmp.values():
            path.unlink(missing_ok=True)
    return {k: str(v) for k, v in files.items()}


def main(argv=None) -> int:
    from flipbot_jax.calibrate.fit import DEFAULT_PROPERTIES, DEFAULT_STARTS, PROPERTIES, fit
    from flipbot_jax.calibrate.simulate import simulate

    ap = argparse.ArgumentParser(prog="python -m flipbot_jax.calibrate",
                                 description="Simulated swipe logs, and a paper fitted to logs.")
    sub = ap.add_subparsers(dest="command", required=True)
    sim = sub.add_parser("simulate", help="simulated swipe logs of a paper")
    sim.add_argument("paper", help="a Table II paper's name or a paper JSON file")
    sim.add_argument("--scenario", default="book")
    sim.add_argument("--tilt", type=float, default=0.0)
    sim.add_argument("--swipes", type=int, default=20)
    sim.add_argument("--seed", type=int, default=0)
    sim.add_argument("--out", required=True, help="folder for swipes.jsonl")
    sim.add_argument("--probe-press", type=float, default=None, metavar="MM",
                     help="after each swipe, a second press at its spot this many mm deeper "
                     "(one look for both; the log marks the pair with one 'spot')")
    f = sub.add_parser("fit", help="fit a paper to swipe logs (C MuJoCo replay)")
    f.add_argument("logs", nargs="+", help="swipe logs (flipbot_jax.swipe_log/1) of one paper")
    f.add_argument("--out", required=True, help="the fitted paper JSON (its report beside it)")
    f.add_argument("--start", action="append", default=None,
                   help="a paper the fit starts from (repeat for several; default printer, "
                   "coated and plastic); the fit with the smallest residual is kept, and its "
                   "start's values stay where the swipe does not determine a property")
    f.add_argument("--properties", default=",".join(DEFAULT_PROPERTIES),
                   help=f"the properties fitted, comma-separated, among {','.join(PROPERTIES)} "
                   f"(default {','.join(DEFAULT_PROPERTIES)}: what the swipe determines); the "
                   "others keep the best start's values, and a thickness measured from the "
                   "logged surfaces is held at the measurement")
    f.add_argument("--name", default=None, help="the fitted paper's name (default: the log's)")
    f.add_argument("--max-iters", type=int, default=30)
    args = ap.parse_args(argv)
    try:
        if args.command == "simulate":
            path = simulate(args.paper, args.scenario, args.tilt, args.swipes, args.seed,
                            Path(args.out), probe_press_m=None if args.probe_press is None
                            else args.probe_press * 1e-3)
            print(f"wrote {path}")
            return 0
        out = Path(args.out)
        if out.exists():
            raise ValueError(f"{out} exists: a fitted paper is never overwritten")
        result = fit(args.logs, starts=args.start or DEFAULT_STARTS,
                     properties=[p for p in args.properties.split(",") if p],
                     max_iters=args.max_iters,
                     progress=lambda msg: print(msg, file=sys.stderr, flush=True))
        if args.name:
            result["paper"]["name"] = args.name
        files = write_fit(result, out)
    except ValueError as err:   # SwipeLogError too
        print(f"calibrate: error: {err}", file=sys.stderr)
        return 2
    rep = result["report"]
    for k, v in result["calibration"]["properties"].items():
        iv = v["interval_95"]
        print(f"{k:20s} {v['value']:.4g}  " + (f"[{iv[0]:.4g}, {iv[1]:.4g}]" if iv
                                                else v["source"]))
    print(f"{rep['swipes']} swipes, residual rms {rep['residual_rms_sigma']:.2f} sigma, "
          f"{rep['seconds']:.0f} s; wrote {files['paper']}, {files['html']}")
    return 0
