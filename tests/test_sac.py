"""The SAC learner on a contextual bandit with a known optimum; keys are never reused."""

import jax
import jax.numpy as jnp
import numpy as np

from flipbot_jax.agents.sac.learner import SAC, SACConfig


def _train_on_bandit(sac, observation):
    """60 iterations of 64 attempts on a two-context bandit whose rewarded first action
    coordinate is > 0.3 in context 1 and < -0.3 in context 0; `observation(ctx)` gives the
    (depth, ft) that show the context. Returns the learner state and the last metrics."""
    state = sac.init(jax.random.PRNGKey(0), 4096)

    @jax.jit
    def iteration(state, key):
        k_ctx, k_act = jax.random.split(key)
        ctx = jax.random.bernoulli(k_ctx, 0.5, (64,))
        depth, ft = observation(ctx)
        action = sac.act(state, depth, ft, k_act)
        good = jnp.where(ctx, action[:, 0] > 0.3, action[:, 0] < -0.3).astype(jnp.float32)
        state = sac.observe(state, depth, ft, action, good, jnp.ones(64, bool))
        return sac.update_many(state, 8)

    for i in range(60):
        state, metrics = iteration(state, jax.random.PRNGKey(100 + i))
    return state, metrics


def test_sac_solves_a_contextual_bandit():
    """Context = mean depth (two stacks); the rewarded action's first coordinate flips sign."""
    sac = SAC(SACConfig(batch_size=128, hidden=(64, 64), latent=32, learning_rate=3e-3), (4, 4))
    state, metrics = _train_on_bandit(sac, lambda ctx: (
        jnp.where(ctx, 0.25, 0.15)[:, None, None] * jnp.ones((ctx.shape[0], 4, 4)),
        jnp.zeros((ctx.shape[0], 6))))
    depth = jnp.stack([jnp.full((4, 4), 0.25), jnp.full((4, 4), 0.15)])
    a = sac.act(state, depth, jnp.zeros((2, 6)), None, deterministic=True)
    assert float(a[0, 0]) > 0.3 and float(a[1, 0]) < -0.3, a
    assert np.isfinite(float(metrics["critic_loss"]))


def test_update_consumes_keys_and_actions_differ():
    sac = SAC(SACConfig(batch_size=4, hidden=(8,), latent=4), (2, 2))
    state = sac.init(jax.random.PRNGKey(0), 16)
    depth, ft = jnp.zeros((3, 2, 2)), jnp.zeros((3, 6))
    state = sac.observe(state, depth, ft, jnp.zeros((3, 4)), jnp.zeros(3), jnp.ones(3, bool))
    s1, _ = sac.update(state)
    s2, _ = sac.update(s1)
    assert not np.array_equal(np.asarray(state.key), np.asarray(s1.key))
    assert not np.array_equal(np.asarray(s1.key), np.asarray(s2.key))
    a = sac.act(state, depth, ft, jax.random.PRNGKey(1))
    assert len({tuple(np.round(np.asarray(r), 6)) for r in a}) == 3   # per-env noise differs


def test_replay_keeps_invalid_rows_out():
    sac = SAC(SACConfig(batch_size=2, hidden=(8,), latent=4), (2, 2))
    state = sac.init(jax.random.PRNGKey(0), 8)
    valid = jnp.array([True, False, True])
    state = sac.observe(state, jnp.ones((3, 2, 2)), jnp.ones((3, 6)), jnp.ones((3, 4)),
                        jnp.array([1.0, 5.0, 1.0]), valid)
    assert int(state.buffer.size) == 2
    assert float(state.buffer.data.reward.max()) == 1.0
    assert float(state.normalizer.count) > 1.9


