"""Training speed and wall-clock to 90% success on book / printer / 0 deg, from a cold start.

    python bench/train_speed.py --json [--preset gpu] [--set KEY=VALUE ...]

Prints device, attempts_per_s, gradient_steps_per_s, seconds_to_90pct (compile included:
from the start of the run to the first iteration whose training-batch success rate, averaged
over the last 3 iterations, reaches 0.9), attempts_to_90pct, and the final evaluation.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--preset", default="gpu")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--out", default=None)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--no-eval", action="store_true", help="skip the final evaluation")
    args = ap.parse_args(argv)

    import jax

    from flipbot_jax import config_io
    from flipbot_jax.training import config, run

    try:
        cfg = config.with_overrides(config.PRESETS[args.preset], config_io.parse_set(args.set))
    except (KeyError, ValueError) as err:
        raise SystemExit(f"error: {err}") from None
    out = Path(args.out or tempfile.mkdtemp(prefix="train_speed_"))
    t0 = time.time()
    summary = run.train(cfg, out, progress=False, export=False, final_eval=not args.no_eval)
    total = time.time() - t0
    rows = list(csv.DictReader((out / "metrics.csv").open()))
    sr = [float(r["success_rate"]) for r in rows]
    to90 = None
    for i in range(len(rows)):
        window = sr[max(0, i - 2):i + 1]
        if len(window) == 3 and sum(window) / 3 >= 0.9:
            to90 = i
            break
    steady = rows[1:] if len(rows) > 1 else rows
    dt = float(steady[-1]["wall_s"]) - float(rows[0]["wall_s"]) if len(rows) > 1 else float(rows[0]["wall_s"])
    n_att = int(float(steady[-1]["attempts"])) - int(float(rows[0]["attempts"]))
    result = {
        "device": jax.devices()[0].device_kind,
        "preset": args.preset,
        "backend": cfg.sim.backend,
        "num_envs": cfg.num_envs,
        "gradient_steps_per_iteration": cfg.gradient_steps,
        "attempts_per_s": n_att / dt if dt > 0 else None,
        "gradient_steps_per_s": cfg.gradient_steps * (len(rows) - 1) / dt if dt > 0 else None,
        "init_s": summary["init_s"],
        "seconds_to_90pct": summary["init_s"] + float(rows[to90]["wall_s"]) if to90 is not None else None,
        "attempts_to_90pct": int(float(rows[to90]["attempts"])) if to90 is not None else None,
        "final_training_success_rate": summary["final_success_rate"],
        "eval_success_rate": summary.get("eval_success_rate"),
        "first_iteration_s": float(rows[0]["wall_s"]),
        "total_s": total,
    }
    print(json.dumps(result) if args.json else json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
