"""Does `calibrate fit` recover papers it has never seen, within its own intervals?

    python bench/calibration_coverage.py --seeds 0 1 2 --swipes 20 --json
    python bench/calibration_coverage.py --swipes 10 --probe-press 1.0 --json

Three papers that are not in Table II, chosen before any fit (examples/papers/*.json: thin and
slippery, thick and grippy, stiff card), each simulated on a book at 0 deg with the real
set-up's nuisance (`calibrate simulate`, one stack and set-up per seed), then fitted from
Table II's papers. Prints one JSON object: per paper and seed the fitted value, its 95%
interval (as the fitted paper states it: the friction's from the residual's profile, the
thickness's from the surfaces over the pages; the others' from J^T J,
`sysid.calculate_intervals`, which the fit reports but does not state),
the truth of each property, whether that interval covers the truth and whether the fit calls
the property determined, the residual and the time; and per property the coverage over every
fit.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from flipbot_jax import calibrate  # noqa: E402
from flipbot_jax.papers import load_paper  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PAPERS = [ROOT / "examples" / "papers" / f"{n}.json" for n in ("tracing", "kraft", "card")]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--swipes", type=int, default=20)
    ap.add_argument("--papers", nargs="+", default=[str(p) for p in PAPERS])
    ap.add_argument("--probe-press", type=float, default=None, metavar="MM",
                    help="each swipe followed by a second press this many mm deeper (then "
                    "--swipes counts spots, the log holds twice as many presses)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    fits = []
    with tempfile.TemporaryDirectory() as tmp:
        for path in args.papers:
            truth = load_paper(path)
            for seed in args.seeds:
                logs = calibrate.simulate(
                    path, "book", 0.0, args.swipes, seed, Path(tmp) / f"{truth.name}_{seed}",
                    probe_press_m=None if args.probe_press is None else args.probe_press * 1e-3)
                got = calibrate.fit([logs])
                props = got["calibration"]["properties"]
                rep = got["report"]
                row = dict(paper=truth.name, seed=seed, seconds=rep["seconds"],
                           start=rep["start"], residual_rms_sigma=rep["residual_rms_sigma"],
                           properties={})
                for name, entry in props.items():
                    # the friction's interval is the calibration block's (the residual's
                    # profile); for the other properties the raw J^T J interval, which the
                    # fit reports but does not put in the paper
                    key = "friction_scale" if name.endswith("_friction") else name
                    true = getattr(truth, name)
                    if entry["interval_95"] is not None:
                        low, high = entry["interval_95"]
                    else:   # J^T J's half-width, of the friction scale for the frictions
                        half = rep["half_width_95_jtj"][key] * (
                            entry["value"] / rep["values"][key] if key == "friction_scale"
                            else 1.0)
                        low, high = entry["value"] - half, entry["value"] + half
                    row["properties"][name] = dict(
                        value=entry["value"], interval_95=[low, high], truth=true,
                        source=entry["source"], determined=entry["interval_95"] is not None
                        and "not determined" not in entry["source"],
                        covered=None if not math.isfinite(high - low) else
                        bool(low <= true <= high),
                        error_rel=entry["value"] / true - 1)
                fits.append(row)
                print(f"{truth.name} seed {seed}: " + ", ".join(
                    f"{k} {v['value']:.3g} (truth {v['truth']:.3g}, "
                    f"{'covered' if v['covered'] else 'not covered' if v['covered'] is False else 'kept'})"
                    for k, v in row["properties"].items()), file=sys.stderr, flush=True)
    coverage = {}
    for name in fits[0]["properties"]:
        judged = [f["properties"][name]["covered"] for f in fits
                  if f["properties"][name]["covered"] is not None]
        coverage[name] = dict(fits=len(fits), with_interval=len(judged), covered=sum(judged),
                              determined=sum(f["properties"][name]["determined"] for f in fits))
    out = dict(swipes=args.swipes, probe_press_mm=args.probe_press, fits=fits, coverage=coverage,
               max_seconds=max(f["seconds"] for f in fits))
    print(json.dumps(out, indent=None if args.json else 1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
