"""flipbot_jax: the Flipbot paper-singulation system as a JAX trainer on MuJoCo MJX."""

import contextlib as _contextlib
import io as _io

# MJX prints a notice on stdout when its optional Warp backend is absent; keep stdout clean
# for the JSON that the benchmarks print.
with _contextlib.redirect_stdout(_io.StringIO()):
    from mujoco import mjx as _mjx  # noqa: F401

__version__ = "0.1.0"
