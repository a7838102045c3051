"""Where a traced call's GPU time goes, kernel by kernel, and how near each runs to the GPU's bounds.

    python bench/env_breakdown.py --backend warp --batch 16384 --parts step --trace TRACES
    ncu --profile-from-start off --launch-count 400 --csv --page raw --metrics NCU_METRICS \\
        python bench/env_breakdown.py ... --profile-range > ncu.csv
    python bench/kernel_account.py TRACES/step [--ncu ncu.csv] --json

(`BACKEND=warp bench/gpu_session.sh OUT kernels` runs all three, NCU_METRICS' names joined by
commas.)

From the Perfetto trace that `jax.profiler` writes (every kernel of the device's streams, Warp's
through its FFI calls too): the call's span on the device, the time some kernel ran (`busy`;
the rest is the gaps between launches), the launches, and the kernels by total time. With an
Nsight Compute CSV of a sample of the same program's launches: each kernel's DRAM, L2 and SM
throughput as a percentage of the GPU's peak and its achieved occupancy, and their averages
weighted by the trace's time, which say what bounds the step: a kernel near the DRAM peak is
memory-bound, one near the SM peak compute-bound, one far from both latency-bound (too few
threads, or too short, to fill the GPU).
"""

from __future__ import annotations

import argparse
import csv
import gzip
import json
import sys
from collections import defaultdict
from pathlib import Path

NCU_METRICS = {
    "gpu__time_duration.sum": "ncu_time_ns",
    "dram__throughput.avg.pct_of_peak_sustained_elapsed": "dram_pct",
    "lts__throughput.avg.pct_of_peak_sustained_elapsed": "l2_pct",
    "sm__throughput.avg.pct_of_peak_sustained_elapsed": "sm_pct",
    "sm__warps_active.avg.pct_of_peak_sustained_active": "occupancy_pct",
    "launch__grid_size": "grid_size",
}


def device_kernels(trace_dir: Path) -> tuple[list[tuple[str, float, float]], list[str]]:
    """(name, start us, duration us) of every kernel on a GPU stream of the newest Perfetto
    trace under `trace_dir`, and the names of the device threads seen."""
    files = sorted(Path(trace_dir).rglob("perfetto_trace.json.gz"))
    if not files:
        raise SystemExit(f"no perfetto_trace.json.gz under {trace_dir}")
    events = json.load(gzip.open(files[-1]))["traceEvents"]
    processes, threads = {}, {}
    for e in events:
        if e.get("ph") == "M" and e.get("name") == "process_name":
            processes[e["pid"]] = e["args"]["name"]
        elif e.get("ph") == "M" and e.get("name") == "thread_name":
            threads[(e["pid"], e["tid"])] = e["args"]["name"]
    gpu = {pid for pid, name in processes.items() if name.startswith("/device:GPU")}
    streams = {key for key, name in threads.items() if key[0] in gpu and name.startswith("Stream")}
    kernels = [(e["name"], float(e["ts"]), float(e["dur"])) for e in events
               if e.get("ph") == "X" and (e["pid"], e.get("tid")) in streams]
    return kernels, sorted({threads[k] for k in threads if k[0] in gpu})


def busy_time(kernels) -> float:
    """The time (us) at least one kernel ran: the union of the kernels' intervals."""
    total, end = 0.0, -float("inf")
    for _, start, dur in sorted(kernels, key=lambda k: k[1]):
        stop = start + dur
        if stop > end:
            total += stop - max(start, end)
            end = stop
    return total


def read_ncu(path: Path) -> dict[str, dict[str, float]]:
    """Per kernel name, the median of each NCU_METRICS value over its profiled launches."""
    lines = Path(path).read_text().splitlines()
    start = next((i for i, line in enumerate(lines) if line.startswith('"ID"')), None)
    if start is None:
        raise SystemExit(f"{path}: no ncu CSV header (a line starting \"ID\")")
    per_kernel = defaultdict(lambda: defaultdict(list))
    for row in csv.DictReader(lines[start:]):
        if not row.get("ID", "").isdigit():   # the units row
            continue
        for metric, key in NCU_METRICS.items():
            value = row.get(metric, "").replace(",", "")
            try:
                per_kernel[row["Kernel Name"]][key].append(float(value))
            except ValueError:
                pass
    return {name: {k: sorted(v)[len(v) // 2] for k, v in m.items()} | {"ncu_launches": len(
        next(iter(m.values()), []))} for name, m in per_kernel.items()}


def account(trace_dir: Path, ncu: Path | None = None, top: int = 25) -> dict:
    kernels, device_threads = device_kernels(trace_dir)
    if not kernels:
        return dict(trace=str(trace_dir), kernels=0, device_threads=device_threads,
                    note="no kernel on a GPU stream in the trace")
    first = min(k[1] for k in kernels)
    span = max(k[1] + k[2] for k in kernels) - first
    busy = busy_time(kernels)
    by_name = defaultdict(lambda: [0, 0.0])
    for name, _, dur in kernels:
        by_name[name][0] += 1
        by_name[name][1] += dur
    total = sum(t for _, t in by_name.values())
    ranked = sorted(by_name.items(), key=lambda kv: -kv[1][1])
    rows = [dict(kernel=name, launches=n, total_ms=t / 1e3, mean_us=t / n, share=t / total)
            for name, (n, t) in ranked[:top]]
    out = dict(trace=str(trace_dir), span_ms=span / 1e3, busy_ms=busy / 1e3,
               busy_fraction=busy / span, launches=len(kernels), distinct_kernels=len(by_name),
               mean_kernel_us=total / len(kernels),
               gap_per_launch_us=(span - busy) / len(kernels), top=rows)
    if ncu:
        profiled = read_ncu(ncu)
        for row in rows:
            row.update(profiled.get(row["kernel"], {}))
        seen = [(name, t) for name, (_, t) in by_name.items() if name in profiled]
        weight = sum(t for _, t in seen)
        out["ncu"] = dict(file=str(ncu), kernels_profiled=len(profiled),
                          trace_time_covered=weight / total if total else 0.0)
        if weight:
            for key in ("dram_pct", "l2_pct", "sm_pct", "occupancy_pct"):
                have = [(profiled[n][key], t) for n, t in seen if key in profiled[n]]
                if have:
                    out["ncu"][f"time_weighted_{key}"] = (
                        sum(v * t for v, t in have) / sum(t for _, t in have))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("trace", help="a folder holding a jax.profiler trace (perfetto_trace.json.gz)")
    ap.add_argument("--ncu", default=None, help="an Nsight Compute CSV (--csv --page raw)")
    ap.add_argument("--top", type=int, default=25)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    out = account(Path(args.trace), Path(args.ncu) if args.ncu else None, args.top)
    print(json.dumps(out, indent=None if args.json else 1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
