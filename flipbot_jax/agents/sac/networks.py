"""Flax networks: the cross-sensory encoder, the squashed-Gaussian actor and the twin critics.

Cross-sensory encoder (the paper's): the depth crop is globally pooled (its mean depth, m),
concatenated with the six F/T values into a 1x7 vector, normalised, and an MLP compresses it
to a latent. The optional convolutional encoder adds features of the crop's shape relative to
its own mean depth.
"""

from __future__ import annotations

from typing import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp

ENCODERS = ("pooled", "conv")
LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0


def pooled_features(depth: jax.Array, ft: jax.Array) -> jax.Array:
    """(..., 7): global mean of the depth crop (m) and the six F/T channels."""
    return jnp.concatenate([depth.mean(axis=(-2, -1))[..., None], ft], axis=-1)


class Encoder(nn.Module):
    """(normalised 7-vector, depth crop) -> latent."""

    latent: int = 64
    kind: str = "pooled"

    @nn.compact
    def __call__(self, features: jax.Array, depth: jax.Array) -> jax.Array:
        x = features
        if self.kind == "conv":
            rel = (depth - depth.mean(axis=(-2, -1), keepdims=True))[..., None] / 0.002
            h = nn.relu(nn.Conv(8, (5, 5), strides=(3, 3))(rel))
            h = nn.relu(nn.Conv(16, (3, 3), strides=(2, 2))(h))
            h = h.mean(axis=(-3, -2))
            x = jnp.concatenate([x, h], axis=-1)
        return nn.relu(nn.Dense(self.latent)(x))


class MLP(nn.Module):
    hidden: Sequence[int]
    out: int

    @nn.compact
    def __call__(self, x):
        for h in self.hidden:
            x = nn.relu(nn.Dense(h)(x))
        return nn.Dense(self.out)(x)


class Actor(nn.Module):
    """Mean and log-std of the pre-tanh Gaussian over the 4 action coordinates."""

    hidden: Sequence[int] = (256, 256)
    latent: int = 64
    encoder: str = "pooled"
    action_dim: int = 4

    @nn.compact
    def __call__(self, features, depth):
        z = Encoder(self.latent, self.encoder)(features, depth)
        out = MLP(self.hidden, 2 * self.action_dim)(z)
        mean, log_std = jnp.split(out, 2, axis=-1)
        return mean, jnp.clip(log_std, LOG_STD_MIN, LOG_STD_MAX)


class TwinCritic(nn.Module):
    """Two Q heads, each with its own encoder: (features, depth, action) -> (2, ...)."""

    hidden: Sequence[int] = (256, 256)
    latent: int = 64
    encoder: str = "pooled"

    @nn.compact
    def __call__(self, features, depth, action):
        qs = []
        for _ in range(2):
            z = Encoder(self.latent, self.encoder)(features, depth)
            qs.append(MLP(self.hidden, 1)(jnp.concatenate([z, action], axis=-1))[..., 0])
        return jnp.stack(qs)


def sample_action(mean, log_std, key):
    """Tanh-squashed Gaussian sample in [-1, 1] and its log-probability."""
    std = jnp.exp(log_std)
    u = mean + std * jax.random.normal(key, mean.shape)
    a = jnp.tanh(u)
    logp = (-0.5 * ((u - mean) / std) ** 2 - log_std - 0.5 * jnp.log(2 * jnp.pi)).sum(-1)
    logp -= (2 * (jnp.log(2.0) - u - jax.nn.softplus(-2 * u))).sum(-1)
    return a, logp
