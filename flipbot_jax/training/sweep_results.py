"""What a sweep writes at its end: members ranked, settings aggregated over seeds, curves."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

def aggregate(rows: list[dict]) -> list[dict]:
    """Per setting: mean and spread of the final success rate over seeds, attempts to 90%."""
    by: dict[str, list[dict]] = {}
    for r in rows:
        by.setdefault(r["setting"], []).append(r)
    out = []
    for setting, rs in by.items():
        ok = [r for r in rs if not r["failed"]]
        sr = np.array([r["final_success_rate"] for r in ok]) if ok else np.array([np.nan])
        hits = [r["attempts_to_90"] for r in ok if r["attempts_to_90"] is not None]
        out.append(dict(setting=setting or "base", seeds=len(rs), failed=len(rs) - len(ok),
                        sr_mean=float(sr.mean()), sr_std=float(sr.std()),
                        reached_90=len(hits),
                        attempts_to_90_mean=float(np.mean(hits)) if hits else None))
    out.sort(key=lambda a: (-np.nan_to_num(a["sr_mean"], nan=-1.0),
                            a["attempts_to_90_mean"] or math.inf))
    return out


def write_results(rows: list[dict], curves: dict, out: Path) -> None:
    fields = ("rank", "member", "setting", "seed", "failed", "final_success_rate",
              "attempts_to_90", "attempts", "wall_s")
    with (out / "sweep_results.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for k, r in enumerate(rows):
            w.writerow(dict(r, rank=k + 1))
    agg = aggregate(rows)
    lines = ["# Sweep results", "",
             "Settings ranked by final success rate (training batch, mean of the last 5 "
             "iterations), mean and standard deviation over seeds; attempts to 90% = first "
             "point where the 3-iteration mean reaches 0.9.", "",
             "| rank | setting | seeds | failed | success rate | reached 90% | attempts to 90% |",
             "|---|---|---|---|---|---|---|"]
    for k, a in enumerate(agg):
        to90 = f"{a['attempts_to_90_mean']:.0f}" if a["attempts_to_90_mean"] is not None else "-"
        lines.append(f"| {k + 1} | `{a['setting']}` | {a['seeds']} | {a['failed']} | "
                     f"{a['sr_mean']:.3f} ± {a['sr_std']:.3f} | {a['reached_90']}/{a['seeds']} "
                     f"| {to90} |")
    lines += ["", "## Members", "", "| rank | member | setting | seed | failed | success rate "
              "| attempts to 90% |", "|---|---|---|---|---|---|---|"]
    for k, r in enumerate(rows):
        lines.append(f"| {k + 1} | {r['member']} | `{r['setting'] or 'base'}` | {r['seed']} | "
                     f"{'yes' if r['failed'] else 'no'} | {r['final_success_rate']:.3f} | "
                     f"{r['attempts_to_90'] if r['attempts_to_90'] is not None else '-'} |")
    (out / "sweep_results.md").write_text("\n".join(lines) + "\n")
    plot_curves(rows, curves, out / "sweep_curves.png")


def plot_curves(rows: list[dict], curves: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    settings = sorted({r["setting"] for r in rows})
    colors = {s: plt.cm.tab10(i % 10) for i, s in enumerate(settings)}
    fig, ax = plt.subplots(figsize=(8, 4.5))
    seen = set()
    for r in rows:
        c = curves[r["member"]]
        x = [p["attempts"] for p in c]
        y = np.array([p["success_rate"] for p in c])
        k = max(1, len(y) // 20)
        y = np.convolve(y, np.ones(k) / k, mode="same")
        label = (r["setting"] or "base") if r["setting"] not in seen else None
        seen.add(r["setting"])
        ax.plot(x, y, color=colors[r["setting"]], ls="--" if r["failed"] else "-",
                alpha=0.8, label=label)
    ax.set_xlabel("attempts (per member)")
    ax.set_ylabel("success rate (training batch)")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    if len(settings) <= 12:
        ax.legend(fontsize=7)
    ax.set_title("Sweep learning curves (dashed: failed)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
