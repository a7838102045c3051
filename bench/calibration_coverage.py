"""Does `calibrate fit` recover papers it has never seen, within its own intervals?

    python bench/calibration_coverage.py --seeds 0 1 2 --swipes 20 --json

Three papers that are not in Table II, chosen before any fit (examples/papers/*.json: thin and
slippery, thick and grippy, stiff card), each simulated on a book at 0 deg with the real
set-up's nuisance (`calibrate simulate`, one stack and set-up per seed), then fitted from
Table II's papers. Prints one JSON object: per paper and seed the fitted value, the 95%
half-width J^T J gives (`sysid.calculate_intervals`), the truth of each property, whether that
interval covers the truth and whether the fit calls the property determined, the residual and
the time; and per property the coverage over every fit.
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
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    fits = []
    with tempfile.TemporaryDirectory() as tmp:
        for path in args.papers:
            truth = load_paper(path)
            for seed in args.seeds:
                logs = calibrate.simulate(path, "book", 0.0, args.swipes, seed,
                                          Path(tmp) / f"{truth.name}_{seed}")
                got = calibrate.fit([logs])
                props = got["calibration"]["properties"]
                rep = got["report"]
                row = dict(paper=truth.name, seed=seed, seconds=rep["seconds"],
                           start=rep["start"], residual_rms_sigma=rep["residual_rms_sigma"],
                           properties={})
                for name, entry in props.items():
                    # the raw J^T J interval of every fitted property, whether or not the fit
                    # calls the property determined (entry["interval_95"])
                    key = "friction_scale" if name.endswith("_friction") else name
                    scale = entry["value"] / rep["values"][key] if rep["values"][key] else 1.0
                    half = rep["half_width_95"][key] * scale
                    true = getattr(truth, name)
                    row["properties"][name] = dict(
                        value=entry["value"], half_width_95=half, truth=true,
                        determined=entry["interval_95"] is not None,
                        covered=None if not math.isfinite(half) else
                        bool(abs(entry["value"] - true) <= half),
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
        coverage[name] = dict(fits=len(fits), with_interval=len(judged), covered=sum(judged))
    out = dict(fits=fits, coverage=coverage,
               max_seconds=max(f["seconds"] for f in fits))
    print(json.dumps(out, indent=None if args.json else 1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
