"""Flags shared by the benchmarks' command lines: comma-separated integer lists, and the MJX
implementation (JAX pipeline or MuJoCo Warp) a benchmark runs on."""

from __future__ import annotations

import dataclasses
import json


def int_list(text: str, flag: str, minimum: int) -> list[int]:
    """'4096,16384' -> [4096, 16384]; SystemExit naming `flag` unless every value >= minimum."""
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise SystemExit(f"{flag} must be comma-separated integers, got {text!r}")
    if not values or min(values) < minimum:
        raise SystemExit(f"{flag} must list integers >= {minimum}, got {text!r}")
    return values


def add_impl_flags(ap) -> None:
    """--impl, --warp-determinism, --warp-graph-mode, --warp-graph-cache and --swipe-program;
    SimConfig names a bad value (impl_config)."""
    ap.add_argument("--impl", default="jax", help="MJX implementation: jax or warp")
    ap.add_argument("--warp-determinism", default="all",
                    help="Warp's determinism guarantees kept: all, order or none "
                         "(flipbot_jax.sim.WARP_DETERMINISM)")
    ap.add_argument("--warp-graph-mode", default="default",
                    help="how Warp's CUDA graphs are captured: default, warp, warp_staged, "
                         "warp_staged_ex or none (flipbot_jax.sim.WARP_GRAPH_MODES)")
    ap.add_argument("--warp-graph-cache", type=int, default=None,
                    help="CUDA graphs Warp keeps per call site (default: "
                         "flipbot_jax.sim.SimConfig.warp_graph_cache; Warp's own is 32)")
    ap.add_argument("--swipe-program", default="auto",
                    help="the swipe's layout: auto, one_scan or two_rollouts "
                         "(flipbot_jax.sim.SimConfig.swipe_program)")


def impl_config(sim_cfg, args, max_batch: int):
    """sim_cfg on the implementation the flags name, Warp's buffers sized for max_batch."""
    graphs = {} if args.warp_graph_cache is None else {"warp_graph_cache": args.warp_graph_cache}
    return dataclasses.replace(sim_cfg, impl=args.impl, warp_max_batch=max_batch,
                               warp_determinism=args.warp_determinism,
                               warp_graph_mode=args.warp_graph_mode,
                               swipe_program=args.swipe_program, **graphs)


# the parts of a SimConfig a benchmark's JSON override flags replace fields of, and the flags
OVERRIDE_FLAGS = {"geometry": "--geometry", "physics": "--physics-config", "motion": "--motion",
                  "camera": "--camera"}


def with_overrides(sim_cfg, **texts: str):
    """sim_cfg with fields of its parts replaced by a JSON object per part, e.g.
    geometry='{"n_links": 8}' (OVERRIDE_FLAGS names each part's flag); SystemExit naming the
    flag for bad JSON or an unknown field, and the part's own config names a bad value."""
    parts = {}
    for part, text in texts.items():
        flag = OVERRIDE_FLAGS[part]
        try:
            fields = json.loads(text)
        except json.JSONDecodeError as e:
            raise SystemExit(f"{flag} must be a JSON object, got {text!r} ({e})") from None
        if not isinstance(fields, dict):
            raise SystemExit(f"{flag} must be a JSON object, got {text!r}")
        current = getattr(sim_cfg, part)
        unknown = sorted(set(fields) - {f.name for f in dataclasses.fields(current)})
        if unknown:
            raise SystemExit(f"{flag}: unknown {type(current).__name__} field(s) {unknown}")
        parts[part] = dataclasses.replace(current, **fields)
    return dataclasses.replace(sim_cfg, **parts)
