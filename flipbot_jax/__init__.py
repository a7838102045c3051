"""flipbot_jax: the Flipbot paper-singulation system as a JAX trainer on MuJoCo MJX."""

import contextlib as _contextlib
import io as _io

# MJX prints a notice on stdout when its optional Warp backend is absent, and Warp, where it is
# installed, a banner and a line per kernel module it loads; keep stdout clean for the JSON
# that the benchmarks print.
with _contextlib.redirect_stdout(_io.StringIO()):
    try:
        import warp as _warp
        _warp.config.quiet = True
        if hasattr(_warp, "LOG_WARNING"):
            _warp.config.log_level = _warp.LOG_WARNING
    except ImportError:
        pass
    from mujoco import mjx as _mjx  # noqa: F401

__version__ = "0.1.0"
