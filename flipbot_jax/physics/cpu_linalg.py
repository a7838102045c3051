"""Batched Cholesky on the CPU without the jaxlib 0.10 thread-pool deadlock.

MJX's Newton solver and its mass-matrix and implicit-integrator factorisations call
`jax.scipy.linalg.cho_factor` once per environment, so a vmapped batch of environments becomes
one batched Cholesky. jaxlib 0.10's CPU kernel for it (LAPACK potrf) splits the batch over
XLA's intra-op thread pool and blocks until the pieces are done. When as many of these calls
run at once as the pool has threads (2 on a 2-core machine), every pool thread waits for
pieces queued behind it, and the program never finishes: a stall with all threads idle.

`install()` lowers a batched Cholesky on the CPU to a loop of single-matrix LAPACK calls.
A single matrix is never split, so nothing waits on the pool. The results are bitwise those of
the batched call; a batch of 4,096 29 x 29 matrices takes about 2x the batched call's time
(XLA's own Cholesky expansion, the other way out, took 30x). Accelerator lowerings are untouched.
"""

from __future__ import annotations

import warnings

import jax
from jax import lax
from jax.interpreters import mlir

_INSTALLED = False


def _single_matrix_lowering():
    """The CPU lowering jax registers for cholesky (LAPACK potrf), or None if not found."""
    try:
        from jax._src.lax import linalg as _linalg
        return _linalg._cholesky_cpu_lowering
    except (ImportError, AttributeError):
        return None


def install() -> bool:
    """Register the looped CPU lowering of `cholesky_p`; idempotent. False if unavailable."""
    global _INSTALLED
    if _INSTALLED:
        return True
    single = _single_matrix_lowering()
    cholesky_p = getattr(jax.lax.linalg, "cholesky_p", None)
    if single is None or cholesky_p is None:
        warnings.warn("flipbot_jax: this jax has no known CPU Cholesky lowering to wrap; batched "
                      "MJX on a CPU may stall (see flipbot_jax/cpu_linalg.py)", stacklevel=2)
        return False

    def looped(x):
        flat = x.reshape((-1,) + x.shape[-2:])
        return lax.map(cholesky_p.bind, flat).reshape(x.shape)

    looped_lowering = mlir.lower_fun(looped, multiple_results=False)

    def lowering(ctx, x):
        (aval,) = ctx.avals_in
        if aval.ndim == 2:
            return single(ctx, x)
        return looped_lowering(ctx, x)

    mlir.register_lowering(cholesky_p, lowering, platform="cpu")
    _INSTALLED = True
    return True
