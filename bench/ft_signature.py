"""F/T after the swipe by paper type and page index (the paper's Fig. 3), as a PNG and JSON.

    python bench/ft_signature.py [--physics c|mjx] [--physics-variant ft_contact]
        [--out ft_signature.png] [--json]

Each point is one swipe on a book of 60 pages at the given page, nominal paper properties,
sensor noise off, C MuJoCo float64 by default (MJX with --physics mjx).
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
    ap.add_argument("--physics", choices=("c", "mjx"), default="c")
    ap.add_argument("--physics-variant", default="default", help="a name in flipbot_jax.sim.PHYSICS_VARIANTS (default, ft_contact, ...)")
    ap.add_argument("--tilt", type=float, default=0.0)
    ap.add_argument("--pages", default="0,8,16,24,32,40,48,56")
    ap.add_argument("--out", default="ft_signature.png")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    from flipbot_jax.papers import BUILTIN_PAPERS
    from flipbot_jax.scene import nominal_scene, stack_scenes
    from flipbot_jax.sim import physics_variant

    sim_cfg = physics_variant(args.physics_variant)

    pages = [int(p) for p in args.pages.split(",")]
    scenes = [nominal_scene("book", BUILTIN_PAPERS[name], args.tilt, page=pg)
              for name in BUILTIN_PAPERS for pg in pages]
    if args.physics == "c":
        from flipbot_jax.cmujoco import CSimulator

        _, _, obs, _, _ = CSimulator(sim_cfg).swipe(scenes, np.random.default_rng(0))
        ft = obs["ft"]
    else:
        import jax

        from flipbot_jax.env import EnvConfig, PaperStackEnv

        env = PaperStackEnv(EnvConfig(sim=sim_cfg))
        st = jax.jit(env.batch_reset_to)(jax.tree.map(np.asarray, stack_scenes(scenes)),
                                         jax.random.PRNGKey(0))
        ft = np.asarray(st.swipe.obs.ft)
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
    fig.suptitle(f"F/T after the swipe, book, tilt {args.tilt:g} deg ({args.physics} physics, "
                 f"{args.physics_variant} variant)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    result = {"physics_variant": args.physics_variant, "pages": pages,
              "papers": list(BUILTIN_PAPERS), "ft": ft.tolist(),
              "png": args.out}
    print(json.dumps(result) if args.json else f"wrote {args.out}")


if __name__ == "__main__":
    main()
