"""A fixed-shape replay buffer on the device: pure insert / sample.

A row holds the pooled features the policy reads (7 numbers) and, for the conv encoder only,
the depth crop: with the default pooled encoder a row is 50 bytes, not the crop's 7 kB."""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct


def transition_bytes(depth_shape: tuple[int, int]) -> int:
    """Bytes one stored transition takes, from the buffer's own layout (`ReplayBuffer.create`)."""
    one = jax.eval_shape(lambda: ReplayBuffer.create(1, depth_shape))
    return sum(x.size * x.dtype.itemsize for x in jax.tree.leaves(one.data))


def device_bytes_limit() -> int | None:
    """What the first local device's allocator may hold (None where it does not say: CPU)."""
    stats = jax.local_devices()[0].memory_stats() or {}
    return stats.get("bytes_limit")


def check_fits(capacity: int, buffers_per_device: int, depth_shape: tuple[int, int],
               bytes_limit: int | None) -> None:
    """Refuse, before anything compiles, a replay buffer that cannot fit: an iteration holds
    the old and the new buffer of each member on the device."""
    if not bytes_limit:
        return
    need = 2 * buffers_per_device * capacity * transition_bytes(depth_shape)
    if need > 0.9 * bytes_limit:
        raise ValueError(
            f"train field 'buffer_size' = {capacity} needs {need / 2**30:.1f} GiB on each device "
            f"({buffers_per_device} member(s) per device, old and new buffer), more than 90% of "
            f"the {bytes_limit / 2**30:.1f} GiB it may use: lower buffer_size or the members "
            "per device")


@struct.dataclass
class Batch:
    features: Any  # (n, 7) float32: the pooled features, mean depth (m) and F/T, as observed
    depth: Any     # (n, res, res) float16 (m) for the conv encoder; (n, 1, 1) zeros for pooled
    action: Any    # (n, 4) in [-1, 1]
    reward: Any    # (n,)


@struct.dataclass
class ReplayBuffer:
    data: Batch
    position: Any   # next slot to write
    size: Any       # filled slots

    @classmethod
    def create(cls, capacity: int, depth_shape: tuple[int, int]) -> "ReplayBuffer":
        """An empty buffer; `depth_shape` is what a row keeps of the crop ((1, 1) where the
        encoder reads only the pooled features)."""
        data = Batch(features=jnp.zeros((capacity, 7), jnp.float32),
                     depth=jnp.zeros((capacity,) + tuple(depth_shape), jnp.float16),
                     action=jnp.zeros((capacity, 4), jnp.float32),
                     reward=jnp.zeros((capacity,), jnp.float32))
        return cls(data=data, position=jnp.int32(0), size=jnp.int32(0))

    @property
    def capacity(self) -> int:
        return self.data.reward.shape[0]

    def insert(self, features, depth, action, reward, valid) -> "ReplayBuffer":
        """Write the rows where valid is True, in order, at the ring position."""
        cap = self.capacity
        valid = valid.astype(jnp.int32)
        offset = jnp.cumsum(valid) - 1
        idx = jnp.where(valid > 0, (self.position + offset) % cap, cap)  # cap = dropped
        put = lambda buf, x: buf.at[idx].set(x.astype(buf.dtype), mode="drop")
        data = Batch(features=put(self.data.features, features), depth=put(self.data.depth, depth),
                     action=put(self.data.action, action), reward=put(self.data.reward, reward))
        n = valid.sum()
        return ReplayBuffer(data=data, position=(self.position + n) % cap,
                            size=jnp.minimum(self.size + n, cap))

    def sample(self, key: jax.Array, n: int) -> Batch:
        idx = jax.random.randint(key, (n,), 0, jnp.maximum(self.size, 1))
        return jax.tree.map(lambda x: x[idx], self.data)
