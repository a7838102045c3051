"""What MuJoCo Warp's CUDA graphs do in a benchmark: how many it captures, how many it keeps.

In its default GPU mode Warp replays a captured graph only for the buffer addresses it was
captured with; a capture records every launch of a physics step again from Python, so a
program whose step captures on every call runs at a fraction of its speed (BENCHMARKS.md).
"""

from __future__ import annotations


def count_warp_captures() -> dict:
    """A counter of the CUDA graphs Warp captures from now on: {"n": count}."""
    import warp

    counter = {"n": 0}
    base = warp.ScopedCapture

    class CountedCapture(base):
        def __enter__(self):
            counter["n"] += 1
            return super().__enter__()

    warp.ScopedCapture = CountedCapture   # Warp's JAX calls look it up at every capture
    return counter


def warp_graphs_kept() -> int:
    """How many captured graphs Warp's call sites hold now."""
    from flipbot_jax.sim import warp_call_sites

    return sum(c.graph_cache_size for c in warp_call_sites())
