"""The fit's report: measured against fitted F/T per swipe, the press offsets and the
friction's profile (PNG), and a one-page HTML."""

from __future__ import annotations

import html as html_lib

import numpy as np

from flipbot_jax.calibrate.fit import CHANNEL_NAMES


def chart(result: dict, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rep = result["report"]
    measured, fitted = np.asarray(rep["measured"]), np.asarray(rep["fitted"])
    profile = rep.get("friction_profile")
    fig, axes = plt.subplots(1, 4 if profile else 3, figsize=(17 if profile else 13, 3.6))
    x = np.arange(len(measured))
    for j, (ax, name) in enumerate(zip(axes[:2], CHANNEL_NAMES)):
        ax.errorbar(x, measured[:, j], yerr=2 * rep["sigma_n"], fmt="o", ms=4, label="logged")
        ax.plot(x, fitted[:, j], "x", ms=7, label="replayed, fitted paper")
        ax.set_xlabel("swipe")
        ax.set_ylabel(f"{name}, hold's mean (N)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    off = 1e3 * np.asarray(rep["press_offsets_m"])
    axes[2].bar(np.arange(len(off)), off, color="C2")
    axes[2].set_xlabel("spot" if len(off) < len(x) else "swipe")
    axes[2].set_ylabel("fitted press offset (mm)")
    axes[2].grid(alpha=0.3)
    if profile:
        static = result["calibration"]["properties"]["static_friction"]
        per_scale = static["value"] / profile["value"]
        mu, ss = per_scale * np.asarray(profile["scales"]), np.asarray(profile["sum_sq"])
        ax = axes[3]
        ax.plot(mu, ss - ss.min(), "o-", ms=4)
        ax.axhline(profile["threshold"], color="C3", ls="--", label="95% threshold")
        low, high = static["interval_95"]
        ax.axvspan(low, min(high, mu.max()), color="C2", alpha=0.15, label="interval")
        ax.set_xlabel("static friction")
        ax.set_ylabel("residual sum of squares - min (sigma^2)")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle(f"calibrate fit: {len(x)} swipes, residual rms {rep['residual_rms_sigma']:.1f} "
                 "sensor sigmas", x=0.02, ha="left")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def html(result: dict, png_name: str) -> str:
    rep, props = result["report"], result["calibration"]["properties"]
    e = html_lib.escape
    rows = "".join(
        f"<tr><td>{e(k)}</td><td>{v['value']:.4g}</td><td>"
        + (f"{v['interval_95'][0]:.4g} .. {v['interval_95'][1]:.4g}" if v["interval_95"]
           else "-") + f"</td><td>{e(v['source'])}</td></tr>" for k, v in props.items())
    left = "".join(f"<li>{e(str(a))} swipe {b}: {e(c)}</li>" for a, b, c in rep["left_out"])
    return (f"<!doctype html><meta charset='utf-8'><title>calibrate fit: "
            f"{e(result['paper']['name'])}</title><h1>Paper '{e(result['paper']['name'])}'</h1>"
            f"<p>{rep['swipes']} swipes replayed on C MuJoCo from paper '{e(rep['start'])}'; "
            f"residual rms {rep['residual_rms_sigma']:.2f} sensor sigmas ({rep['sigma_n']:.4f} N "
            f"a phase mean); {rep['replays']} replays in {rep['seconds']:.0f} s.</p>"
            f"<table border=1 cellpadding=4><tr><th>property</th><th>value</th>"
            f"<th>95% interval</th><th>source</th></tr>{rows}</table>"
            f"<p><img src='{e(png_name)}' alt='logged and fitted F/T per swipe'></p>"
            + (f"<p>Left out:</p><ul>{left}</ul>" if left else ""))