def test_replay_that_cannot_fit_the_device_is_refused_naming_the_field():
    import pytest

    from flipbot_jax.agents.sac import replay

    # the conv encoder keeps the whole crop (float16), the pooled one its 7 features only
    assert replay.transition_bytes((60, 60)) == 7 * 4 + 2 * 3600 + 4 * 4 + 4
    assert replay.transition_bytes((1, 1)) == 7 * 4 + 2 + 4 * 4 + 4 == 50
    assert SAC(SACConfig(), (60, 60)).stored_depth_shape == (1, 1)
    assert SAC(SACConfig(encoder="conv"), (60, 60)).stored_depth_shape == (60, 60)
    # 32 members of 100,000 transitions with crops, old and new buffer: about 43 GiB
    replay.check_fits(100_000, 32, (60, 60), bytes_limit=64 * 2**30)
    with pytest.raises(ValueError, match="buffer_size"):
        replay.check_fits(100_000, 32, (60, 60), bytes_limit=40 * 2**30)
    replay.check_fits(100_000, 32, (1, 1), bytes_limit=1 * 2**30)   # 0.3 GiB without them
    replay.check_fits(10**9, 32, (60, 60), bytes_limit=None)   # no limit known (CPU): no check


def test_ft_dropout_blanks_the_ft_of_a_share_of_rows_and_keeps_the_depth():
    from flipbot_jax.agents.sac.learner import drop_ft

    f = jnp.arange(1.0, 1.0 + 7 * 2000).reshape(2000, 7)
    out = np.asarray(drop_ft(f, jax.random.PRNGKey(3), 0.3))
    blank = (out[:, 1:] == 0).all(axis=1)
    np.testing.assert_array_equal(out[:, 0], np.asarray(f[:, 0]))
    np.testing.assert_array_equal(out[~blank], np.asarray(f)[~blank])
    assert 0.26 < blank.mean() < 0.34, blank.mean()


def test_ft_dropout_still_learns_a_context_that_only_the_ft_shows():
    """The rewarded sign of the first action coordinate is told by fz alone; half of every
    gradient batch has its F/T blanked, yet the policy follows fz when it is there."""
    sac = SAC(SACConfig(batch_size=128, hidden=(64, 64), latent=32, ft_dropout=0.5), (4, 4))
    state, _ = _train_on_bandit(sac, lambda ctx: (
        jnp.full((ctx.shape[0], 4, 4), 0.2),
        jnp.zeros((ctx.shape[0], 6)).at[:, 2].set(jnp.where(ctx, -0.5, -0.1))))
    ft = jnp.zeros((2, 6)).at[:, 2].set(jnp.array([-0.5, -0.1]))
    a = sac.act(state, jnp.full((2, 4, 4), 0.2), ft, None, deterministic=True)
    assert float(a[0, 0]) > 0.3 and float(a[1, 0]) < -0.3, a


def test_ft_dropout_out_of_range_or_without_ft_is_refused_naming_the_field():
    import pytest

    for bad in (dict(ft_dropout=1.0), dict(ft_dropout=-0.1), dict(ft_dropout=0.5, no_prop=True)):
        with pytest.raises(ValueError, match="ft_dropout"):
            SACConfig(**bad)


def test_replay_keeps_the_crop_only_for_the_conv_encoder():
    """A row keeps the pooled features the policy reads; the crop itself only where the conv
    encoder reads it. Both encoders learn from what they keep."""
    depth = jax.random.uniform(jax.random.PRNGKey(1), (3, 6, 6), minval=0.2, maxval=0.3)
    ft = jax.random.normal(jax.random.PRNGKey(2), (3, 6))
    for encoder, kept in (("pooled", (1, 1)), ("conv", (6, 6))):
        sac = SAC(SACConfig(batch_size=2, hidden=(8,), latent=4, encoder=encoder), (6, 6))
        state = sac.init(jax.random.PRNGKey(0), 8)
        state = sac.observe(state, depth, ft, jnp.zeros((3, 4)), jnp.ones(3), jnp.ones(3, bool))
        data = state.buffer.data
        assert data.depth.shape == (8,) + kept
        np.testing.assert_allclose(np.asarray(data.features[:3]),
                                   np.asarray(sac.features(depth, ft)), rtol=1e-6)
        if encoder == "conv":
            np.testing.assert_allclose(np.asarray(data.depth[:3], np.float32), np.asarray(depth),
                                       atol=2e-4)
        new, metrics = sac.update(state)
        assert np.isfinite(float(metrics["critic_loss"])) and int(new.gradient_steps) == 1
