"""What runs and sweeps write: JSON and CSV written whole through a temporary file, TensorBoard
scalars, progress on the terminal, the learning curve."""

from __future__ import annotations

import csv
import json
import sys
import time
from pathlib import Path

import numpy as np


def write_json(path: Path, obj) -> None:
    """Write JSON through a temporary file, so a crash never leaves half a file."""
    path = Path(path)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(obj, indent=1))
    tmp.replace(path)


def write_rows(path: Path, rows: list[dict], fields: tuple[str, ...]) -> None:
    """A CSV of `rows` (missing cells empty), written whole through a temporary file."""
    path = Path(path)
    tmp = path.with_suffix(".tmp")
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in fields})
    tmp.replace(path)


def read_rows(path: Path) -> list[dict]:
    """The rows of a CSV written by `write_rows`, counts as integers, the rest as floats."""
    path = Path(path)
    if not path.exists():
        return []
    with path.open() as f:
        return [{k: _number(v) for k, v in r.items() if v != ""} for r in csv.DictReader(f)]


def _number(text: str) -> int | float:
    try:
        return int(text)
    except ValueError:
        return float(text)


def tensorboard(out: Path):
    try:
        from tensorboardX import SummaryWriter
    except ImportError:
        return None
    return SummaryWriter(str(Path(out) / "tensorboard"))


class Progress:
    """A tqdm bar, or with `bar=False` a line on stderr every `every_s` seconds (and at the
    end), so that a run without a terminal still says how far it got."""

    def __init__(self, total: int, start: int = 0, bar: bool = True, desc: str = "train",
                 every_s: float = 20.0):
        self.total, self.done, self.desc, self.every_s = total, start, desc, every_s
        self.bar = None
        self.t0 = self.last = time.time()
        if bar:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=start, desc=desc, unit="it")

    def update(self, n: int = 1, **figures) -> None:
        self.done += n
        if self.bar is not None:
            self.bar.set_postfix(**figures)
            self.bar.update(n)
            return
        now = time.time()
        if now - self.last >= self.every_s or self.done >= self.total:
            self.last = now
            shown = " ".join(f"{k} {v}" for k, v in figures.items())
            print(f"{self.desc}: {self.done}/{self.total} it, {now - self.t0:.0f} s  {shown}",
                  file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def plot_learning_curve(rows: list[dict], path: Path) -> None:
    """Success rate against attempts, simulated robot hours and wall-clock (the paper's
    Fig. 4b)."""
    if not rows:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sr = np.array([r["success_rate"] for r in rows])
    k = max(1, len(sr) // 20)
    smooth = np.convolve(sr, np.ones(k) / k, mode="valid")
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), sharey=True)
    for ax, key, label in zip(axes, ("attempts", "robot_hours", "wall_s"),
                              ("attempts", "simulated robot hours", "wall-clock (s)")):
        x = np.array([r[key] for r in rows])
        ax.plot(x, sr, alpha=0.3, color="tab:blue")
        ax.plot(x[k - 1:], smooth, color="tab:blue")
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("success rate (training batch)")
    axes[0].set_ylim(0, 1)
    fig.suptitle("Flipbot learning curve")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
