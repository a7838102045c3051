"""F/T after the swipe by paper type and page index (the paper's Fig. 3), as a PNG and JSON.

    python studies/ft_signature.py [--backend c|jax] [--tilt 0] [--out docs/ft_signature.png]

Each point is one swipe on a book of 60 pages at the given page, nominal paper properties,
sensor noise off. Found: the friction the finger feels per newton it presses, fx / fz, keeps
printer, coated and plastic paper apart at every page and tilt (README, "The swipe's F/T").
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

CHANNELS = ["fx (N)", "fy (N)", "fz (N)", "mx (N m)", "my (N m)", "mz (N m)"]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--backend", choices=("c", "jax", "warp"), default="c")
    ap.add_argument("--tilt", type=float, default=0.0)
    ap.add_argument("--pages", default="0,8,16,24,32,40,48,56")
    ap.add_argument("--out", default="ft_signature.png")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    from flipbot_jax.env.landscape import swipe_scenes
    from flipbot_jax.papers import BUILTIN_PAPERS
    from flipbot_jax.physics.backend import make_physics
    from flipbot_jax.physics.config import SimConfig
    from flipbot_jax.physics.scene import nominal_scene

    pages = [int(p) for p in args.pages.split(",")]
    scenes = [nominal_scene("book", BUILTIN_PAPERS[name], args.tilt, page=pg)
              for name in BUILTIN_PAPERS for pg in pages]
    ft = np.asarray(swipe_scenes(make_physics(SimConfig(backend=args.backend)), scenes).obs.ft)
    ft = ft.reshape(len(BUILTIN_PAPERS), len(pages), 6)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # fx, fz, my, and fx / fz: the friction the finger feels per newton it presses
    panels = [(CHANNELS[ch], ft[:, :, ch]) for ch in (0, 2, 4)]
    panels.append(("fx / fz", ft[:, :, 0] / ft[:, :, 2]))
    fig, axes = plt.subplots(1, len(panels), figsize=(15, 3.4))
    for ax, (label, values) in zip(axes, panels):
        for i, name in enumerate(BUILTIN_PAPERS):
            ax.plot(pages, values[i], marker="o", label=name)
        ax.set_xlabel("page index")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.suptitle(f"F/T after the swipe, book, tilt {args.tilt:g} deg ({args.backend} physics)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    result = {"backend": args.backend, "pages": pages,
              "papers": list(BUILTIN_PAPERS), "ft": ft.tolist(),
              "png": args.out}
    print(json.dumps(result) if args.json else f"wrote {args.out}")


if __name__ == "__main__":
    main()
