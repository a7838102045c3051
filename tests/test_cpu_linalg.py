"""Batched Cholesky on the CPU (flipbot_jax/cpu_linalg.py): same numbers, no stall."""

import subprocess
import sys
import textwrap

import jax
import jax.numpy as jnp
import numpy as np

from flipbot_jax.physics import cpu_linalg

# Four independent batched factorisations in one program: on a 2-core CPU, jaxlib 0.10's
# batched potrf stalls here (both pool threads wait for pieces queued behind them).
CONCURRENT_CHOLESKY = textwrap.dedent("""
    import jax, jax.numpy as jnp
    from flipbot_jax.physics import cpu_linalg
    assert cpu_linalg.install()
    a = jax.random.normal(jax.random.PRNGKey(0), (4, 256, 29, 29))
    spd = a @ jnp.swapaxes(a, -1, -2) + 29 * jnp.eye(29)
    f = jax.jit(lambda x: [jnp.linalg.cholesky(x[i] * (i + 1)) for i in range(4)])
    for _ in range(10):
        jax.block_until_ready(f(spd))
    print("finished")
""")


def _spd(shape, n, seed=0):
    a = np.random.default_rng(seed).normal(size=shape + (n, n)).astype(np.float32)
    return a @ np.swapaxes(a, -1, -2) + n * np.eye(n, dtype=np.float32)


def test_concurrent_batched_cholesky_finishes():
    proc = subprocess.run([sys.executable, "-c", CONCURRENT_CHOLESKY], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "finished" in proc.stdout


def test_batched_cholesky_matches_single_matrix_factors():
    assert cpu_linalg.install()
    x = _spd((3, 5), 7)
    batched = np.asarray(jax.jit(jnp.linalg.cholesky)(x))
    single = jax.jit(jnp.linalg.cholesky)
    for i in range(3):
        for j in range(5):
            np.testing.assert_array_equal(batched[i, j], np.asarray(single(x[i, j])))
    np.testing.assert_allclose(batched, np.linalg.cholesky(x.astype(np.float64)), rtol=1e-5,
                               atol=1e-5)
    # vmap (how MJX reaches it), cho_factor and gradients go through the same lowering
    factor = jax.jit(jax.vmap(jax.vmap(lambda m: jax.scipy.linalg.cho_factor(m, lower=True)[0])))
    np.testing.assert_array_equal(np.tril(np.asarray(factor(x))), batched)
    grad = jax.grad(lambda m: jnp.linalg.cholesky(m).sum())(jnp.asarray(x[0]))
    assert grad.shape == x[0].shape and bool(jnp.isfinite(grad).all())
