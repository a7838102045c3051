"""Closing the calibration loop: does a policy trained on the fitted paper do as well on the
true paper as one trained on printer paper?

    python bench/calibration_closed_loop.py --paper examples/papers/tracing.json --json

Simulates `--swipes` swipes of the true paper (book, 0 deg, the real set-up's nuisance),
fits it (`calibrate fit`), trains `python train.py` (preset cpu, C MuJoCo) once on the
fitted paper and once on printer paper (the default), and evaluates both with `eval.py` on the
true paper's book and lone sheet at each `--tilts`. Prints one JSON object: the fitted paper,
each run's rows (success rate and 95% interval) and, per scene, whether the fitted paper's
policy does at least as well (a tie: the intervals overlap).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _run(args: list[str], log) -> str:
    print("$ " + " ".join(args), file=sys.stderr, flush=True)
    done = subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True)
    log.write(done.stderr)
    if done.returncode != 0:
        raise SystemExit(f"{args[0]} failed ({done.returncode}): {done.stderr[-2000:]}")
    return done.stdout


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--paper", default=str(ROOT / "examples" / "papers" / "tracing.json"))
    ap.add_argument("--swipes", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tilts", default="0")
    ap.add_argument("--set", action="append", default=[], help="passed to both trainings")
    ap.add_argument("--properties", default=None,
                    help="passed to `calibrate fit --properties` (default: all)")
    ap.add_argument("--out", default=None, help="keep the logs, the fit and the runs here")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out or tempfile.mkdtemp(prefix="closed_loop_"))
    out.mkdir(parents=True, exist_ok=True)
    with (out / "log.txt").open("a") as log:
        _run(["-m", "flipbot_jax.calibrate", "simulate", args.paper, "--swipes", str(args.swipes),
              "--seed", str(args.seed), "--out", str(out / "logs")], log)
        fitted = out / "fitted.json"
        _run(["-m", "flipbot_jax.calibrate", "fit", str(out / "logs" / "swipes.jsonl"),
              "--out", str(fitted)]
             + (["--properties", args.properties] if args.properties else []), log)
        sets = [a for s in args.set for a in ("--set", s)]
        runs = dict(fitted=["--set", f"scenes.papers=({str(fitted)!r},)"], printer=[])
        rows = {}
        for name, extra in runs.items():
            _run(["train.py", "--out", str(out / name), "--no-progress", *extra, *sets], log)
            rows[name] = []
            for scenario in ("book", "single"):
                for tilt in args.tilts.split(","):
                    rows[name] += json.loads(_run(
                        ["eval.py", "--checkpoint", str(out / name), "--no-flexflip",
                         "--paper", args.paper, "--scenario", scenario, "--tilt", tilt,
                         "--json", "--out", str(out / f"eval_{name}_{scenario}_{tilt}")], log))
    compare = []
    for f, p in zip(rows["fitted"], rows["printer"]):
        compare.append(dict(scenario=f["scenario"], tilt=f["tilt"], fitted_sr=f["sr"],
                            fitted_interval=[f["sr_low"], f["sr_high"]], printer_sr=p["sr"],
                            printer_interval=[p["sr_low"], p["sr_high"]],
                            at_least_as_well=bool(f["sr"] >= p["sr"] or f["sr_high"] >= p["sr_low"])))
    result = dict(paper=args.paper, fitted=json.loads(fitted.read_text()), compare=compare,
                  out=str(out))
    print(json.dumps(result, indent=None if args.json else 1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
