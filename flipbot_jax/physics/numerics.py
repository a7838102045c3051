"""Exact constants in either precision: float64 for C MuJoCo's values, float32 for MJX's."""

from __future__ import annotations

import numpy as np


def const(values, dtype, xp=np):
    """`values` as a constant array of `dtype`, exactly. Inside a JAX program a float64
    constant (a Python float, or an array of them) enters through float32 unless it is built
    from its bits, so float64 ones are; float32 ones are what the Python float would give."""
    values = np.asarray(values, np.float64)
    if xp is np or np.dtype(dtype) != np.float64:
        return xp.asarray(values, dtype=dtype)
    import jax

    bits = np.ascontiguousarray(values).view(np.uint32).reshape(values.shape + (2,))
    return jax.lax.bitcast_convert_type(xp.asarray(bits), np.float64)
