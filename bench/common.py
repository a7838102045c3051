"""What the benchmarks' command lines share: the simulator config from `--backend` and
`--set sim.KEY=VALUE` (as on train.py and eval.py), comma-separated integer lists, and the
scenes they time."""

from __future__ import annotations

import dataclasses
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# every scenario, paper and tilt of the paper's table, as the benchmarks draw them
ALL_SCENES = dict(scenarios=("book", "box", "single"), papers=("printer", "coated", "plastic"),
                  tilts_deg=(0.0, 30.0, 60.0))


def add_sim_flags(ap, backend: str = "jax") -> None:
    """--backend and --set sim.KEY=VALUE (every key listed in --help)."""
    from flipbot_jax import cli
    from flipbot_jax.physics.config import BACKENDS, SimConfig

    ap.add_argument("--backend", choices=BACKENDS, default=backend,
                    help=f"physics backend timed (default {backend})")
    cli.add_set_flag(ap, SimConfig(), prefix="sim.", what="simulator")


def sim_config(args, max_batch: int | None = None):
    """The SimConfig the flags name; Warp's buffers sized for `max_batch` unless set.
    SystemExit naming a bad key or value."""
    from flipbot_jax import cli

    try:
        cfg = cli.sim_config(args.set, args.backend)
    except ValueError as err:
        raise SystemExit(f"error: {err}") from None
    if max_batch is not None and not any(i.startswith("sim.warp.max_batch") for i in args.set):
        cfg = dataclasses.replace(cfg, warp=dataclasses.replace(cfg.warp, max_batch=max_batch))
    return cfg


def int_list(text: str, flag: str, minimum: int) -> list[int]:
    """'4096,16384' -> [4096, 16384]; SystemExit naming `flag` unless every value >= minimum."""
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise SystemExit(f"{flag} must be comma-separated integers, got {text!r}")
    if not values or min(values) < minimum:
        raise SystemExit(f"{flag} must list integers >= {minimum}, got {text!r}")
    return values


def settings(cfg) -> dict:
    """The simulator settings a figure depends on, for its JSON."""
    return {"backend": cfg.backend, "n_links": cfg.geometry.n_links,
            "solver_iterations": cfg.solver.iterations,
            "ls_iterations": cfg.solver.ls_iterations,
            "warp_determinism": cfg.warp.determinism if cfg.backend == "warp" else None}
