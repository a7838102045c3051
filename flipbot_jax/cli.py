"""What the command lines share: `--set KEY=VALUE` over a config, with every key listed in --help."""

from __future__ import annotations

import argparse
import textwrap

from flipbot_jax import config_io


def add_set_flag(ap: argparse.ArgumentParser, cfg, prefix: str = "", what: str = "config") -> None:
    """--set KEY=VALUE (repeatable) for the dotted fields of `cfg`; the epilog lists them."""
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help=f"override a {what} field (dotted; values are Python literals), e.g. "
                         f"--set {prefix}geometry.n_links=8; every key is listed below")
    keys = ", ".join(config_io.field_paths(cfg, prefix))
    listing = textwrap.fill(keys, width=96, initial_indent="  ", subsequent_indent="  ")
    ap.epilog = ((ap.epilog + "\n\n") if ap.epilog else "") + f"--set keys:\n{listing}"


def sim_config(items: list[str], backend: str | None = None):
    """The SimConfig of --set sim.KEY=VALUE items (and a backend, if given); ValueError naming
    a key that is not a simulator field or a bad value."""
    from flipbot_jax.physics.config import SimConfig

    overrides = config_io.parse_set(items)
    bad = [k for k in overrides if not k.startswith("sim.")]
    if bad:
        raise ValueError(f"--set {bad[0]}: only simulator fields (sim.*) are set here")
    overrides = {k[4:]: v for k, v in overrides.items()}
    if backend is not None:
        overrides = {"backend": backend} | overrides
    return config_io.with_overrides(SimConfig(), overrides, prefix="sim.")


def add_compile_cache_flags(ap: argparse.ArgumentParser) -> None:
    """--compile-cache DIR / --no-compile-cache: JAX's persistent compilation cache."""
    ap.add_argument("--compile-cache", default=None, metavar="DIR",
                    help="JAX's persistent compilation cache: programs compiled once are read "
                         "back by the next run (default $FLIPBOT_JAX_COMPILE_CACHE or "
                         "~/.cache/flipbot_jax/xla)")
    ap.add_argument("--no-compile-cache", action="store_true",
                    help="compile every program afresh")


def use_compile_cache(args) -> str | None:
    """Turn JAX's persistent compilation cache on in the folder the flags name (a cache the
    environment already set, JAX_COMPILATION_CACHE_DIR, is kept); returns the folder."""
    import os
    from pathlib import Path

    import jax

    if args.no_compile_cache:
        return None
    folder = (args.compile_cache or os.environ.get("JAX_COMPILATION_CACHE_DIR")
              or os.environ.get("FLIPBOT_JAX_COMPILE_CACHE")
              or str(Path.home() / ".cache" / "flipbot_jax" / "xla"))
    Path(folder).mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", folder)
    return folder
